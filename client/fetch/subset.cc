#include "client/fetch/subset.h"

#include <eccodes.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

namespace wxroute::fetch {
namespace {

struct HandleDeleter {
  void operator()(codes_handle* h) const { codes_handle_delete(h); }
};
using Handle = std::unique_ptr<codes_handle, HandleDeleter>;

uint64_t MessageLength(const unsigned char* b) {
  uint64_t len = 0;
  if (b[7] == 2) {
    for (int i = 8; i < 16; ++i) len = (len << 8) | b[i];
  } else {
    len = (uint64_t(b[4]) << 16) | (uint64_t(b[5]) << 8) | b[6];
  }
  return len;
}

double Wrap360(double x) {
  x = std::fmod(x, 360.0);
  return x < 0 ? x + 360.0 : x;
}

}  // namespace

StatusOr<std::string> SubsetGribMessages(const std::string& bytes, const BoundingBox& box,
                                         const std::string& what) {
  std::string out;
  size_t p = 0;
  int index = 0;
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  while (p + 16 <= bytes.size()) {
    ++index;
    const uint64_t len = MessageLength(data + p);
    if (len < 20 || len > bytes.size() - p) {
      return absl::DataLossError(
          absl::StrFormat("%s: GRIB message %d is cut short; cannot subset it", what, index));
    }
    Handle h(codes_handle_new_from_message_copy(nullptr, data + p, size_t(len)));
    p += len;
    if (!h) {
      return absl::DataLossError(
          absl::StrFormat("%s: ecCodes cannot read GRIB message %d", what, index));
    }
    char grid_type[64] = {};
    size_t gt_len = sizeof(grid_type);
    codes_get_string(h.get(), "gridType", grid_type, &gt_len);
    long ni = 0, nj = 0, j_pos = 0, i_neg = 0, j_consecutive = 0;
    double lat1 = 0, lon1 = 0, dx = 0, dy = 0;
    int err = codes_get_long(h.get(), "Ni", &ni);
    if (!err) err = codes_get_long(h.get(), "Nj", &nj);
    if (!err) err = codes_get_long(h.get(), "jScansPositively", &j_pos);
    if (!err) err = codes_get_long(h.get(), "iScansNegatively", &i_neg);
    if (!err) err = codes_get_long(h.get(), "jPointsAreConsecutive", &j_consecutive);
    if (!err) err = codes_get_double(h.get(), "latitudeOfFirstGridPointInDegrees", &lat1);
    if (!err) err = codes_get_double(h.get(), "longitudeOfFirstGridPointInDegrees", &lon1);
    if (!err) err = codes_get_double(h.get(), "iDirectionIncrementInDegrees", &dx);
    if (!err) err = codes_get_double(h.get(), "jDirectionIncrementInDegrees", &dy);
    if (std::strcmp(grid_type, "regular_ll") != 0 || err || i_neg != 0 || j_consecutive != 0 ||
        ni < 1 || nj < 1 || ni > 100000 || nj > 100000 || !(dx > 0) || !(dy > 0)) {
      return absl::UnimplementedError(absl::StrFormat(
          "%s: GRIB message %d is on a \"%s\" grid; --bbox cuts regular_ll grids scanned west to "
          "east only (for NOAA, --grib-filter subsets on the server instead)",
          what, index, grid_type));
    }
    // Rows inside [south, north], in file order.
    std::vector<long> rows;
    for (long j = 0; j < nj; ++j) {
      const double lat = lat1 + (j_pos ? 1.0 : -1.0) * double(j) * dy;
      if (lat >= box.south - 1e-6 && lat <= box.north + 1e-6) rows.push_back(j);
    }
    // Columns from west eastwards to east, wrapping round a global grid.
    const bool global = std::fabs(double(ni) * dx - 360.0) < dx * 0.5;
    const double span = box.east >= box.west ? box.east - box.west : box.east - box.west + 360.0;
    const double from = Wrap360(box.west - lon1);  // degrees east of the first column
    long i0 = long(std::ceil(from / dx - 1e-6));
    long count = long(std::floor((from + span) / dx + 1e-6)) - i0 + 1;
    std::vector<long> cols;
    for (long c = 0; c < count; ++c) {
      long i = i0 + c;
      if (global) i %= ni;
      if (i >= ni || (global && c >= ni)) break;
      cols.push_back(i);
    }
    if (rows.empty() || cols.empty()) {
      return InvalidArgument(
          "%s: --bbox %g,%g,%g,%g holds no grid point of GRIB message %d (its grid: %ld x %ld "
          "points from %g N %g E, every %g x %g deg)",
          what, box.south, box.west, box.north, box.east, index, nj, ni, lat1, lon1, dy, dx);
    }
    size_t n = 0;
    codes_get_size(h.get(), "values", &n);
    if (n != size_t(ni) * size_t(nj)) {
      return absl::DataLossError(absl::StrFormat(
          "%s: GRIB message %d holds %d values for %ld x %ld points", what, index, n, nj, ni));
    }
    std::vector<double> values(n);
    codes_get_double_array(h.get(), "values", values.data(), &n);
    std::vector<double> cut;
    cut.reserve(rows.size() * cols.size());
    for (long j : rows)
      for (long i : cols) cut.push_back(values[size_t(j) * size_t(ni) + size_t(i)]);
    const double new_lat1 = lat1 + (j_pos ? 1.0 : -1.0) * double(rows.front()) * dy;
    const double new_lat2 = lat1 + (j_pos ? 1.0 : -1.0) * double(rows.back()) * dy;
    const double new_lon1 = Wrap360(lon1 + double(cols.front()) * dx);
    const double new_lon2 = new_lon1 + double(cols.size() - 1) * dx;
    Handle c(codes_handle_clone(h.get()));
    if (!c) return absl::InternalError("ecCodes cannot copy a GRIB message");
    err = codes_set_long(c.get(), "Ni", long(cols.size()));
    if (!err) err = codes_set_long(c.get(), "Nj", long(rows.size()));
    if (!err) err = codes_set_double(c.get(), "latitudeOfFirstGridPointInDegrees", new_lat1);
    if (!err) err = codes_set_double(c.get(), "latitudeOfLastGridPointInDegrees", new_lat2);
    if (!err) err = codes_set_double(c.get(), "longitudeOfFirstGridPointInDegrees", new_lon1);
    if (!err) err = codes_set_double(c.get(), "longitudeOfLastGridPointInDegrees", new_lon2);
    if (!err) err = codes_set_double_array(c.get(), "values", cut.data(), cut.size());
    const void* msg = nullptr;
    size_t msg_len = 0;
    if (!err) err = codes_get_message(c.get(), &msg, &msg_len);
    if (err) {
      return absl::InternalError(absl::StrFormat("%s: ecCodes cannot re-encode GRIB message %d: %s",
                                                 what, index, codes_get_error_message(err)));
    }
    out.append(static_cast<const char*>(msg), msg_len);
  }
  if (p != bytes.size()) {
    return absl::DataLossError(absl::StrFormat("%s: bytes after the last GRIB message", what));
  }
  return out;
}

}  // namespace wxroute::fetch
