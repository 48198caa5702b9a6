#include "core/land/coastline.h"

#include <hdf5.h>
#include <netcdf.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <mutex>
#include <type_traits>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/str_join.h"
#include "core/common/units.h"
#include "core/weather/netcdf_reader.h"

namespace wxroute {
namespace {

constexpr int kTilesPerBin = 20;  // tile index: 1/20 of a bin (0.25 deg at i)
constexpr double kPushOffNm = 0.01;

Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double Dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double Norm(const Vec3& a) { return std::sqrt(Dot(a, a)); }
Vec3 Scale(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
Vec3 Add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 Normalized(const Vec3& a) { return Scale(a, 1.0 / Norm(a)); }
// Angle between two unit vectors, accurate at small angles.
double Angle(const Vec3& a, const Vec3& b) { return std::atan2(Norm(Cross(a, b)), Dot(a, b)); }

// x (on the great circle with normal n through p and q) lies on the minor arc p -> q.
bool OnArc(const Vec3& p, const Vec3& q, const Vec3& n, const Vec3& x) {
  return Dot(Cross(p, x), n) >= 0 && Dot(Cross(x, q), n) >= 0;
}

// Distance in radians from unit vector p to the minor great-circle arc c-d, and the nearest point.
double ArcDistance(const Vec3& p, const Vec3& c, const Vec3& d, Vec3* nearest) {
  const Vec3 m = Cross(c, d);
  const double mn = Norm(m);
  if (mn > 1e-15) {
    const Vec3 u = Scale(m, 1.0 / mn);
    const double h = Dot(p, u);
    const Vec3 proj = Add(p, Scale(u, -h));
    const double pn = Norm(proj);
    if (pn > 1e-15) {
      const Vec3 x = Scale(proj, 1.0 / pn);
      if (OnArc(c, d, m, x)) {
        *nearest = x;
        return std::asin(std::min(1.0, std::fabs(h)));
      }
    }
  }
  const double dc = Angle(p, c), dd = Angle(p, d);
  *nearest = dc <= dd ? c : d;
  return std::min(dc, dd);
}

// The point at angle t (radians) from a towards b along their great circle; u is the unit
// tangent at a towards b.
Vec3 AlongArc(const Vec3& a, const Vec3& u, double t) {
  return Add(Scale(a, std::cos(t)), Scale(u, std::sin(t)));
}

Status NcError(const std::string& path, const char* what, const std::string& why) {
  return InvalidArgument("GSHHG file %s: cannot read %s: %s; it is not a GMT binned GSHHG file",
                         path, what, why);
}

// A GSHHG file open for reading, under NetcdfMutex(). The files are netCDF-4, that is HDF5:
// they are read with the HDF5 library directly, which opens only the variables read (nc_open
// reads the metadata of every object in the file: 14 ms of the first request's ~18 ms of
// coastline loading, docs/lattice.md "The first request"). A file HDF5 does not recognise
// (netCDF-3, or not netCDF at all) goes through netCDF-C as before, which names the problem.
class GshhgFile {
 public:
  explicit GshhgFile(std::string path) : path_(std::move(path)) {}
  GshhgFile(const GshhgFile&) = delete;
  GshhgFile& operator=(const GshhgFile&) = delete;
  ~GshhgFile() {
    for (hid_t d : datasets_) H5Dclose(d);
    if (h5_ >= 0) H5Fclose(h5_);
    if (nc_ >= 0) nc_close(nc_);
  }

  Status Open() {
    if (H5Fis_hdf5(path_.c_str()) > 0) {
      h5_ = H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      if (h5_ >= 0) return absl::OkStatus();
    }
    if (int e = nc_open(path_.c_str(), NC_NOWRITE, &nc_); e != NC_NOERR) {
      nc_ = -1;
      return InvalidArgument("GSHHG file %s cannot be opened as netCDF: %s", path_, nc_strerror(e));
    }
    return absl::OkStatus();
  }

  // The variable `name` (a handle for Range).
  Status Var(const char* name, int* var) {
    if (h5_ < 0) {
      if (int e = nc_inq_varid(nc_, name, var); e != NC_NOERR) {
        return NcError(path_, name, nc_strerror(e));
      }
      return absl::OkStatus();
    }
    const hid_t d =
        H5Lexists(h5_, name, H5P_DEFAULT) > 0 ? H5Dopen2(h5_, name, H5P_DEFAULT) : H5I_INVALID_HID;
    if (d < 0) return NcError(path_, name, "no such variable");
    *var = static_cast<int>(datasets_.size());
    datasets_.push_back(d);
    return absl::OkStatus();
  }

  // The first value of the one-dimensional variable `name`.
  Status Scalar(const char* name, int* value) {
    int var = -1;
    if (Status s = Var(name, &var); !s.ok()) return s;
    std::vector<int> one;
    if (Status s = Range(var, name, 0, 1, &one); !s.ok()) return s;
    *value = one[0];
    return absl::OkStatus();
  }

  // Values start..start+count-1 of the one-dimensional variable var.
  template <typename T>
  Status Range(int var, const char* name, size_t start, size_t count, std::vector<T>* out) {
    static_assert(std::is_same_v<T, int> || std::is_same_v<T, short>);
    out->resize(count);
    if (count == 0) return absl::OkStatus();
    if (h5_ < 0) {
      const size_t s[1] = {start}, c[1] = {count};
      int e = NC_NOERR;
      if constexpr (std::is_same_v<T, int>) {
        e = nc_get_vara_int(nc_, var, s, c, out->data());
      } else {
        e = nc_get_vara_short(nc_, var, s, c, out->data());
      }
      if (e != NC_NOERR) return NcError(path_, name, nc_strerror(e));
      return absl::OkStatus();
    }
    const hid_t d = datasets_[size_t(var)];
    const hid_t space = H5Dget_space(d);
    hsize_t dims[1] = {0};
    const bool one_dim = space >= 0 && H5Sget_simple_extent_ndims(space) == 1 &&
                         H5Sget_simple_extent_dims(space, dims, nullptr) == 1;
    if (!one_dim || start > dims[0] || count > dims[0] - start) {
      if (space >= 0) H5Sclose(space);
      return NcError(path_, name,
                     absl::StrFormat("values %d..%d asked of a variable of %d", start,
                                     start + count, one_dim ? dims[0] : 0));
    }
    const hsize_t h_start[1] = {start}, h_count[1] = {count};
    herr_t e = H5Sselect_hyperslab(space, H5S_SELECT_SET, h_start, nullptr, h_count, nullptr);
    const hid_t memory = H5Screate_simple(1, h_count, nullptr);
    if (e >= 0 && memory >= 0) {
      e = H5Dread(d, std::is_same_v<T, int> ? H5T_NATIVE_INT : H5T_NATIVE_SHORT, memory, space,
                  H5P_DEFAULT, out->data());
    }
    if (memory >= 0) H5Sclose(memory);
    H5Sclose(space);
    if (e < 0 || memory < 0) return NcError(path_, name, "HDF5 read error");
    return absl::OkStatus();
  }

 private:
  std::string path_;
  hid_t h5_ = H5I_INVALID_HID;
  int nc_ = -1;
  std::vector<hid_t> datasets_;
};

}  // namespace

bool GreatCircleArcsMeet(const Vec3& p, const Vec3& q, const Vec3& n, const Vec3& c,
                         const Vec3& d) {
  const double sc = Dot(n, c), sd = Dot(n, d);
  if ((sc > 0 && sd > 0) || (sc < 0 && sd < 0)) return false;
  const Vec3 m = Cross(c, d);
  if (sc == 0 && sd == 0) {  // c-d on the great circle of p-q (or degenerate)
    if (OnArc(p, q, n, c) || OnArc(p, q, n, d)) return true;
    const Vec3 mo = Dot(m, n) >= 0 ? n : Scale(n, -1.0);
    return Norm(m) > 0 && OnArc(c, d, mo, p);
  }
  const double sp = Dot(m, p), sq = Dot(m, q);
  if ((sp > 0 && sq > 0) || (sp < 0 && sq < 0)) return false;
  if (sp == 0 && sq == 0) return false;  // degenerate edge off the arc's circle
  // The crossing of the two great circles lies on both arcs or on neither (antipodes).
  return Dot(Add(p, q), Add(c, d)) > 0;
}

StatusOr<CoastResolution> ParseCoastResolution(const std::string& text) {
  const std::string t = absl::AsciiStrToLower(text);
  if (t == "c" || t == "crude") return CoastResolution::kCrude;
  if (t == "l" || t == "low") return CoastResolution::kLow;
  if (t == "i" || t == "intermediate") return CoastResolution::kIntermediate;
  if (t == "h" || t == "high") return CoastResolution::kHigh;
  if (t == "f" || t == "full") return CoastResolution::kFull;
  return InvalidArgument(
      "coastline resolution \"%s\" is not known; allowed: c (crude), l (low), i (intermediate), "
      "h (high), f (full)",
      text);
}

const char* CoastResolutionLetter(CoastResolution r) {
  switch (r) {
    case CoastResolution::kCrude:
      return "c";
    case CoastResolution::kLow:
      return "l";
    case CoastResolution::kIntermediate:
      return "i";
    case CoastResolution::kHigh:
      return "h";
    case CoastResolution::kFull:
      return "f";
  }
  return "?";
}

const char* CoastResolutionName(CoastResolution r) {
  switch (r) {
    case CoastResolution::kCrude:
      return "crude";
    case CoastResolution::kLow:
      return "low";
    case CoastResolution::kIntermediate:
      return "intermediate";
    case CoastResolution::kHigh:
      return "high";
    case CoastResolution::kFull:
      return "full";
  }
  return "?";
}

const char* CoastResolutionPackage(CoastResolution r) {
  switch (r) {
    case CoastResolution::kHigh:
      return "gmt-gshhg-high";
    case CoastResolution::kFull:
      return "gmt-gshhg-full";
    default:
      return "gmt-gshhg-low";
  }
}

std::string GshhgFileName(CoastResolution r) {
  return std::string("binned_GSHHS_") + CoastResolutionLetter(r) + ".nc";
}

std::vector<std::string> GshhgSearchDirs() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("WXROUTE_GSHHG_DIR"); env != nullptr && env[0] != '\0') {
    dirs.emplace_back(env);
  }
  dirs.emplace_back("/usr/share/gmt-gshhg");
  dirs.emplace_back("/usr/share/gshhg-gmt-nc4");
  return dirs;
}

StatusOr<std::string> FindGshhgFile(CoastResolution r) {
  return FindGshhgFile(r, GshhgSearchDirs());
}

StatusOr<std::string> FindGshhgFile(CoastResolution r, const std::vector<std::string>& dirs) {
  const std::string name = GshhgFileName(r);
  for (const std::string& dir : dirs) {
    const std::filesystem::path path = std::filesystem::path(dir) / name;
    std::error_code ec;
    if (std::filesystem::is_regular_file(path, ec)) return path.string();
  }
  return absl::NotFoundError(absl::StrFormat(
      "the GSHHG %s-resolution coastline %s was not found in %s; install the Debian package %s "
      "(apt-get install %s) or set WXROUTE_GSHHG_DIR to the directory that holds it",
      CoastResolutionName(r), name,
      dirs.empty() ? std::string("(no directories)") : absl::StrJoin(dirs, ", "),
      CoastResolutionPackage(r), CoastResolutionPackage(r)));
}

StatusOr<std::shared_ptr<const Coastline>> Coastline::Load(CoastResolution r,
                                                           const BoundingBox& region) {
  StatusOr<std::string> path = FindGshhgFile(r);
  if (!path.ok()) return path.status();
  return LoadFile(*path, r, region);
}

namespace {

// The header scalars of a binned GSHHG file.
struct GshhgHeader {
  int bin_minutes = 0, nx = 0, ny = 0, n_bins = 0, n_seg = 0, n_pt = 0;
};

// Reads the header scalars and checks that they describe a whole-globe grid of bins.
Status ReadGshhgHeader(GshhgFile& file, const std::string& path, GshhgHeader* h) {
  for (auto [name, value] :
       {std::pair{"Bin_size_in_minutes", &h->bin_minutes},
        std::pair{"N_bins_in_360_longitude_range", &h->nx},
        std::pair{"N_bins_in_180_degree_latitude_range", &h->ny},
        std::pair{"N_bins_in_file", &h->n_bins}, std::pair{"N_segments_in_file", &h->n_seg},
        std::pair{"N_points_in_file", &h->n_pt}}) {
    if (Status s = file.Scalar(name, value); !s.ok()) return s;
  }
  if (h->bin_minutes <= 0 || h->nx <= 0 || h->ny <= 0 || int64_t{h->nx} * h->bin_minutes != 21600 ||
      int64_t{h->ny} * h->bin_minutes != 10800 || int64_t{h->n_bins} != int64_t{h->nx} * h->ny ||
      h->n_seg < 0 || h->n_pt < 0) {
    return InvalidArgument(
        "GSHHG file %s is inconsistent: bins of %d minutes, %d x %d bins, %d bins in file", path,
        h->bin_minutes, h->nx, h->ny, h->n_bins);
  }
  return absl::OkStatus();
}

// Handles of the per-bin and per-segment variables.
struct GshhgVars {
  int levels = -1, nseg = -1, first = -1, info = -1, start = -1, dx = -1, dy = -1;
};

Status OpenGshhgVars(GshhgFile& file, GshhgVars* v) {
  for (auto [name, var] : {std::pair{"Embedded_node_levels_in_a_bin", &v->levels},
                           std::pair{"N_segments_in_a_bin", &v->nseg},
                           std::pair{"Id_of_first_segment_in_a_bin", &v->first},
                           std::pair{"Embedded_npts_levels_exit_entry_for_a_segment", &v->info},
                           std::pair{"Id_of_first_point_in_a_segment", &v->start},
                           std::pair{"Relative_longitude_from_SW_corner_of_bin", &v->dx},
                           std::pair{"Relative_latitude_from_SW_corner_of_bin", &v->dy}}) {
    if (Status s = file.Var(name, var); !s.ok()) return s;
  }
  return absl::OkStatus();
}

// The per-bin tables of the whole file.
struct BinTables {
  std::vector<short> levels, nseg;
  std::vector<int> first;
};

Status ReadBinTables(GshhgFile& file, const GshhgVars& v, int n_bins, BinTables* t) {
  if (Status s = file.Range(v.levels, "Embedded_node_levels_in_a_bin", 0, n_bins, &t->levels);
      !s.ok())
    return s;
  if (Status s = file.Range(v.nseg, "N_segments_in_a_bin", 0, n_bins, &t->nseg); !s.ok()) return s;
  if (Status s = file.Range(v.first, "Id_of_first_segment_in_a_bin", 0, n_bins, &t->first); !s.ok())
    return s;
  return absl::OkStatus();
}

// The loaded frame: whole bin columns from the region's west edge, and the bin rows it spans.
struct BinFrame {
  double bs = 0;  // bin size, degrees
  int nx = 0;     // bins in 360 degrees of longitude
  double west = 0;
  int cols = 0, row_north = 0, row_south = 0;

  // The GSHHG bin number of frame column q in bin row `row`.
  int Index(int row, int q) const {
    int gcol = static_cast<int>(std::lround((west + q * bs) / bs)) % nx;
    if (gcol < 0) gcol += nx;
    return row * nx + gcol;
  }
};

BinFrame ComputeFrame(const BoundingBox& region, double bs, int nx, int ny) {
  BinFrame f;
  f.bs = bs;
  f.nx = nx;
  const double width = region.lon_max_deg - region.lon_min_deg;
  f.west = std::floor(region.lon_min_deg / bs) * bs;
  if (width >= 360.0 - 1e-9) {
    f.cols = nx;
  } else {
    const double east = std::ceil(region.lon_max_deg / bs) * bs;
    f.cols = std::clamp(static_cast<int>(std::lround((east - f.west) / bs)), 1, nx);
    if (f.west + f.cols * bs < region.lon_max_deg && f.cols < nx) ++f.cols;
  }
  f.row_north =
      std::clamp(static_cast<int>(std::floor((90.0 - region.lat_max_deg) / bs)), 0, ny - 1);
  f.row_south =
      std::clamp(static_cast<int>(std::floor((90.0 - region.lat_min_deg) / bs)), 0, ny - 1);
  return f;
}

// Whether bin `index` has segments and they lie within the file's n_seg.
bool BinSegmentsOk(const BinTables& t, int n_seg, int index) {
  const int ns = t.nseg[index], fs = t.first[index];
  return ns > 0 && fs >= 0 && int64_t{fs} + ns <= n_seg;
}

// The segment info and first points of every loaded bin whose segments are valid, segments
// lo..hi-1 of the file.
struct SegmentSpan {
  int64_t lo = std::numeric_limits<int64_t>::max(), hi = 0;
  std::vector<int> info, start;
};

// Each netCDF read costs tens of microseconds whatever its size, so the segments of every
// loaded bin are read in one span and the points of each bin row in one span, rather than
// four reads per bin; the checks in LoadBin are the same, in the same order.
Status ReadSegmentSpan(GshhgFile& file, const GshhgVars& v, const BinTables& t, const BinFrame& f,
                       int n_seg, SegmentSpan* span) {
  for (int row = f.row_north; row <= f.row_south; ++row) {
    for (int q = 0; q < f.cols; ++q) {
      const int index = f.Index(row, q);
      if (!BinSegmentsOk(t, n_seg, index)) continue;
      span->lo = std::min<int64_t>(span->lo, t.first[index]);
      span->hi = std::max<int64_t>(span->hi, int64_t{t.first[index]} + t.nseg[index]);
    }
  }
  if (span->hi > span->lo) {
    if (Status s = file.Range(v.info, "segment info", span->lo, span->hi - span->lo, &span->info);
        !s.ok())
      return s;
    if (Status s =
            file.Range(v.start, "segment points", span->lo, span->hi - span->lo, &span->start);
        !s.ok())
      return s;
  }
  return absl::OkStatus();
}

// What loading the bins reads from and appends to.
struct LoadContext {
  const std::string& path;
  const GshhgHeader& header;
  const BinTables& tables;
  const SegmentSpan& span;
  const BinFrame& frame;
  double scale;
  std::vector<CoastVertex>* vertices;
  std::vector<CoastEdge>* edges;
};

// The points of one bin row's bins (those whose segments are valid), points p0..p1-1 of the file.
struct RowPoints {
  int64_t p0 = std::numeric_limits<int64_t>::max(), p1 = 0;
  std::vector<short> dx, dy;
};

Status ReadRowPoints(GshhgFile& file, const GshhgVars& v, const LoadContext& c, int row,
                     RowPoints* rp) {
  const BinTables& t = c.tables;
  for (int q = 0; q < c.frame.cols; ++q) {
    const int index = c.frame.Index(row, q);
    if (!BinSegmentsOk(t, c.header.n_seg, index)) continue;
    for (int s = 0; s < t.nseg[index]; ++s) {
      const int64_t st = c.span.start[size_t(t.first[index] - c.span.lo + s)];
      const int64_t n =
          static_cast<unsigned>(c.span.info[size_t(t.first[index] - c.span.lo + s)]) >> 9;
      if (st < 0 || st + n > c.header.n_pt) continue;
      rp->p0 = std::min(rp->p0, st);
      rp->p1 = std::max(rp->p1, st + n);
    }
  }
  if (rp->p1 > rp->p0) {
    if (Status s = file.Range(v.dx, "point longitudes", rp->p0, rp->p1 - rp->p0, &rp->dx); !s.ok())
      return s;
    if (Status s = file.Range(v.dy, "point latitudes", rp->p0, rp->p1 - rp->p0, &rp->dy); !s.ok())
      return s;
  }
  return absl::OkStatus();
}

// One bin's segment info, first points and point offsets, reused from bin to bin.
struct BinScratch {
  std::vector<int> info, start;
  std::vector<short> dx, dy;
};

// Appends segment s of the bin (file segment fs + s; its points from p0 in scratch) to the
// vertices and edges, and its west-side endpoints to bin->west.
Status AppendSegment(const LoadContext& c, const BinScratch& b, int fs, int s, int64_t p0,
                     Coastline::Bin* bin) {
  const unsigned u = static_cast<unsigned>(b.info[s]);
  const int n = static_cast<int>(u >> 9);
  const int level = (u >> 6) & 7;
  const int entry = (u >> 3) & 7;
  const int exit = u & 7;
  if (level < 1 || level > 4 || n < 2) return absl::OkStatus();  // 5-6: Antarctic grounding line
  if (entry > 4 || exit > 4) {
    return InvalidArgument("GSHHG file %s is inconsistent: segment %d has sides %d, %d", c.path,
                           fs + s, entry, exit);
  }
  std::vector<CoastVertex>& vertices = *c.vertices;
  std::vector<CoastEdge>& edges = *c.edges;
  const uint32_t v0 = static_cast<uint32_t>(vertices.size());
  for (int k = 0; k < n; ++k) {
    const size_t idx = size_t(b.start[s] - p0 + k);
    CoastVertex cv;
    cv.lon_deg = bin->lon_w + static_cast<unsigned short>(b.dx[idx]) * c.scale;
    cv.lat_deg = bin->lat_s + static_cast<unsigned short>(b.dy[idx]) * c.scale;
    cv.v = VecFromLatLon({cv.lat_deg, cv.lon_deg});
    vertices.push_back(cv);
  }
  const auto lv = static_cast<uint8_t>(level);
  for (int k = 0; k + 1 < n; ++k) {
    edges.push_back({v0 + k, v0 + k + 1, lv});
  }
  if (entry == 4) {  // closed polygon: close it if the file does not repeat the point
    const CoastVertex& a = vertices[v0 + n - 1];
    const CoastVertex& z = vertices[v0];
    if (a.lon_deg != z.lon_deg || a.lat_deg != z.lat_deg) edges.push_back({v0 + n - 1, v0, lv});
  } else {
    if (entry == 3) bin->west.emplace_back(vertices[v0].lat_deg, lv);
    if (exit == 3) bin->west.emplace_back(vertices[v0 + n - 1].lat_deg, lv);
  }
  return absl::OkStatus();
}

// Loads frame column q of bin row `row` (its points in rp) into *bin, appending its vertices
// and edges.
Status LoadBin(const LoadContext& c, const RowPoints& rp, int row, int q, BinScratch* b,
               Coastline::Bin* bin) {
  const double bs = c.frame.bs;
  bin->lon_w = c.frame.west + q * bs;
  bin->lat_s = 90.0 - (row + 1) * bs;
  bin->index = c.frame.Index(row, q);
  const unsigned bits = static_cast<unsigned short>(c.tables.levels[bin->index]);
  bin->corner[0] = (bits >> 9) & 7;
  bin->corner[1] = (bits >> 6) & 7;
  bin->corner[2] = (bits >> 3) & 7;
  bin->corner[3] = bits & 7;
  bin->edge_begin = static_cast<uint32_t>(c.edges->size());
  const int ns = c.tables.nseg[bin->index], fs = c.tables.first[bin->index];
  const int n_seg = c.header.n_seg, n_pt = c.header.n_pt;
  if (ns < 0 || (ns > 0 && (fs < 0 || int64_t{fs} + ns > n_seg))) {
    return InvalidArgument("GSHHG file %s is inconsistent: bin %d has segments %d..%d of %d",
                           c.path, bin->index, fs, fs + ns, n_seg);
  }
  if (ns > 0) {
    const int64_t lo = c.span.lo;
    b->info.assign(c.span.info.begin() + (fs - lo), c.span.info.begin() + (fs - lo + ns));
    b->start.assign(c.span.start.begin() + (fs - lo), c.span.start.begin() + (fs - lo + ns));
    int64_t p0 = std::numeric_limits<int64_t>::max(), p1 = 0;
    for (int s = 0; s < ns; ++s) {
      const int64_t n = static_cast<unsigned>(b->info[s]) >> 9;
      if (b->start[s] < 0 || b->start[s] + n > n_pt) {
        return InvalidArgument("GSHHG file %s is inconsistent: segment %d has points %d..%d of %d",
                               c.path, fs + s, b->start[s], b->start[s] + n, n_pt);
      }
      p0 = std::min<int64_t>(p0, b->start[s]);
      p1 = std::max<int64_t>(p1, b->start[s] + n);
    }
    if (p1 > p0) {
      b->dx.assign(rp.dx.begin() + (p0 - rp.p0), rp.dx.begin() + (p1 - rp.p0));
      b->dy.assign(rp.dy.begin() + (p0 - rp.p0), rp.dy.begin() + (p1 - rp.p0));
    }
    for (int s = 0; s < ns; ++s) {
      if (Status st = AppendSegment(c, *b, fs, s, p0, bin); !st.ok()) return st;
    }
  }
  bin->edge_end = static_cast<uint32_t>(c.edges->size());
  std::sort(bin->west.begin(), bin->west.end());
  return absl::OkStatus();
}

}  // namespace

StatusOr<std::shared_ptr<const Coastline>> Coastline::LoadFile(const std::string& path,
                                                               CoastResolution r,
                                                               const BoundingBox& region) {
  if (Status s = ValidateBoundingBox(region, "coastline region"); !s.ok()) return s;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrFormat(
        "GSHHG file %s does not exist; the %s resolution comes with the Debian package %s", path,
        CoastResolutionName(r), CoastResolutionPackage(r)));
  }

  auto coast = std::shared_ptr<Coastline>(new Coastline());
  coast->resolution_ = r;
  coast->path_ = path;

  std::lock_guard<std::mutex> lock(NetcdfMutex());
  GshhgFile file(path);
  if (Status s = file.Open(); !s.ok()) return s;
  GshhgHeader header;
  if (Status s = ReadGshhgHeader(file, path, &header); !s.ok()) return s;
  const double bs = header.bin_minutes / 60.0;
  const double scale = bs / 65535.0;
  coast->bin_deg_ = bs;
  coast->bins_per_row_ = header.nx;
  coast->bin_rows_ = header.ny;

  GshhgVars vars;
  if (Status s = OpenGshhgVars(file, &vars); !s.ok()) return s;
  BinTables tables;
  if (Status s = ReadBinTables(file, vars, header.n_bins, &tables); !s.ok()) return s;

  const BinFrame frame = ComputeFrame(region, bs, header.nx, header.ny);
  coast->frame_west_ = frame.west;
  coast->frame_cols_ = frame.cols;
  coast->row_north_ = frame.row_north;
  coast->row_south_ = frame.row_south;
  const int rows = coast->row_south_ - coast->row_north_ + 1;
  coast->bin_slot_.assign(size_t(rows) * coast->frame_cols_, -1);

  SegmentSpan span;
  if (Status s = ReadSegmentSpan(file, vars, tables, frame, header.n_seg, &span); !s.ok()) return s;

  const LoadContext context{path,          header, tables, span, frame, scale, &coast->vertices_,
                            &coast->edges_};
  BinScratch scratch;
  for (int row = coast->row_north_; row <= coast->row_south_; ++row) {
    RowPoints points;
    if (Status s = ReadRowPoints(file, vars, context, row, &points); !s.ok()) return s;
    for (int q = 0; q < coast->frame_cols_; ++q) {
      Bin bin;
      if (Status s = LoadBin(context, points, row, q, &scratch, &bin); !s.ok()) return s;
      coast->bin_slot_[size_t(row - coast->row_north_) * coast->frame_cols_ + q] =
          static_cast<int32_t>(coast->bins_.size());
      coast->bins_.push_back(std::move(bin));
    }
  }
  coast->BuildIndexes();
  return std::shared_ptr<const Coastline>(std::move(coast));
}

void Coastline::BuildIndexes() {
  const double bh = bin_deg_ / kBands;
  for (Bin& bin : bins_) {
    bin.band_start.assign(kBands + 1, 0);
    auto band_range = [&](const CoastEdge& e, int* b0, int* b1) {
      const double y0 = std::min(vertices_[e.a].lat_deg, vertices_[e.b].lat_deg);
      const double y1 = std::max(vertices_[e.a].lat_deg, vertices_[e.b].lat_deg);
      *b0 = std::clamp(static_cast<int>(std::floor((y0 - bin.lat_s) / bh)), 0, kBands - 1);
      *b1 = std::clamp(static_cast<int>(std::floor((y1 - bin.lat_s) / bh)), 0, kBands - 1);
    };
    for (uint32_t e = bin.edge_begin; e < bin.edge_end; ++e) {
      int b0 = 0, b1 = 0;
      band_range(edges_[e], &b0, &b1);
      for (int b = b0; b <= b1; ++b) ++bin.band_start[b + 1];
    }
    for (int b = 0; b < kBands; ++b) bin.band_start[b + 1] += bin.band_start[b];
    bin.band_edges.resize(bin.band_start[kBands]);
    std::vector<uint32_t> fill(bin.band_start.begin(), bin.band_start.end() - 1);
    for (uint32_t e = bin.edge_begin; e < bin.edge_end; ++e) {
      int b0 = 0, b1 = 0;
      band_range(edges_[e], &b0, &b1);
      for (int b = b0; b <= b1; ++b) bin.band_edges[fill[b]++] = e;
    }
  }

  for (uint32_t e = 0; e < edges_.size(); ++e) {
    if (edges_[e].level == 1) land_edges_.push_back(e);
  }
  tile_deg_ = bin_deg_ / kTilesPerBin;
  tile_cols_ = frame_cols_ * kTilesPerBin;
  tile_rows_ = (row_south_ - row_north_ + 1) * kTilesPerBin;
  tile_lat0_ = 90.0 - (row_south_ + 1) * bin_deg_;
  tile_start_.assign(size_t(tile_cols_) * tile_rows_ + 1, 0);
  auto tile_range = [&](const CoastEdge& e, int* c0, int* c1, int* r0, int* r1) {
    const CoastVertex& a = vertices_[e.a];
    const CoastVertex& b = vertices_[e.b];
    // The edge's great circle leaves its vertices' box by at most its bulge.
    const double len_nm = Angle(a.v, b.v) * kEarthRadiusNm;
    const double lat_hi = std::min(89.0, std::max(std::fabs(a.lat_deg), std::fabs(b.lat_deg)));
    const double bulge_deg =
        (len_nm * len_nm * std::tan(DegToRad(lat_hi)) / (8 * kEarthRadiusNm) + 0.01) / 60.0;
    const double eps = bulge_deg / std::cos(DegToRad(std::min(89.0, lat_hi + bulge_deg)));
    *c0 = std::clamp(static_cast<int>(std::floor(
                         (std::min(a.lon_deg, b.lon_deg) - eps - frame_west_) / tile_deg_)),
                     0, tile_cols_ - 1);
    *c1 = std::clamp(static_cast<int>(std::floor(
                         (std::max(a.lon_deg, b.lon_deg) + eps - frame_west_) / tile_deg_)),
                     0, tile_cols_ - 1);
    *r0 = std::clamp(static_cast<int>(std::floor(
                         (std::min(a.lat_deg, b.lat_deg) - eps - tile_lat0_) / tile_deg_)),
                     0, tile_rows_ - 1);
    *r1 = std::clamp(static_cast<int>(std::floor(
                         (std::max(a.lat_deg, b.lat_deg) + eps - tile_lat0_) / tile_deg_)),
                     0, tile_rows_ - 1);
  };
  for (uint32_t e : land_edges_) {
    int c0, c1, r0, r1;
    tile_range(edges_[e], &c0, &c1, &r0, &r1);
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) ++tile_start_[size_t(r) * tile_cols_ + c + 1];
  }
  for (size_t t = 0; t + 1 < tile_start_.size(); ++t) tile_start_[t + 1] += tile_start_[t];
  tile_edges_.resize(tile_start_.back());
  std::vector<uint32_t> fill(tile_start_.begin(), tile_start_.end() - 1);
  for (uint32_t e : land_edges_) {
    int c0, c1, r0, r1;
    tile_range(edges_[e], &c0, &c1, &r0, &r1);
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) tile_edges_[fill[size_t(r) * tile_cols_ + c]++] = e;
  }
}

template <typename Fn>
void Coastline::ForEachLandEdgeInBox(double lon0, double lon1, double lat0, double lat1,
                                     Fn&& fn) const {
  const double frame_east = frame_west_ + frame_cols_ * bin_deg_;
  const double frame_south = tile_lat0_, frame_north = tile_lat0_ + tile_rows_ * tile_deg_;
  if (lat1 < frame_south || lat0 > frame_north) return;
  const int r0 =
      std::clamp(static_cast<int>(std::floor((lat0 - tile_lat0_) / tile_deg_)), 0, tile_rows_ - 1);
  const int r1 =
      std::clamp(static_cast<int>(std::floor((lat1 - tile_lat0_) / tile_deg_)), 0, tile_rows_ - 1);
  for (double shift : {0.0, -360.0, 360.0}) {
    const double x0 = lon0 + shift, x1 = lon1 + shift;
    if (x1 < frame_west_ || x0 > frame_east) continue;
    const int c0 =
        std::clamp(static_cast<int>(std::floor((x0 - frame_west_) / tile_deg_)), 0, tile_cols_ - 1);
    const int c1 =
        std::clamp(static_cast<int>(std::floor((x1 - frame_west_) / tile_deg_)), 0, tile_cols_ - 1);
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        const size_t t = size_t(r) * tile_cols_ + c;
        for (uint32_t k = tile_start_[t]; k < tile_start_[t + 1]; ++k) {
          if (fn(tile_edges_[k])) return;
        }
      }
    }
  }
}

BoundingBox Coastline::covered() const {
  return {90.0 - (row_south_ + 1) * bin_deg_, 90.0 - row_north_ * bin_deg_, frame_west_,
          frame_west_ + frame_cols_ * bin_deg_};
}

double Coastline::FrameLon(double lon_deg) const {
  return frame_west_ + Wrap360(lon_deg - frame_west_);
}

const Coastline::Bin* Coastline::BinAt(double frame_lon, double lat) const {
  if (!(lat >= -90.0 && lat <= 90.0)) return nullptr;
  const int q = static_cast<int>(std::floor((frame_lon - frame_west_) / bin_deg_));
  if (q < 0 || q >= frame_cols_) return nullptr;
  const int row = std::min(static_cast<int>(std::floor((90.0 - lat) / bin_deg_)), bin_rows_ - 1);
  if (row < row_north_ || row > row_south_) return nullptr;
  const int32_t slot = bin_slot_[size_t(row - row_north_) * frame_cols_ + q];
  return slot < 0 ? nullptr : &bins_[slot];
}

bool Coastline::Covers(const LatLon& p) const {
  return BinAt(FrameLon(p.lon_deg), p.lat_deg) != nullptr;
}

bool Coastline::CoversBox(const BoundingBox& box) const {
  const BoundingBox c = covered();
  if (box.lat_min_deg < c.lat_min_deg || box.lat_max_deg > c.lat_max_deg) return false;
  if (frame_cols_ == bins_per_row_) return true;
  const double x0 = FrameLon(box.lon_min_deg);
  return x0 + (box.lon_max_deg - box.lon_min_deg) <= c.lon_max_deg + 1e-9;
}

bool Coastline::LandParityAt(const Bin& bin, double x, double y) const {
  bool land = bin.corner[0] >= 1;
  for (const auto& [wy, level] : bin.west) {
    if (wy > y) break;
    if (level == 1) land = !land;
  }
  const int b = std::clamp(static_cast<int>(std::floor((y - bin.lat_s) / (bin_deg_ / kBands))), 0,
                           kBands - 1);
  for (uint32_t k = bin.band_start[b]; k < bin.band_start[b + 1]; ++k) {
    const CoastEdge& e = edges_[bin.band_edges[k]];
    if (e.level != 1) continue;
    const CoastVertex& p = vertices_[e.a];
    const CoastVertex& q = vertices_[e.b];
    if ((p.lat_deg > y) != (q.lat_deg > y)) {
      const double xc =
          p.lon_deg + (y - p.lat_deg) * (q.lon_deg - p.lon_deg) / (q.lat_deg - p.lat_deg);
      if (xc < x) land = !land;
    }
  }
  return land;
}

bool Coastline::IsLand(const LatLon& p) const {
  const double x = FrameLon(p.lon_deg);
  const Bin* bin = BinAt(x, p.lat_deg);
  return bin != nullptr && LandParityAt(*bin, x, p.lat_deg);
}

int Coastline::Level(const LatLon& p) const {
  const double x = FrameLon(p.lon_deg), y = p.lat_deg;
  const Bin* bin = BinAt(x, y);
  if (bin == nullptr) return 0;
  // Shoreline crossings on the path SW corner -> north along the west side -> east to p, keyed
  // by the distance along that path.
  std::vector<std::pair<double, int>> events;
  for (const auto& [wy, level] : bin->west) {
    if (wy > y) break;
    events.emplace_back(wy - bin->lat_s, level);
  }
  const int b = std::clamp(static_cast<int>(std::floor((y - bin->lat_s) / (bin_deg_ / kBands))), 0,
                           kBands - 1);
  for (uint32_t k = bin->band_start[b]; k < bin->band_start[b + 1]; ++k) {
    const CoastEdge& e = edges_[bin->band_edges[k]];
    const CoastVertex& u = vertices_[e.a];
    const CoastVertex& v = vertices_[e.b];
    if ((u.lat_deg > y) != (v.lat_deg > y)) {
      const double xc =
          u.lon_deg + (y - u.lat_deg) * (v.lon_deg - u.lon_deg) / (v.lat_deg - u.lat_deg);
      if (xc < x) events.emplace_back(2.0 * bin_deg_ + (xc - bin->lon_w), e.level);
    }
  }
  std::sort(events.begin(), events.end());
  int level = bin->corner[0];
  for (const auto& [key, l] : events) level = level >= l ? l - 1 : l;
  return std::clamp(level, 0, 4);
}

bool Coastline::SegmentCrossesLand(const LatLon& a, const LatLon& b) const {
  if (IsLand(a)) return true;
  const Vec3 A = VecFromLatLon(a), B = VecFromLatLon(b);
  const Vec3 n = Cross(A, B);
  const double theta = std::atan2(Norm(n), Dot(A, B));
  if (theta < 1e-12) return false;
  const Vec3 u = Normalized(Cross(n, A));
  const double piece_rad = DegToRad(tile_deg_) * 0.5;
  const int pieces = std::max(1, static_cast<int>(std::ceil(theta / piece_rad)));
  const double piece_nm = theta / pieces * kEarthRadiusNm;
  double x_prev = FrameLon(a.lon_deg), y_prev = a.lat_deg;
  bool hit = false;
  for (int k = 1; k <= pieces && !hit; ++k) {
    const LatLon p = k == pieces ? b : LatLonFromVec(AlongArc(A, u, theta * k / pieces));
    const double x = x_prev + Wrap180(p.lon_deg - x_prev);
    const double y = p.lat_deg;
    const double lat_hi = std::min(89.9, std::max(std::fabs(y), std::fabs(y_prev)));
    // Margin: the piece's bulge off the lon/lat chord, plus slack.
    const double margin_nm =
        0.05 + piece_nm * piece_nm * std::tan(DegToRad(lat_hi)) / (8 * kEarthRadiusNm);
    const double mlat = margin_nm / 60.0;
    const double mlon = mlat / std::max(0.01, std::cos(DegToRad(lat_hi + mlat)));
    ForEachLandEdgeInBox(std::min(x, x_prev) - mlon, std::max(x, x_prev) + mlon,
                         std::min(y, y_prev) - mlat, std::max(y, y_prev) + mlat, [&](uint32_t e) {
                           const CoastEdge& edge = edges_[e];
                           hit = GreatCircleArcsMeet(A, B, n, vertices_[edge.a].v,
                                                     vertices_[edge.b].v);
                           return hit;
                         });
    x_prev = x;
    y_prev = y;
  }
  return hit;
}

double Coastline::DistanceToCoastNm(const LatLon& p, double search_nm) const {
  const Vec3 P = VecFromLatLon(p);
  const double mlat = search_nm / 60.0;
  const double mlon =
      mlat / std::max(0.01, std::cos(DegToRad(std::min(89.9, std::fabs(p.lat_deg) + mlat))));
  const double x = FrameLon(p.lon_deg);
  double best = std::numeric_limits<double>::infinity();
  ForEachLandEdgeInBox(x - mlon, x + mlon, p.lat_deg - mlat, p.lat_deg + mlat, [&](uint32_t e) {
    Vec3 nearest;
    const double d = ArcDistance(P, vertices_[edges_[e].a].v, vertices_[edges_[e].b].v, &nearest) *
                     kEarthRadiusNm;
    best = std::min(best, d);
    return false;
  });
  return best <= search_nm ? best : std::numeric_limits<double>::infinity();
}

StatusOr<LatLon> Coastline::NearestSea(const LatLon& p, double max_nm) const {
  if (!std::isfinite(p.lat_deg) || !std::isfinite(p.lon_deg) || !std::isfinite(max_nm) ||
      max_nm < 0) {
    return InvalidArgument(
        "NearestSea needs a finite point and a limit >= 0 nm, not (%g, %g) and %g", p.lat_deg,
        p.lon_deg, max_nm);
  }
  if (!IsLand(p)) return p;
  const Vec3 P = VecFromLatLon(p);
  const BoundingBox cov = covered();
  const double x = FrameLon(p.lon_deg);
  // Search rings of growing radius until a sea point is found (to report the distance needed
  // even beyond the limit), up to the whole loaded frame.
  const double whole_nm =
      60.0 * std::hypot(cov.lat_max_deg - cov.lat_min_deg, cov.lon_max_deg - cov.lon_min_deg);
  for (double radius = std::max(2.0 * max_nm, 5.0);; radius *= 4) {
    const double mlat = radius / 60.0;
    const double mlon =
        mlat / std::max(0.01, std::cos(DegToRad(std::min(89.9, std::fabs(p.lat_deg) + mlat))));
    std::vector<std::pair<double, uint32_t>> candidates;
    ForEachLandEdgeInBox(x - mlon, x + mlon, p.lat_deg - mlat, p.lat_deg + mlat, [&](uint32_t e) {
      Vec3 nearest;
      const double d = ArcDistance(P, vertices_[edges_[e].a].v, vertices_[edges_[e].b].v, &nearest);
      if (d * kEarthRadiusNm <= radius) candidates.emplace_back(d, e);
      return false;
    });
    std::sort(candidates.begin(), candidates.end());
    candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
    const double push = kPushOffNm / kEarthRadiusNm;
    for (size_t k = 0; k < candidates.size() && k < 64; ++k) {
      const CoastEdge& edge = edges_[candidates[k].second];
      const Vec3 &c = vertices_[edge.a].v, &d = vertices_[edge.b].v;
      Vec3 nearest;
      ArcDistance(P, c, d, &nearest);
      // First straight on from P through the nearest shoreline point; where that lands on land
      // (the nearest point is the tip of a narrow bay, say), the sea point nearest P on a small
      // circle around it (72 directions).
      std::vector<Vec3> tries;
      const Vec3 t = Cross(Cross(P, nearest), nearest);
      if (Norm(t) > 1e-15) tries.push_back(AlongArc(nearest, Normalized(t), push));
      Vec3 east = Cross({0, 0, 1}, nearest);
      if (Norm(east) < 1e-9) east = Cross({1, 0, 0}, nearest);
      east = Normalized(east);
      const Vec3 north = Cross(nearest, east);
      std::vector<std::pair<double, Vec3>> ring;
      for (int dir = 0; dir < 72; ++dir) {
        const double az = DegToRad(5.0 * dir);
        const Vec3 q = Normalized(
            Add(nearest, Scale(Add(Scale(east, std::cos(az)), Scale(north, std::sin(az))), push)));
        ring.emplace_back(Angle(P, q), q);
      }
      std::sort(ring.begin(), ring.end(),
                [](const auto& u, const auto& w) { return u.first < w.first; });
      for (const auto& [angle, q] : ring) tries.push_back(q);
      for (const Vec3& q : tries) {
        LatLon s = LatLonFromVec(q);
        if (IsLand(s) || !Covers(s)) continue;
        const double need = HaversineNm(p, s);
        if (need <= max_nm) return s;
        return absl::FailedPreconditionError(absl::StrFormat(
            "(%.5f, %.5f) is on land in the GSHHG %s-resolution shoreline; the nearest sea is "
            "%.2f nm away, beyond the limit of %.2f nm",
            p.lat_deg, p.lon_deg, CoastResolutionName(resolution_), need, max_nm));
      }
    }
    if (radius > whole_nm) break;
  }
  return absl::FailedPreconditionError(absl::StrFormat(
      "(%.5f, %.5f) is on land in the GSHHG %s-resolution shoreline and no sea was found in the "
      "loaded region (lat %g..%g, lon %g..%g); the limit is %.2f nm",
      p.lat_deg, p.lon_deg, CoastResolutionName(resolution_), cov.lat_min_deg, cov.lat_max_deg,
      cov.lon_min_deg, cov.lon_max_deg, max_nm));
}

}  // namespace wxroute
