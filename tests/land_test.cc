// Land avoidance (core/land): the GSHHG shoreline reader, the land mask and the grid's land
// flags, checked against facts known from outside the code (where islands are, which side of
// the antimeridian they lie on) and against each other (raster against exact geometry, the
// tile index against brute force, blocked arcs against SegmentCrossesLand).
//
// Needs Debian's gmt-gshhg-low (binned_GSHHS_{c,l,i}.nc); the tests that read it are skipped,
// with a message, on a machine without it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netcdf.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "core/common/units.h"
#include "core/geodesy/great_circle.h"
#include "core/grid/route_grid.h"
#include "core/land/coastline.h"
#include "core/land/grid_land.h"
#include "core/land/land_mask.h"
#include "core/weather/netcdf_reader.h"
#include "tests/grid_test_support.h"
#include "tests/temp_dir.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;

// Places, from charts and gazetteers (not from the data under test).
const LatLon kTongatapu{-21.21, -175.15};  // inland of Tongatapu, near Fua'amotu
const LatLon kVitiLevu{-17.8, 178.0};      // interior of Viti Levu, Fiji
const LatLon kUpolu{-13.917, -171.750};
const LatLon kMoorea{-17.530, -149.830};
const LatLon kHivaOa{-9.80, -139.03};
// Atiu (Cook Islands) is about 6 km across around (-19.99, -158.12). In GSHHG 2.3.7 at the i
// resolution it is one 7-vertex polygon spanning lat -19.965..-20.029, lon -158.135..-158.076
// (it straddles the -20 deg bin boundary). kAtiu is the point of that polygon farthest from its
// shoreline (a 0.001-degree scan): 1.17 nm from every edge (asserted below), so it is inside
// the island for any reading of the polygon's edges. The gazetteer point (-19.99, -158.12) is
// inside too, 0.74 nm from the shore.
const LatLon kAtiu{-19.998, -158.112};
const LatLon kAtiuGazetteer{-19.99, -158.12};

double Ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

bool HaveLow() { return FindGshhgFile(CoastResolution::kIntermediate).ok(); }

#define REQUIRE_GSHHG()                                                     \
  if (!HaveLow()) {                                                         \
    GTEST_SKIP() << "GSHHG not installed (Debian package gmt-gshhg-low): "  \
                 << FindGshhgFile(CoastResolution::kIntermediate).status(); \
  }                                                                         \
  static_assert(true)

std::shared_ptr<const Coastline> Load(CoastResolution r, const BoundingBox& box) {
  auto c = Coastline::Load(r, box);
  EXPECT_TRUE(c.ok()) << c.status();
  return c.ok() ? *c : nullptr;
}

using testing_support::BuildGrid;

Vec3 Cross3(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// The exact answer without the tile index: start on land, or any level-1 edge met.
bool BruteForceCrosses(const Coastline& c, const LatLon& a, const LatLon& b) {
  if (c.IsLand(a)) return true;
  const Vec3 A = VecFromLatLon(a), B = VecFromLatLon(b), n = Cross3(A, B);
  for (const CoastEdge& e : c.edges()) {
    if (e.level == 1 && GreatCircleArcsMeet(A, B, n, c.vertices()[e.a].v, c.vertices()[e.b].v))
      return true;
  }
  return false;
}

// Land found by sampling the arc every step_nm (can miss a corner, never invents land).
bool SampledLand(const Coastline& c, const LatLon& a, const LatLon& b, double step_nm) {
  const double d = HaversineNm(a, b);
  const double brg = InitialBearingDeg(a, b);
  const int n = std::max(1, static_cast<int>(std::ceil(d / step_nm)));
  for (int k = 0; k <= n; ++k) {
    if (c.IsLand(DestinationPoint(a, brg, d * k / n))) return true;
  }
  return false;
}

class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (old_) {
      setenv(name_, old_->c_str(), 1);
    } else {
      unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

const BoundingBox kSouthPacific{-25, -10, -180, -140};

// ---------------------------------------------------------------------------------------------
// Resolutions and files

TEST(CoastResolution, ParsesLettersAndNamesAndFormatsBack) {
  const std::pair<const char*, CoastResolution> cases[] = {
      {"c", CoastResolution::kCrude},        {"l", CoastResolution::kLow},
      {"i", CoastResolution::kIntermediate}, {"h", CoastResolution::kHigh},
      {"f", CoastResolution::kFull},         {"crude", CoastResolution::kCrude},
      {"Low", CoastResolution::kLow},        {"INTERMEDIATE", CoastResolution::kIntermediate},
      {"high", CoastResolution::kHigh},      {"full", CoastResolution::kFull}};
  for (const auto& [text, r] : cases) {
    auto parsed = ParseCoastResolution(text);
    ASSERT_TRUE(parsed.ok()) << text;
    EXPECT_EQ(*parsed, r) << text;
    EXPECT_EQ(*ParseCoastResolution(CoastResolutionLetter(r)), r);
    EXPECT_EQ(*ParseCoastResolution(CoastResolutionName(r)), r);
  }
  EXPECT_STREQ(CoastResolutionLetter(CoastResolution::kIntermediate), "i");
  EXPECT_STREQ(CoastResolutionName(CoastResolution::kFull), "full");
  EXPECT_EQ(GshhgFileName(CoastResolution::kLow), "binned_GSHHS_l.nc");
  for (const char* bad : {"", "x", "medium", "ii"}) {
    auto parsed = ParseCoastResolution(bad);
    ASSERT_FALSE(parsed.ok()) << bad;
    EXPECT_EQ(parsed.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(parsed.status().message()), HasSubstr("allowed: c (crude)"));
  }
}

TEST(GshhgFiles, MissingResolutionNamesTheDebianPackage) {
  const testing_support::ScopedTempDir tmp;
  const std::string empty = tmp.path();
  const std::pair<CoastResolution, const char*> cases[] = {
      {CoastResolution::kCrude, "gmt-gshhg-low"},
      {CoastResolution::kLow, "gmt-gshhg-low"},
      {CoastResolution::kIntermediate, "gmt-gshhg-low"},
      {CoastResolution::kHigh, "gmt-gshhg-high"},
      {CoastResolution::kFull, "gmt-gshhg-full"}};
  for (const auto& [r, package] : cases) {
    auto path = FindGshhgFile(r, {empty});
    ASSERT_FALSE(path.ok());
    EXPECT_EQ(path.status().code(), absl::StatusCode::kNotFound);
    const std::string msg(path.status().message());
    EXPECT_THAT(msg, HasSubstr(package));
    EXPECT_THAT(msg, HasSubstr(GshhgFileName(r)));
    EXPECT_THAT(msg, HasSubstr(empty));
  }
  // The environment variable is searched first, then the system directories.
  ScopedEnv env("WXROUTE_GSHHG_DIR", empty);
  const auto dirs = GshhgSearchDirs();
  ASSERT_GE(dirs.size(), 3u);
  EXPECT_EQ(dirs[0], empty);
  EXPECT_EQ(dirs[1], "/usr/share/gmt-gshhg");
  EXPECT_EQ(dirs[2], "/usr/share/gshhg-gmt-nc4");
  if (!std::filesystem::exists("/usr/share/gmt-gshhg/binned_GSHHS_h.nc") &&
      !std::filesystem::exists("/usr/share/gshhg-gmt-nc4/binned_GSHHS_h.nc")) {
    auto c = Coastline::Load(CoastResolution::kHigh, kSouthPacific);
    ASSERT_FALSE(c.ok());
    EXPECT_EQ(c.status().code(), absl::StatusCode::kNotFound);
    EXPECT_THAT(std::string(c.status().message()), HasSubstr("gmt-gshhg-high"));
    auto m = LandMask::Build(CoastResolution::kHigh, kSouthPacific);
    ASSERT_FALSE(m.ok());
    EXPECT_EQ(m.status().code(), absl::StatusCode::kNotFound);
  }
  auto none = Coastline::LoadFile(empty + "/binned_GSHHS_i.nc", CoastResolution::kIntermediate,
                                  kSouthPacific);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), absl::StatusCode::kNotFound);
}

TEST(GshhgFiles, BrokenFilesAreErrorsNotCrashes) {
  const testing_support::ScopedTempDir tmp;
  const std::string dir = tmp.path();
  ScopedEnv env("WXROUTE_GSHHG_DIR", dir);
  const std::string path = dir + "/binned_GSHHS_i.nc";
  auto expect_error = [&](const char* what) {
    auto c = Coastline::Load(CoastResolution::kIntermediate, kSouthPacific);
    ASSERT_FALSE(c.ok()) << what;
    EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument) << what << c.status();
    EXPECT_THAT(std::string(c.status().message()), HasSubstr(path)) << what;
  };
  { std::ofstream(path, std::ios::binary); }
  expect_error("empty file");
  { std::ofstream(path, std::ios::binary) << "this is not netCDF at all\n"; }
  expect_error("text file");
  auto real = FindGshhgFile(CoastResolution::kIntermediate,
                            {"/usr/share/gmt-gshhg", "/usr/share/gshhg-gmt-nc4"});
  if (real.ok()) {
    std::ifstream in(*real, std::ios::binary);
    std::string head(40000, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    std::ofstream(path, std::ios::binary).write(head.data(), in.gcount());
    expect_error("truncated copy");
  }
  // A netCDF file that is not a shoreline file (GMT's binned rivers lack the node levels).
  if (std::filesystem::exists("/usr/share/gmt-gshhg/binned_river_c.nc")) {
    std::filesystem::copy_file("/usr/share/gmt-gshhg/binned_river_c.nc", path,
                               std::filesystem::copy_options::overwrite_existing);
    expect_error("river file");
  }
}

// A hand-made file in GMT's binned layout at 20-degree bins (the crude resolution's): bin 99
// (lat -30..-10, lon 180..200 = -180..-160) holds one closed square island, lat -16..-14, lon
// -166..-164; bin 100 (lon -160..-140) lies wholly inside land (all four corners at level 1).
// `first_segment_of_bin_99` lets a test make the file inconsistent.
void WriteSyntheticGshhg(const std::string& path, int first_segment_of_bin_99 = 0) {
  std::lock_guard<std::mutex> lock(NetcdfMutex());
  int nc = -1;
  ASSERT_EQ(nc_create(path.c_str(), NC_CLOBBER | NC_NETCDF4, &nc), NC_NOERR);
  const int nx = 18, ny = 9, nbins = nx * ny, nseg = 1, npt = 5;
  int d_scalar, d_bin, d_seg, d_pt;
  nc_def_dim(nc, "Dimension_of_scalar", 1, &d_scalar);
  nc_def_dim(nc, "Dimension_of_bin_arrays", nbins, &d_bin);
  nc_def_dim(nc, "Dimension_of_segment_arrays", nseg, &d_seg);
  nc_def_dim(nc, "Dimension_of_point_arrays", npt, &d_pt);
  auto def = [&](const char* name, nc_type type, int dim) {
    int v = -1;
    EXPECT_EQ(nc_def_var(nc, name, type, 1, &dim, &v), NC_NOERR) << name;
    return v;
  };
  const int v_size = def("Bin_size_in_minutes", NC_INT, d_scalar);
  const int v_nx = def("N_bins_in_360_longitude_range", NC_INT, d_scalar);
  const int v_ny = def("N_bins_in_180_degree_latitude_range", NC_INT, d_scalar);
  const int v_nb = def("N_bins_in_file", NC_INT, d_scalar);
  const int v_ns = def("N_segments_in_file", NC_INT, d_scalar);
  const int v_np = def("N_points_in_file", NC_INT, d_scalar);
  const int v_levels = def("Embedded_node_levels_in_a_bin", NC_SHORT, d_bin);
  const int v_nseg = def("N_segments_in_a_bin", NC_SHORT, d_bin);
  const int v_first = def("Id_of_first_segment_in_a_bin", NC_INT, d_bin);
  const int v_info = def("Embedded_npts_levels_exit_entry_for_a_segment", NC_INT, d_seg);
  const int v_start = def("Id_of_first_point_in_a_segment", NC_INT, d_seg);
  const int v_dx = def("Relative_longitude_from_SW_corner_of_bin", NC_SHORT, d_pt);
  const int v_dy = def("Relative_latitude_from_SW_corner_of_bin", NC_SHORT, d_pt);
  ASSERT_EQ(nc_enddef(nc), NC_NOERR);
  const int scalars[][2] = {{v_size, 1200}, {v_nx, nx},   {v_ny, ny},
                            {v_nb, nbins},  {v_ns, nseg}, {v_np, npt}};
  for (const auto& [var, value] : scalars) ASSERT_EQ(nc_put_var_int(nc, var, &value), NC_NOERR);
  std::vector<short> levels(nbins, 0), counts(nbins, 0);
  std::vector<int> first(nbins, 0);
  levels[100] = (1 << 9) | (1 << 6) | (1 << 3) | 1;
  counts[99] = 1;
  first[99] = first_segment_of_bin_99;
  ASSERT_EQ(nc_put_var_short(nc, v_levels, levels.data()), NC_NOERR);
  ASSERT_EQ(nc_put_var_short(nc, v_nseg, counts.data()), NC_NOERR);
  ASSERT_EQ(nc_put_var_int(nc, v_first, first.data()), NC_NOERR);
  const int info = (npt << 9) | (1 << 6) | (4 << 3) | 4;  // 5 points, level 1, closed
  const int start = 0;
  ASSERT_EQ(nc_put_var_int(nc, v_info, &info), NC_NOERR);
  ASSERT_EQ(nc_put_var_int(nc, v_start, &start), NC_NOERR);
  // Offsets in 20/65535 degrees from the bin's SW corner (180 E, 30 S).
  auto offset = [](double deg) {
    return static_cast<short>(static_cast<uint16_t>(std::lround(deg / 20.0 * 65535)));
  };
  const short dx[npt] = {offset(14), offset(16), offset(16), offset(14), offset(14)};
  const short dy[npt] = {offset(14), offset(14), offset(16), offset(16), offset(14)};
  ASSERT_EQ(nc_put_var_short(nc, v_dx, dx), NC_NOERR);
  ASSERT_EQ(nc_put_var_short(nc, v_dy, dy), NC_NOERR);
  ASSERT_EQ(nc_close(nc), NC_NOERR);
}

TEST(GshhgFiles, AHandMadeFileDecodesAsDrawn) {
  const testing_support::ScopedTempDir tmp;
  const std::string dir = tmp.path();
  const std::string path = dir + "/binned_GSHHS_c.nc";
  WriteSyntheticGshhg(path);
  for (const BoundingBox& box : {BoundingBox{-40, 0, -190, -130}, BoundingBox{-40, 0, 170, 230}}) {
    auto c = Coastline::LoadFile(path, CoastResolution::kCrude, box);
    ASSERT_TRUE(c.ok()) << c.status();
    EXPECT_DOUBLE_EQ((*c)->bin_size_deg(), 20.0);
    EXPECT_EQ((*c)->land_edge_count(), 4);
    EXPECT_TRUE((*c)->IsLand({-15, -165}));
    EXPECT_TRUE((*c)->IsLand({-15.99, -165.99}));
    EXPECT_FALSE((*c)->IsLand({-13.9, -165}));
    EXPECT_FALSE((*c)->IsLand({-15, -163.9}));
    EXPECT_FALSE((*c)->IsLand({-15, -166.1}));
    EXPECT_TRUE((*c)->IsLand({-20, -150}));  // the all-land bin
    EXPECT_TRUE((*c)->IsLand({-20, 210}));
    EXPECT_FALSE((*c)->IsLand({-20, -170}));
    EXPECT_TRUE((*c)->SegmentCrossesLand({-15, -168}, {-15, -162}));
    EXPECT_FALSE((*c)->SegmentCrossesLand({-13.5, -168}, {-13.5, -162}));
    EXPECT_NEAR((*c)->DistanceToCoastNm({-15, -167}, 100), 60 * std::cos(DegToRad(15)), 0.2);
    auto mask = LandMask::Build(*c, {-25, -5, -175, -155});
    ASSERT_TRUE(mask.ok()) << mask.status();
    EXPECT_TRUE((*mask)->IsLand({-15, -165}));
    EXPECT_FALSE((*mask)->IsLand({-15, -170}));
    const double clear = (*mask)->ClearanceNm({-15, -170});  // 4 degrees of longitude west
    EXPECT_LE(clear, (*c)->DistanceToCoastNm({-15, -170}, 400));
    EXPECT_GT(clear, 0.8 * (*c)->DistanceToCoastNm({-15, -170}, 400) - 20);
  }
  // The same file with bin 99 pointing past the segment table is refused, naming the file.
  WriteSyntheticGshhg(path, 1);
  auto bad = Coastline::LoadFile(path, CoastResolution::kCrude, {-40, 0, -190, -130});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("inconsistent"));
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr(path));
}

// ---------------------------------------------------------------------------------------------
// Coastline

// ---------------------------------------------------------------------------------------------
// Bounding boxes: the one rule (ValidateBoundingBox) of the land mask, the coastline and the
// REST land layer (tests/server_bad_input_test.cc).

std::string BoxError(const BoundingBox& b) {
  const Status s = ValidateBoundingBox(b, "the box");
  return s.ok() ? "" : std::string(s.message());
}

TEST(BoundingBoxRule, AcceptsBoxesAcrossTheAntimeridianToThePolesAndTheWholeGlobe) {
  for (const BoundingBox& b : {
           BoundingBox{-22, -15, 176, 186},    // Fiji, east edge past 180
           BoundingBox{-22, -15, -184, -174},  // the same, west edge past -180
           BoundingBox{-40, 0, 170, 230},      // the hand-made coastline's frames
           BoundingBox{-40, 0, -190, -130},    //
           BoundingBox{80, 90, -30, 30},       // to the North Pole
           BoundingBox{-90, -60, 0, 360},      // Antarctica, all the way round
           BoundingBox{-90, 90, -180, 180},    // the globe
           BoundingBox{-10, 10, 350, 370},     // across Greenwich in 0..360 longitudes
           BoundingBox{40, 60, 350, 440},      // a grid unwrapped around a start at 350 E
           BoundingBox{-10, 10, -360, -300},   // a grid unwrapped 180 west of a start at -180
           BoundingBox{-10, 10, 360, 720},     // the west edge at its limit, a turn wide
           BoundingBox{-17.6, -17.5, -149.9, -149.8},  // a small box
       }) {
    EXPECT_EQ(BoxError(b), "") << b.lat_min_deg << ".." << b.lat_max_deg << ", " << b.lon_min_deg
                               << ".." << b.lon_max_deg;
  }
}

TEST(BoundingBoxRule, RefusesNanAndInfiniteEdgesNamingTheEdge) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THAT(BoxError({nan, 10, 0, 10}), HasSubstr("the box south latitude nan is not a number"));
  EXPECT_THAT(BoxError({0, inf, 0, 10}), HasSubstr("north latitude inf is not a number"));
  EXPECT_THAT(BoxError({0, 10, -inf, 10}), HasSubstr("west longitude -inf is not a number"));
  EXPECT_THAT(BoxError({0, 10, 0, nan}), HasSubstr("east longitude nan is not a number"));
}

TEST(BoundingBoxRule, RefusesDegenerateAndInvertedBoxes) {
  EXPECT_THAT(BoxError({10, 10, 0, 10}), HasSubstr("south < north is required"));
  EXPECT_THAT(BoxError({10, 0, 0, 10}), HasSubstr("south latitude 10 is not south of"));
  EXPECT_THAT(BoxError({90, 90, 0, 10}), HasSubstr("south < north is required"));  // a pole
  EXPECT_THAT(BoxError({0, 10, 5, 5}), HasSubstr("west < east is required"));
  // Across the antimeridian written west > east: the message says how to write it.
  EXPECT_THAT(BoxError({-22, -15, 176, -174}), HasSubstr("give the east edge plus 360"));
}

TEST(BoundingBoxRule, RefusesLatitudesPastThePolesAndLongitudesPastOneTurn) {
  EXPECT_THAT(BoxError({-90.5, 0, 0, 10}),
              HasSubstr("south latitude -90.5 is out of range; allowed: -90..90"));
  EXPECT_THAT(BoxError({0, 90.01, 0, 10}), HasSubstr("north latitude 90.01 is out of range"));
  EXPECT_THAT(BoxError({-10, 10, 400, 410}),
              HasSubstr("west longitude 400 is out of range; allowed: -360..360"));
  EXPECT_THAT(BoxError({-10, 10, -1000, -900}), HasSubstr("west longitude -1000 is out of range"));
  EXPECT_THAT(BoxError({-10, 10, -180, 180.5}), HasSubstr("360.5 degrees of longitude wide"));
  EXPECT_THAT(BoxError({-10, 10, 0, 1e300}), HasSubstr("at most 360 (the whole globe)"));
}

TEST(BoundingBoxRule, LandMaskAndCoastlineRefuseWhatTheRuleRefusesWithItsMessage) {
  const testing_support::ScopedTempDir tmp;
  const std::string path = tmp.File("binned_GSHHS_c.nc");
  WriteSyntheticGshhg(path);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Refused by the old land mask rule too: NaN, inverted, past the poles, over 360 wide.
  // Accepted by it and now refused: degenerate boxes and west edges past one turn. Accepted by
  // the old coastline rule and now refused: those and boxes wider than 360 degrees.
  for (const BoundingBox& b : {BoundingBox{nan, 0, -170, -160}, BoundingBox{-10, -20, -170, -160},
                               BoundingBox{-95, -10, -170, -160}, BoundingBox{-20, -20, -170, -160},
                               BoundingBox{-20, -10, -170, -170}, BoundingBox{-20, -10, 500, 510},
                               BoundingBox{-20, -10, -1000, -990}, BoundingBox{-20, -10, 0, 400}}) {
    const std::string rule = BoxError(b);
    ASSERT_NE(rule, "");
    const std::string edge = rule.substr(std::string("the box").size());
    auto mask = LandMask::Build(CoastResolution::kCrude, b);
    ASSERT_FALSE(mask.ok()) << edge;
    EXPECT_EQ(mask.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(std::string(mask.status().message()), "land mask region" + edge);
    auto coast = Coastline::LoadFile(path, CoastResolution::kCrude, b);
    ASSERT_FALSE(coast.ok()) << edge;
    EXPECT_EQ(coast.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(std::string(coast.status().message()), "coastline region" + edge);
  }
}

TEST(BoundingBoxRule, AMaskWhosePaddingRunsPastTheWestLimitStillLoadsItsCoastline) {
  REQUIRE_GSHHG();
  // A region at the west limit (-360 is 0 E, the Gulf of Guinea): the padded extent starts west
  // of -360, and the coastline is loaded for the same longitudes a turn east.
  auto mask = LandMask::Build(CoastResolution::kLow, {0, 10, -360, -350});
  ASSERT_TRUE(mask.ok()) << mask.status();
  EXPECT_LT((*mask)->extent().lon_min_deg, -360);
  auto east = LandMask::Build(CoastResolution::kLow, {0, 10, 0, 10});
  ASSERT_TRUE(east.ok()) << east.status();
  const LatLon nigeria{8, 5}, gulf{2, 5};
  EXPECT_TRUE((*mask)->IsLand(nigeria));
  EXPECT_FALSE((*mask)->IsLand(gulf));
  for (const LatLon& p : {nigeria, gulf, LatLon{4.3, 8.9}, LatLon{6.4, 2.4}, LatLon{5, -0.1}}) {
    EXPECT_EQ((*mask)->IsLand(p), (*east)->IsLand(p)) << p.lat_deg << " " << p.lon_deg;
    EXPECT_EQ((*mask)->IsLand(p), (*mask)->coastline().IsLand(p)) << p.lat_deg << " " << p.lon_deg;
  }
}

TEST(Coastline, KnownIslandsAreLandAtIntermediate) {
  REQUIRE_GSHHG();
  auto c = Load(CoastResolution::kIntermediate, kSouthPacific);
  ASSERT_TRUE(c);
  EXPECT_TRUE(c->IsLand(kTongatapu));
  EXPECT_TRUE(c->IsLand(kAtiu));
  EXPECT_GT(c->DistanceToCoastNm(kAtiu, 50), 1.1);  // surely inside
  EXPECT_TRUE(c->IsLand(kAtiuGazetteer));
  EXPECT_TRUE(c->IsLand({-21.23, -159.78}));  // Rarotonga
  EXPECT_TRUE(c->IsLand({-13.95, -171.75}));  // Upolu, inland
  EXPECT_TRUE(c->IsLand({-17.65, -149.45}));  // Tahiti Nui
  // Atiu lies across the -20 deg bin boundary: both halves are land.
  EXPECT_TRUE(c->IsLand({-19.9995, -158.11}));
  EXPECT_TRUE(c->IsLand({-20.0005, -158.11}));
  for (const LatLon& p : {kTongatapu, kAtiu}) EXPECT_EQ(c->Level(p), 1);
}

TEST(Coastline, OpenOceanIsSea) {
  REQUIRE_GSHHG();
  auto c = Load(CoastResolution::kIntermediate, kSouthPacific);
  ASSERT_TRUE(c);
  // Open water between the island groups (no island within 50 nm, asserted).
  for (const LatLon& p : {LatLon{-20, -165}, LatLon{-15, -165}, LatLon{-25, -155},
                          LatLon{-12, -145}, LatLon{-23, -170}}) {
    EXPECT_FALSE(c->IsLand(p)) << p.lat_deg << " " << p.lon_deg;
    EXPECT_EQ(c->Level(p), 0);
    EXPECT_GT(c->DistanceToCoastNm(p, 50), 50) << p.lat_deg << " " << p.lon_deg;
  }
}

TEST(Coastline, CoarserResolutionsDropSmallIslands) {
  REQUIRE_GSHHG();
  // Found in GSHHG 2.3.7: the crude shoreline has neither Atiu nor Tongatapu (no shoreline at
  // all within 100 nm of Atiu); the low one has Tongatapu, and an Atiu polygon so simplified
  // (5 km tolerance) that even our interior point lies 0.7 nm outside it.
  auto crude = Load(CoastResolution::kCrude, kSouthPacific);
  auto low = Load(CoastResolution::kLow, kSouthPacific);
  ASSERT_TRUE(crude && low);
  EXPECT_FALSE(crude->IsLand(kAtiu));
  EXPECT_FALSE(crude->IsLand(kTongatapu));
  EXPECT_TRUE(std::isinf(crude->DistanceToCoastNm(kAtiu, 100)));
  EXPECT_TRUE(low->IsLand(kTongatapu));
  EXPECT_FALSE(low->IsLand(kAtiu));
  EXPECT_LT(low->DistanceToCoastNm(kAtiu, 100), 2.0);
  EXPECT_FALSE(crude->Covers({-25.0, 135.0}));  // outside the region: not loaded
  EXPECT_FALSE(crude->IsLand({-25.0, 135.0}));
}

TEST(Coastline, FijiAcrossTheAntimeridian) {
  REQUIRE_GSHHG();
  // The same region written east-positive (175..185) and west-negative (-185..-175).
  auto east = Load(CoastResolution::kIntermediate, {-20, -15, 175, 185});
  auto west = Load(CoastResolution::kIntermediate, {-20, -15, -185, -175});
  ASSERT_TRUE(east && west);
  for (const auto& c : {east, west}) {
    EXPECT_TRUE(c->IsLand(kVitiLevu));
    EXPECT_TRUE(c->IsLand({kVitiLevu.lat_deg, kVitiLevu.lon_deg - 360}));
    // Taveuni, through which the 180th meridian runs: land on both sides of it, whatever the
    // longitude convention.
    EXPECT_TRUE(c->IsLand({-16.90, 179.99}));
    EXPECT_TRUE(c->IsLand({-16.90, -180.01}));
    EXPECT_TRUE(c->IsLand({-16.90, 180.05}));
    EXPECT_TRUE(c->IsLand({-16.90, -179.95}));
    EXPECT_TRUE(c->IsLand({-16.85, 180.10}));
    EXPECT_TRUE(c->IsLand({-16.85, -179.90}));
    // Open water east of Taveuni and Koro Sea west of it.
    EXPECT_FALSE(c->IsLand({-16.85, 180.40}));
    EXPECT_FALSE(c->IsLand({-16.85, -179.60}));
    EXPECT_FALSE(c->IsLand({-17.10, 179.70}));
    // A segment across Taveuni, written across the seam, crosses land.
    EXPECT_TRUE(c->SegmentCrossesLand({-16.90, 179.80}, {-16.90, -179.80}));
    EXPECT_TRUE(c->SegmentCrossesLand({-16.90, 179.80}, {-16.90, 180.20}));
    EXPECT_FALSE(c->SegmentCrossesLand({-17.30, 179.90}, {-17.30, -179.70}));
  }
  // Both frames agree point for point.
  int differ = 0, land = 0;
  for (double lat = -17.5; lat <= -16.0; lat += 0.0137) {
    for (double lon = 177.0; lon <= 182.0; lon += 0.0137) {
      const bool a = east->IsLand({lat, lon});
      differ += a != west->IsLand({lat, lon - 360});
      land += a;
    }
  }
  EXPECT_EQ(differ, 0);
  EXPECT_GT(land, 1000);
}

TEST(Coastline, LakesAreLandForRouting) {
  REQUIRE_GSHHG();
  auto nz = Load(CoastResolution::kIntermediate, {-40, -38, 175, 177});
  ASSERT_TRUE(nz);
  const LatLon taupo{-38.80, 175.90};  // Lake Taupo, North Island
  EXPECT_EQ(nz->Level(taupo), 2);
  EXPECT_TRUE(nz->IsLand(taupo));
  EXPECT_EQ(nz->Level({-38.60, 176.40}), 1);  // land east of the lake
}

TEST(Coastline, CornerLevelsAgreeWithTheShorelinePieces) {
  REQUIRE_GSHHG();
  // A check of the decoding: the level stored at each bin corner must be what the shoreline
  // pieces give just inside that corner (path from the south-west corner), wherever no
  // shoreline passes within 0.05 nm of the corner.
  int checked = 0, land = 0;
  for (const BoundingBox& box : {BoundingBox{-45, 10, -180, -130}, BoundingBox{-45, -5, 110, 180},
                                 BoundingBox{35, 60, -10, 30}}) {
    auto c = Load(CoastResolution::kIntermediate, box);
    ASSERT_TRUE(c);
    const double bs = c->bin_size_deg(), e = 1e-4;
    for (const Coastline::Bin& b : c->bins()) {
      const LatLon corners[4] = {{b.lat_s + e, b.lon_w + e},
                                 {b.lat_s + e, b.lon_w + bs - e},
                                 {b.lat_s + bs - e, b.lon_w + bs - e},
                                 {b.lat_s + bs - e, b.lon_w + e}};
      for (int k = 0; k < 4; ++k) {
        if (c->DistanceToCoastNm(corners[k], 0.05) < 0.05) continue;
        EXPECT_EQ(c->IsLand(corners[k]), b.corner[k] >= 1) << "bin " << b.index << " corner " << k;
        EXPECT_EQ(c->Level(corners[k]), b.corner[k]) << "bin " << b.index << " corner " << k;
        ++checked;
        land += b.corner[k] >= 1;
      }
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_GT(land, 200);  // Australia, Europe
}

TEST(Coastline, SegmentsAcrossTongatapu) {
  REQUIRE_GSHHG();
  auto c = Load(CoastResolution::kIntermediate, kSouthPacific);
  ASSERT_TRUE(c);
  // West to east straight across the island, from open water to open water.
  const LatLon w{kTongatapu.lat_deg, -175.60}, e{kTongatapu.lat_deg, -174.80};
  ASSERT_FALSE(c->IsLand(w));
  ASSERT_FALSE(c->IsLand(e));
  EXPECT_TRUE(c->SegmentCrossesLand(w, e));
  EXPECT_TRUE(c->SegmentCrossesLand(e, w));
  // North to south through the point.
  EXPECT_TRUE(c->SegmentCrossesLand({-20.9, -175.15}, {-21.5, -175.15}));
  // The same line 20 nm further south passes between Tongatapu and 'Eua's southern tip and
  // 'Ata: open water.
  const double south = kTongatapu.lat_deg - 20.0 / 60.0;
  EXPECT_FALSE(c->SegmentCrossesLand({south, -175.60}, {south, -174.80}));
  EXPECT_FALSE(c->SegmentCrossesLand({south, -174.80}, {south, -175.60}));
  // A segment starting on land crosses land.
  EXPECT_TRUE(c->SegmentCrossesLand(kTongatapu, {-22.0, -175.15}));
}

TEST(Coastline, SegmentsAcrossARangiroaMotu) {
  REQUIRE_GSHHG();
  auto c = Load(CoastResolution::kIntermediate, {-16, -14, -149, -146});
  ASSERT_TRUE(c);
  // Rangiroa (Tuamotu, lagoon about 75 x 25 km around -15.12, -147.65): at i its rim is a ring
  // of motu, most under 1 nm across. Meridians across the atoll mostly meet one of them.
  int crossing = 0;
  for (double lon = -148.10; lon <= -147.30; lon += 0.05) {
    const bool x = c->SegmentCrossesLand({-14.80, lon}, {-15.45, lon});
    EXPECT_EQ(x, BruteForceCrosses(*c, {-14.80, lon}, {-15.45, lon})) << lon;
    crossing += x;
  }
  EXPECT_GE(crossing, 5);
  // The smallest closed polygon of the atoll (found in the data, not hand-placed): a 100-nm
  // segment through its middle is caught, however short its crossing.
  const auto& ed = c->edges();
  const auto& vx = c->vertices();
  double best = 1e9;
  LatLon motu{};
  for (size_t i = 0; i < ed.size();) {
    size_t j = i;
    while (j + 1 < ed.size() && ed[j + 1].a == ed[j].b) ++j;
    double la0 = 90, la1 = -90, lo0 = 1e9, lo1 = -1e9;
    for (size_t k = i; k <= j; ++k) {
      la0 = std::min(la0, vx[ed[k].a].lat_deg);
      la1 = std::max(la1, vx[ed[k].a].lat_deg);
      lo0 = std::min(lo0, vx[ed[k].a].lon_deg);
      lo1 = std::max(lo1, vx[ed[k].a].lon_deg);
    }
    const double mid_lat = (la0 + la1) / 2, mid_lon = (lo0 + lo1) / 2;
    const double size = std::max(la1 - la0, lo1 - lo0) * 60;
    if (mid_lat > -15.4 && mid_lat < -14.85 && Wrap180(mid_lon + 147.65) > -0.6 &&
        Wrap180(mid_lon + 147.65) < 0.6 && size < best) {
      best = size;
      motu = {mid_lat, mid_lon};
    }
    i = j + 1;
  }
  ASSERT_LT(best, 1.0) << "no motu under 1 nm found";
  std::printf("[ land ] smallest Rangiroa motu at i: %.2f nm across at (%.4f, %.4f)\n", best,
              motu.lat_deg, Wrap180(motu.lon_deg));
  const LatLon a = DestinationPoint(motu, 260, 50), b = DestinationPoint(motu, 80, 50);
  EXPECT_TRUE(c->SegmentCrossesLand(a, b));
  EXPECT_TRUE(c->SegmentCrossesLand(b, a));
  EXPECT_TRUE(BruteForceCrosses(*c, a, b));
}

TEST(Coastline, SegmentTestMatchesBruteForceAndSampling) {
  REQUIRE_GSHHG();
  auto c = Load(CoastResolution::kIntermediate, {-20, -13, -152, -144});
  ASSERT_TRUE(c);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> lat(-19.5, -13.5), lon(-151.5, -144.5), brg(0, 360),
      len(0.5, 100);
  int crossing = 0;
  for (int k = 0; k < 1500; ++k) {
    const LatLon a{lat(rng), lon(rng)};
    const LatLon b = DestinationPoint(a, brg(rng), len(rng));
    const bool x = c->SegmentCrossesLand(a, b);
    ASSERT_EQ(x, BruteForceCrosses(*c, a, b)) << k;
    if (SampledLand(*c, a, b, 0.05)) {
      EXPECT_TRUE(x) << k;
    }
    crossing += x;
  }
  EXPECT_GT(crossing, 20);
}

TEST(Coastline, NearestSeaMovesAHarbourOffTheLand) {
  REQUIRE_GSHHG();
  auto c = Load(CoastResolution::kIntermediate, kSouthPacific);
  ASSERT_TRUE(c);
  auto sea = c->NearestSea(kTongatapu, 5.0);
  ASSERT_TRUE(sea.ok()) << sea.status();
  EXPECT_FALSE(c->IsLand(*sea));
  const double moved = HaversineNm(kTongatapu, *sea);
  EXPECT_LT(moved, 5.0);
  EXPECT_NEAR(moved, c->DistanceToCoastNm(kTongatapu, 10), 0.02);
  // Moorea's given position is 1.4 nm from the tip of Cook's Bay, whose narrow wedge of sea is
  // the nearest; NearestSea finds it rather than the open coast further away.
  auto moorea = c->NearestSea(kMoorea, 5.0);
  ASSERT_TRUE(moorea.ok()) << moorea.status();
  EXPECT_FALSE(c->IsLand(*moorea));
  EXPECT_NEAR(HaversineNm(kMoorea, *moorea), c->DistanceToCoastNm(kMoorea, 10), 0.02);
  // A point at sea is left alone.
  auto same = c->NearestSea({-20, -165}, 1.0);
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->lat_deg, -20);
  EXPECT_EQ(same->lon_deg, -165);
  // Beyond the limit: the message names the point, the distance needed and the limit.
  auto refused = c->NearestSea(kTongatapu, 0.5);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kFailedPrecondition);
  const std::string msg(refused.status().message());
  EXPECT_THAT(msg, HasSubstr("-21.21000"));
  EXPECT_THAT(msg, HasSubstr("-175.15000"));
  EXPECT_THAT(msg, HasSubstr(absl::StrFormat("%.2f nm away", moved)));
  EXPECT_THAT(msg, HasSubstr("limit of 0.50 nm"));
}

// ---------------------------------------------------------------------------------------------
// LandMask

BoundingBox UpoluMooreaBox() {
  auto g = BuildGrid(kUpolu, kMoorea, 10);
  return g ? g->bounding_box() : BoundingBox{};
}

TEST(LandMask, BuildsTheUpoluMooreaRegionAndAgreesWithTheCoastline) {
  REQUIRE_GSHHG();
  const BoundingBox box = UpoluMooreaBox();
  const auto t0 = std::chrono::steady_clock::now();
  auto mask = LandMask::Build(CoastResolution::kIntermediate, box);
  const auto t1 = std::chrono::steady_clock::now();
  ASSERT_TRUE(mask.ok()) << mask.status();
  const LandMask& m = **mask;
  std::printf(
      "[ land ] mask for lat %.2f..%.2f lon %.2f..%.2f at i: %d x %d cells of %.2f nm, %lld "
      "land, %lld coast; %.1f ms in all (raster and distance field %.1f ms), %.1f MB\n",
      box.lat_min_deg, box.lat_max_deg, box.lon_min_deg, box.lon_max_deg, m.rows(), m.cols(),
      m.cell_nm(), static_cast<long long>(m.land_cells()), static_cast<long long>(m.coast_cells()),
      Ms(t0, t1), m.build_ms(), m.MemoryBytes() / 1e6);
  EXPECT_TRUE(m.ContainsBox(box));
  EXPECT_TRUE(m.IsLand(kTongatapu));
  EXPECT_TRUE(m.IsLand(kAtiu));
  EXPECT_TRUE(m.IsLand({-13.95, -171.75}));  // Upolu
  EXPECT_FALSE(m.IsLand({-20, -165}));
  EXPECT_EQ(m.ClearanceNm(kTongatapu), 0);

  const Coastline& c = m.coastline();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> lat(box.lat_min_deg, box.lat_max_deg),
      lon(box.lon_min_deg, box.lon_max_deg), brg(0, 360), len(1, 150);
  // IsLand agrees with the exact test everywhere (random points, and points near islands).
  for (int k = 0; k < 20000; ++k) {
    const LatLon p{lat(rng), lon(rng)};
    ASSERT_EQ(m.IsLand(p), c.IsLand(p)) << p.lat_deg << " " << p.lon_deg;
  }
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  for (const LatLon& centre : {kTongatapu, kAtiu, LatLon{-17.6, -149.6}, LatLon{-13.9, -171.8}}) {
    for (int k = 0; k < 5000; ++k) {
      const LatLon p{centre.lat_deg + jitter(rng), centre.lon_deg + jitter(rng)};
      ASSERT_EQ(m.IsLand(p), c.IsLand(p)) << p.lat_deg << " " << p.lon_deg;
    }
  }
  // Clearance is a lower bound on the distance to the shoreline.
  int positive = 0;
  for (int k = 0; k < 4000; ++k) {
    const LatLon p{lat(rng), lon(rng)};
    const double clear = m.ClearanceNm(p);
    if (clear <= 0) continue;
    ++positive;
    ASSERT_FALSE(c.IsLand(p));
    const double exact = c.DistanceToCoastNm(p, clear + 1);
    ASSERT_LE(clear, exact) << p.lat_deg << " " << p.lon_deg;
  }
  EXPECT_GT(positive, 3000);
  // ... and it is not much below it: a random sea point far from the raster's border.
  // ArcIsClear gives the exact answer, near islands and far from them.
  int blocked = 0;
  for (int k = 0; k < 3000; ++k) {
    const LatLon a =
        k % 2 ? LatLon{lat(rng), lon(rng)}
              : LatLon{kTongatapu.lat_deg + 4 * jitter(rng), kTongatapu.lon_deg + 4 * jitter(rng)};
    const LatLon b = DestinationPoint(a, brg(rng), len(rng));
    const bool clear = m.ArcIsClear(a, b, HaversineNm(a, b) + 1e-9);
    ASSERT_EQ(clear, !c.SegmentCrossesLand(a, b)) << k;
    blocked += !clear;
  }
  EXPECT_GT(blocked, 50);
}

// Built with a helper thread (LandMaskOptions::threads 2: the raster's memory touched and the
// distance field computed there, the water graph here while it runs, `alongside` there), the
// mask is the one-thread mask: clearance bit for bit, land, water components and snaps alike.
TEST(LandMask, TwoThreadBuildEqualsOneThreadBitForBit) {
  REQUIRE_GSHHG();
  const BoundingBox box = UpoluMooreaBox();
  auto one = LandMask::Build(CoastResolution::kIntermediate, box);
  ASSERT_TRUE(one.ok()) << one.status();
  LandMaskOptions o;
  o.threads = 2;
  o.water_points = {kUpolu, kMoorea};  // both on land at i: the water graph is built in Build
  int alongside = 0;
  o.alongside = [&] { ++alongside; };
  auto two = LandMask::Build(CoastResolution::kIntermediate, box, o);
  ASSERT_TRUE(two.ok()) << two.status();
  EXPECT_EQ(alongside, 1);
  EXPECT_GT((*two)->water_build_ms(), 0);  // built during Build, before any look-up
  const LandMask &a = **one, &b = **two;
  ASSERT_EQ(a.rows(), b.rows());
  ASSERT_EQ(a.cols(), b.cols());
  EXPECT_EQ(a.land_cells(), b.land_cells());
  EXPECT_EQ(a.coast_cells(), b.coast_cells());
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> lat(box.lat_min_deg, box.lat_max_deg),
      lon(box.lon_min_deg, box.lon_max_deg), jitter(-0.2, 0.2);
  for (int k = 0; k < 40000; ++k) {
    const LatLon p = k % 4 ? LatLon{lat(rng), lon(rng)}
                           : LatLon{kMoorea.lat_deg + jitter(rng), kMoorea.lon_deg + jitter(rng)};
    const double ca = a.ClearanceNm(p), cb = b.ClearanceNm(p);
    ASSERT_EQ(std::memcmp(&ca, &cb, sizeof ca), 0) << p.lat_deg << " " << p.lon_deg;
    ASSERT_EQ(a.IsLand(p), b.IsLand(p)) << p.lat_deg << " " << p.lon_deg;
    if (k % 16 == 0) {
      ASSERT_EQ(a.WaterComponent(p), b.WaterComponent(p)) << p.lat_deg << " " << p.lon_deg;
    }
  }
  for (const LatLon& p : {kUpolu, kMoorea, kTongatapu, kAtiu}) {
    auto sa = a.SnapToConnectedSea(p, 10), sb = b.SnapToConnectedSea(p, 10);
    ASSERT_TRUE(sa.ok() && sb.ok()) << sa.status() << sb.status();
    EXPECT_EQ(sa->to.lat_deg, sb->to.lat_deg);
    EXPECT_EQ(sa->to.lon_deg, sb->to.lon_deg);
    EXPECT_EQ(sa->reason, sb->reason);
  }
  // Ends in the open sea need no water graph: Build leaves it to the first look-up.
  o.water_points = {{-16, -160}, {-15, -155}};
  auto open = LandMask::Build(CoastResolution::kIntermediate, box, o);
  ASSERT_TRUE(open.ok()) << open.status();
  EXPECT_EQ(alongside, 2);
  EXPECT_TRUE((*open)->InOpenSeaCell({-16, -160}));
  // A bad thread count is refused before any work.
  o.threads = 0;
  auto bad = LandMask::Build(CoastResolution::kIntermediate, box, o);
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("threads 0"));
  EXPECT_EQ(alongside, 2);
}

TEST(LandMask, WorksAcrossTheAntimeridian) {
  REQUIRE_GSHHG();
  // Fiji and Tonga, the region written with unwrapped longitudes past 180.
  auto mask = LandMask::Build(CoastResolution::kIntermediate, {-22, -15, 176, 186});
  ASSERT_TRUE(mask.ok()) << mask.status();
  const LandMask& m = **mask;
  const Coastline& c = m.coastline();
  for (const LatLon& p : {kVitiLevu, LatLon{-16.90, 179.99}, LatLon{-16.90, 180.05},
                          LatLon{-16.90, -179.95}, LatLon{-16.85, -179.90}}) {
    EXPECT_TRUE(m.Contains(p));
    EXPECT_TRUE(m.IsLand(p)) << p.lat_deg << " " << p.lon_deg;
    EXPECT_EQ(m.ClearanceNm(p), 0);
  }
  EXPECT_FALSE(m.IsLand({-16.85, -179.60}));
  // Clearance near Taveuni, measured across the seam: a lower bound, and not zero.
  const LatLon east{-16.85, -179.40};  // about 30 nm east of Taveuni
  const double exact = c.DistanceToCoastNm(east, 100);
  EXPECT_GT(m.ClearanceNm(east), 5);
  EXPECT_LE(m.ClearanceNm(east), exact);
  EXPECT_FALSE(m.ArcIsClear({-16.90, 179.80}, {-16.90, -179.80}, 25));
  EXPECT_TRUE(m.ArcIsClear({-17.30, 179.90}, {-17.30, -179.70}, 20));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> lat(-21.5, -15.5), lon(177, 185.5), brg(0, 360),
      len(1, 80);
  for (int k = 0; k < 3000; ++k) {
    const LatLon a{lat(rng), lon(rng) - (k % 2 ? 360 : 0)};
    const LatLon b = DestinationPoint(a, brg(rng), len(rng));
    ASSERT_EQ(m.IsLand(a), c.IsLand(a));
    ASSERT_EQ(m.ArcIsClear(a, b, HaversineNm(a, b) + 1e-9), !c.SegmentCrossesLand(a, b)) << k;
  }
}

TEST(LandMask, ClearanceIsATightishLowerBound) {
  REQUIRE_GSHHG();
  auto mask = LandMask::Build(CoastResolution::kIntermediate, {-20, -13, -152, -144});
  ASSERT_TRUE(mask.ok()) << mask.status();
  const LandMask& m = **mask;
  // 30 nm south-west of Tahiti's coast the clearance is within 20 % (plus two cells) of the
  // true distance.
  const LatLon p{-18.2, -149.9};
  const double exact = m.coastline().DistanceToCoastNm(p, 200);
  ASSERT_TRUE(std::isfinite(exact));
  const double clear = m.ClearanceNm(p);
  EXPECT_LE(clear, exact);
  EXPECT_GE(clear, 0.8 * exact - 2 * m.cell_nm()) << exact;
}

TEST(LandMask, NearestSeaAndLimits) {
  REQUIRE_GSHHG();
  auto mask = LandMask::Build(CoastResolution::kIntermediate, kSouthPacific);
  ASSERT_TRUE(mask.ok()) << mask.status();
  auto sea = (*mask)->NearestSea(kTongatapu, 3.0);
  ASSERT_TRUE(sea.ok()) << sea.status();
  EXPECT_FALSE((*mask)->IsLand(*sea));
  EXPECT_LT(HaversineNm(*sea, kTongatapu), 3.0);
  auto refused = (*mask)->NearestSea(kTongatapu, 0.1);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr("limit of 0.10 nm"));
  auto at_sea = (*mask)->NearestSea({-20, -165}, 0);
  ASSERT_TRUE(at_sea.ok());
}

TEST(LandMask, RefusesACoastlineThatDoesNotCoverTheRegion) {
  REQUIRE_GSHHG();
  auto small = Load(CoastResolution::kIntermediate, {-22, -21, -176, -175});
  ASSERT_TRUE(small);
  auto m = LandMask::Build(small, {-25, -10, -180, -140});
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), absl::StatusCode::kFailedPrecondition);
  auto bad = LandMask::Build(small, {-21.5, -21.6, -176, -175});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
}

// ---------------------------------------------------------------------------------------------
// GridLand

struct GridCase {
  std::shared_ptr<const RouteGrid> grid;
  std::shared_ptr<const LandMask> mask;
  std::shared_ptr<const GridLand> land;
};

GridCase BuildCase(LatLon a, LatLon b, double dn, const char* name,
                   Lattice lattice = Lattice::kPaper,
                   std::optional<double> half_width_nm = std::nullopt) {
  GridCase gc;
  gc.grid = BuildGrid(a, b, dn, half_width_nm, lattice);
  if (!gc.grid) return gc;
  const auto t0 = std::chrono::steady_clock::now();
  auto mask = LandMask::Build(CoastResolution::kIntermediate, gc.grid->bounding_box());
  const auto t1 = std::chrono::steady_clock::now();
  EXPECT_TRUE(mask.ok()) << mask.status();
  if (!mask.ok()) return gc;
  gc.mask = *mask;
  auto land = GridLand::Build(*gc.grid, *gc.mask);
  const auto t2 = std::chrono::steady_clock::now();
  EXPECT_TRUE(land.ok()) << land.status();
  if (!land.ok()) return gc;
  gc.land = *land;
  std::printf(
      "[ land ] %s %s d_n %.0f: %d x %d nodes, %lld arcs; mask %.1f ms; GridLand %.1f ms: %lld "
      "land nodes, %lld blocked arcs, %lld arcs tested exactly, %.2f MB\n",
      name, LatticeName(lattice), dn, gc.grid->ranks(), gc.grid->nodes_per_rank(),
      static_cast<long long>(gc.grid->arc_count()), Ms(t0, t1), Ms(t1, t2),
      static_cast<long long>(gc.land->land_node_count()),
      static_cast<long long>(gc.land->blocked_arc_count()),
      static_cast<long long>(gc.land->arcs_tested()), gc.land->MemoryBytes() / 1e6);
  return gc;
}

// Every flagged arc really crosses land; a sample of clear arcs really does not; the counts add
// up.
void CheckGridLand(const GridCase& gc, int clear_samples) {
  const RouteGrid& g = *gc.grid;
  const GridLand& l = *gc.land;
  const Coastline& c = gc.mask->coastline();
  const int n = g.ranks(), m = g.nodes_per_rank();
  int64_t land_nodes = 0;
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < m; ++j) {
      ASSERT_EQ(l.NodeOnLand(k, j), c.IsLand(g.node(k, j))) << k << " " << j;
      land_nodes += l.NodeOnLand(k, j);
    }
  }
  EXPECT_EQ(land_nodes, l.land_node_count());
  EXPECT_EQ(l.start_on_land(), c.IsLand(g.start()));
  EXPECT_EQ(l.finish_on_land(), c.IsLand(g.finish()));

  struct Arc {
    LatLon a, b;
    bool a_land, b_land;
  };
  std::vector<Arc> clear;
  int64_t blocked = 0;
  auto visit = [&](const LatLon& a, bool a_land, const LatLon& b, bool b_land, bool flag) {
    if (flag) {
      ASSERT_TRUE(c.SegmentCrossesLand(a, b) || b_land)
          << a.lat_deg << "," << a.lon_deg << " -> " << b.lat_deg << "," << b.lon_deg;
      if (!a_land && !b_land) ++blocked;
    } else {
      ASSERT_FALSE(a_land || b_land);
      clear.push_back({a, b, a_land, b_land});
    }
  };
  // Every arc of the lattice: S to all of rank 1, the cone's rows (flag j - arc_lo(i) for
  // destination j), all of rank n to F.
  const uint8_t* s = l.BlockedFromStart();
  for (int j = 0; j < m; ++j) {
    visit(g.start(), l.start_on_land(), g.node(0, j), l.NodeOnLand(0, j), s && s[j]);
  }
  for (int k = 0; k + 1 < n; ++k) {
    for (int i = 0; i < m; ++i) {
      const uint8_t* row = l.BlockedArcs(k, i);
      if (l.NodeOnLand(k, i)) {
        ASSERT_NE(row, nullptr);
      }
      for (int j = g.arc_lo(i); j <= g.arc_hi(i); ++j) {
        visit(g.node(k, i), l.NodeOnLand(k, i), g.node(k + 1, j), l.NodeOnLand(k + 1, j),
              row && row[j - g.arc_lo(i)]);
      }
    }
  }
  for (int i = 0; i < m; ++i) {
    visit(g.node(n - 1, i), l.NodeOnLand(n - 1, i), g.finish(), l.finish_on_land(),
          l.BlockedToFinish(i));
  }
  EXPECT_EQ(blocked, l.blocked_arc_count());
  std::mt19937 rng(3);
  std::shuffle(clear.begin(), clear.end(), rng);
  const int samples = std::min<int>(clear_samples, static_cast<int>(clear.size()));
  for (int k = 0; k < samples; ++k) {
    ASSERT_FALSE(c.SegmentCrossesLand(clear[k].a, clear[k].b))
        << clear[k].a.lat_deg << "," << clear[k].a.lon_deg << " -> " << clear[k].b.lat_deg << ","
        << clear[k].b.lon_deg;
  }
}

// The router's way: a grid between the given places, whose mask moves both ends to the sea
// (at most 5 nm), then the grid between the moved ends.
GridCase BuildSeaCase(LatLon a, LatLon b, double dn, const char* name,
                      Lattice lattice = Lattice::kPaper) {
  GridCase raw = BuildCase(a, b, dn, name, lattice);
  if (!raw.land) return raw;
  auto sa = raw.mask->NearestSea(a, 5), sb = raw.mask->NearestSea(b, 5);
  EXPECT_TRUE(sa.ok()) << sa.status();
  EXPECT_TRUE(sb.ok()) << sb.status();
  if (!sa.ok() || !sb.ok()) return {};
  std::printf("[ land ] %s: start moved %.2f nm, finish moved %.2f nm\n", name, HaversineNm(a, *sa),
              HaversineNm(b, *sb));
  return BuildCase(*sa, *sb, dn, name, lattice);
}

TEST(GridLand, MooreaToHivaOaThroughTheTuamotus) {
  REQUIRE_GSHHG();
  // As given, both places are on land at i: every arc from S and into F is blocked.
  GridCase raw = BuildCase(kMoorea, kHivaOa, 10, "Moorea -> Hiva Oa (as given)");
  ASSERT_TRUE(raw.land);
  EXPECT_TRUE(raw.land->start_on_land());
  EXPECT_TRUE(raw.land->finish_on_land());
  ASSERT_NE(raw.land->BlockedFromStart(), nullptr);
  for (int j = 0; j < raw.grid->nodes_per_rank(); ++j) {
    EXPECT_EQ(raw.land->BlockedFromStart()[j], 1);
    EXPECT_TRUE(raw.land->BlockedToFinish(j));
  }
  CheckGridLand(raw, 5000);

  GridCase gc = BuildSeaCase(kMoorea, kHivaOa, 10, "Moorea -> Hiva Oa");
  ASSERT_TRUE(gc.land);
  EXPECT_FALSE(gc.land->start_on_land());
  EXPECT_FALSE(gc.land->finish_on_land());
  // The lattice spans the western Tuamotus: many arcs cross atolls, a few nodes are on land.
  EXPECT_GT(gc.land->blocked_arc_count(), 10000);
  EXPECT_GT(gc.land->land_node_count(), 0);
  // Moorea lies next to S: some arcs from S cross it, most do not.
  const uint8_t* from_s = gc.land->BlockedFromStart();
  ASSERT_NE(from_s, nullptr);
  int blocked_from_s = 0;
  for (int j = 0; j < gc.grid->nodes_per_rank(); ++j) blocked_from_s += from_s[j];
  EXPECT_GT(blocked_from_s, 0);
  EXPECT_LT(blocked_from_s, gc.grid->nodes_per_rank());
  CheckGridLand(gc, 30000);
}

TEST(GridLand, ConvergingLatticeFlagsFollowTheCone) {
  REQUIRE_GSHHG();
  // Moorea -> Hiva Oa on the converging lattice: every flagged cone arc crosses land, a
  // sample of the clear ones does not, the counts add up.
  GridCase gc = BuildSeaCase(kMoorea, kHivaOa, 10, "Moorea -> Hiva Oa", Lattice::kConverging);
  ASSERT_TRUE(gc.land);
  EXPECT_EQ(gc.land->cone_half_nodes(), gc.grid->cone_half_nodes());
  EXPECT_GT(gc.land->blocked_arc_count(), 1000);
  CheckGridLand(gc, 30000);
  // A small grid checked arc by arc, every cone arc against the coastline itself: west of
  // Tongatapu to east of it through the island.
  GridCase small = BuildCase({-21.15, -175.75}, {-21.15, -174.55}, 2, "across Tongatapu",
                             Lattice::kConverging, 20.0);
  ASSERT_TRUE(small.land);
  EXPECT_GT(small.land->blocked_arc_count(), 100);
  EXPECT_LT(small.grid->arc_count(), 400'000);
  CheckGridLand(small, std::numeric_limits<int>::max());
}

TEST(GridLand, SuvaToNukualofaAcrossTheAntimeridian) {
  REQUIRE_GSHHG();
  GridCase gc = BuildSeaCase({-18.14, 178.42}, {-21.135, -175.20}, 10, "Suva -> Nuku'alofa");
  ASSERT_TRUE(gc.land);
  EXPECT_GT(gc.grid->bounding_box().lon_max_deg, 180.0);  // unwrapped across the seam
  EXPECT_GT(gc.land->blocked_arc_count(), 100);
  CheckGridLand(gc, 30000);
}

TEST(GridLand, UpoluToMooreaTimings) {
  REQUIRE_GSHHG();
  for (double dn : {20.0, 10.0}) {
    GridCase gc = BuildCase(kUpolu, kMoorea, dn, "Upolu -> Moorea");
    ASSERT_TRUE(gc.land);
    EXPECT_GT(gc.land->blocked_arc_count(), 0);
    if (dn == 20.0) CheckGridLand(gc, 20000);
  }
}

TEST(GridLand, TheMaskMustCoverTheGrid) {
  REQUIRE_GSHHG();
  auto g = BuildGrid(kMoorea, kHivaOa, 20);
  ASSERT_TRUE(g);
  auto mask = LandMask::Build(CoastResolution::kIntermediate, {-18, -17, -150, -149});
  ASSERT_TRUE(mask.ok()) << mask.status();
  auto land = GridLand::Build(*g, **mask);
  ASSERT_FALSE(land.ok());
  EXPECT_EQ(land.status().code(), absl::StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace wxroute
