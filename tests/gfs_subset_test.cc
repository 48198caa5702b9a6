// The load benchmark's input generator (bench/gfs_subset.h) on a small file (1 deg, 3 steps):
// what wxroute reads from it through the dataset path a server uses (a manifest in
// <data_dir>/weather, LoadDataset) equals what ecCodes' own command-line tools read
// (grib_get_data for every point of every message, grid_get -l at chosen points), and equals
// the generator's stated construction from the real GFS field.
//
// Tolerances: wxroute stores values as float (relative 6e-8, so < 1e-5 m/s for winds under
// 100 m/s): against the tools, which print 10 significant digits, 1e-4 m/s. Against the
// construction: the messages are packed as the real GFS ones, decimalScaleFactor 2 (0.01 m/s
// steps, so rounding up to 0.005 m/s), hence 0.006 m/s.
#include "bench/gfs_subset.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "core/weather/dataset.h"
#include "core/weather/grib_reader.h"
#include "tests/process_support.h"
#include "tests/temp_dir.h"

namespace wxroute {
namespace {

using testing_support::ScopedTempDir;

const std::string kSource =
    std::string(WXROUTE_DATA_DIR) + "/weather/gfs_1p00_2023060112_f000.grib2";
constexpr double kToolTol = 1e-4;
constexpr double kPackTol = 0.006;

// The standard output of a command (run with /bin/sh); the test fails when it exits non-zero.
std::string RunTool(const std::string& command) {
  const testing_support::CliRun r = testing_support::RunCommand(command);
  EXPECT_EQ(r.exit_code, 0) << command;
  return r.out;
}

std::string Quote(const std::string& s) { return "'" + s + "'"; }

class GfsSubsetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    spec_.source_path = kSource;
    spec_.step_deg = 1.0;
    spec_.steps = 3;
    std::filesystem::create_directories(tmp_.File("weather"));
    grib_ = tmp_.File("weather/gfs_1p00_subset.grib2");
    auto info = bench::WriteGfsSubset(spec_, grib_);
    ASSERT_TRUE(info.ok()) << info.status();
    info_ = *info;
    std::ofstream(tmp_.File("weather/gfs-subset.json"))
        << R"({"id": "gfs-subset", "description": "generated", "licence": "public domain",
               "files": [{"path": "gfs_1p00_subset.grib2"}]})";
    auto ds = LoadDataset("gfs-subset", tmp_.path());
    ASSERT_TRUE(ds.ok()) << ds.status();
    dataset_ = *ds;
  }

  const GriddedField& Wind() const { return dataset_->weather()->wind(); }

  ScopedTempDir tmp_;
  bench::GfsSubsetSpec spec_;
  std::string grib_;
  bench::GfsSubsetInfo info_;
  std::shared_ptr<const Dataset> dataset_;
};

TEST_F(GfsSubsetTest, IsKeyedAsTheRealGfsFile) {
  EXPECT_EQ(info_.messages, 6);
  EXPECT_EQ(info_.nlat, 31);
  EXPECT_EQ(info_.nlon, 41);
  // Every key the issue names, by ecCodes' own grib_get; the real file says the same.
  const std::string keys =
      "-p discipline,parameterCategory,parameterNumber,typeOfFirstFixedSurface:l,"
      "scaledValueOfFirstFixedSurface,stepRange,packingType,Ni,Nj,centre ";
  EXPECT_EQ(RunTool("grib_get " + keys + Quote(grib_)),
            "0 2 2 103 10 0 grid_complex_spatial_differencing 41 31 kwbc\n"
            "0 2 3 103 10 0 grid_complex_spatial_differencing 41 31 kwbc\n"
            "0 2 2 103 10 3 grid_complex_spatial_differencing 41 31 kwbc\n"
            "0 2 3 103 10 3 grid_complex_spatial_differencing 41 31 kwbc\n"
            "0 2 2 103 10 6 grid_complex_spatial_differencing 41 31 kwbc\n"
            "0 2 3 103 10 6 grid_complex_spatial_differencing 41 31 kwbc\n");
  EXPECT_EQ(RunTool("grib_get " + keys + Quote(kSource)),
            "0 2 2 103 10 0 grid_complex_spatial_differencing 360 181 kwbc\n"
            "0 2 3 103 10 0 grid_complex_spatial_differencing 360 181 kwbc\n");
}

TEST_F(GfsSubsetTest, DatasetHasTheGridAndSteps) {
  const LatLonGrid& g = Wind().grid();
  EXPECT_EQ(g.nlat, 31);
  EXPECT_EQ(g.nlon, 41);
  EXPECT_DOUBLE_EQ(g.lat0_deg, 45);
  EXPECT_DOUBLE_EQ(g.dlat_deg, -1);
  EXPECT_DOUBLE_EQ(g.lon0_deg, 280);
  EXPECT_DOUBLE_EQ(g.dlon_deg, 1);
  const double run = 468228;  // 2023-06-01T12Z in epoch hours
  EXPECT_EQ(Wind().times_hours(), (std::vector<double>{run, run + 3, run + 6}));
  EXPECT_EQ(Wind().components(), 2);
}

// Every point of every message against grib_get_data (messages in file order: per step u, v).
TEST_F(GfsSubsetTest, EveryValueEqualsGribGetData) {
  std::istringstream in(RunTool("grib_get_data -F '%.10e' " + Quote(grib_)));
  std::string line;
  int message = -1;
  size_t point = 0, compared = 0;
  const LatLonGrid& g = Wind().grid();
  while (std::getline(in, line)) {
    if (line.find("Latitude") != std::string::npos) {
      ++message;
      point = 0;
      continue;
    }
    double lat = 0, lon = 0, value = 0;
    if (std::sscanf(line.c_str(), "%lf %lf %lf", &lat, &lon, &value) != 3) continue;
    ASSERT_LT(message, 6);
    const int row = static_cast<int>(point / size_t(g.nlon));
    const int col = static_cast<int>(point % size_t(g.nlon));
    ++point;
    ASSERT_NEAR(lat, g.lat0_deg + row * g.dlat_deg, 1e-6);
    ASSERT_NEAR(lon, g.lon0_deg + col * g.dlon_deg, 1e-6);
    const float got = Wind().value(size_t(message / 2), message % 2, row, col);
    ASSERT_NEAR(got, value, kToolTol) << "message " << message << " at " << lat << ", " << lon;
    ++compared;
  }
  EXPECT_EQ(compared, size_t(6) * 31 * 41);
}

// Chosen points through the sampling a solve uses, against grib_get -l (nearest point: the
// points are grid nodes), and against the construction from the real field.
TEST_F(GfsSubsetTest, ChosenPointsEqualGribGetAndTheConstruction) {
  auto real = ReadGribFile(kSource);
  ASSERT_TRUE(real.ok()) << real.status();
  const GriddedField& source = *real->fields.wind;
  struct Point {
    double lat, lon;
  };
  const double run = 468228;
  for (const Point p : {Point{30, 300}, Point{45, 280}, Point{15, 320}, Point{22, 297}}) {
    std::istringstream in(RunTool("grib_get -F '%.10e' -p step -l " + std::to_string(p.lat) + "," +
                                  std::to_string(p.lon) + ",1 " + Quote(grib_)));
    for (int message = 0; message < 6; ++message) {
      long step = -1;
      double tool = NAN;
      ASSERT_TRUE(in >> step >> tool) << "grib_get output ends at message " << message;
      const int k = message / 2, comp = message % 2;
      ASSERT_EQ(step, k * 3);
      WeatherSample s;
      ASSERT_TRUE(dataset_->weather()->Sample(p.lat, p.lon, run + step, TimeInterpolation::kLinear,
                                              {}, &s));
      const double got = comp == 0 ? s.wind_u_mps : s.wind_v_mps;
      EXPECT_NEAR(got, tool, kToolTol) << p.lat << ", " << p.lon << " step " << step;
      // The construction: the real field, bilinear at the displaced point.
      double dlat = 0, dlon = 0;
      bench::Displacement(double(step), &dlat, &dlon);
      double want[2] = {};
      ASSERT_TRUE(source.Sample(p.lat - dlat, p.lon - dlon, run, TimeInterpolation::kLinear, want));
      EXPECT_NEAR(got, want[comp], kPackTol) << p.lat << ", " << p.lon << " step " << step;
    }
  }
}

// What a server warms ecCodes on at start-up: the first GRIB file of each dataset (here the
// generated one and the shipped GFS datasets; the ERA-Interim one is NetCDF).
TEST_F(GfsSubsetTest, WarmUpReadsTheFirstGribFileOfEachDataset) {
  EXPECT_EQ(GribFilesToWarm(tmp_.path()),
            (std::vector<std::string>{tmp_.File("weather/gfs_1p00_subset.grib2")}));
  const std::vector<std::string> shipped = GribFilesToWarm(WXROUTE_DATA_DIR);
  ASSERT_EQ(shipped.size(), 2u);
  for (const std::string& f : shipped) EXPECT_EQ(f.substr(f.size() - 6), ".grib2") << f;
  EXPECT_TRUE(WarmGribLibrary(shipped).ok());
  const Status missing = WarmGribLibrary({tmp_.File("nothing.grib2"), shipped[0]});
  EXPECT_EQ(missing.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(missing.message().find("nothing.grib2"), std::string_view::npos) << missing;
  const Status not_grib = WarmGribLibrary({tmp_.File("weather/gfs-subset.json")});
  EXPECT_EQ(not_grib.code(), absl::StatusCode::kInvalidArgument) << not_grib;
}

}  // namespace
}  // namespace wxroute
