#include "core/weather/gridded_field.h"

#include <algorithm>
#include <cmath>

#include "core/common/units.h"

namespace wxroute {

bool LatLonGrid::IsGlobal() const { return std::fabs(nlon * dlon_deg - 360.0) < 1e-6 * 360.0; }

StatusOr<GriddedField> GriddedField::Create(std::string name, LatLonGrid grid,
                                            std::vector<double> times_hours, int components,
                                            std::vector<float> values) {
  if (grid.nlat < 2 || grid.nlon < 2) {
    return InvalidArgument("field '%s': grid is %d x %d; at least 2 x 2 points are needed", name,
                           grid.nlat, grid.nlon);
  }
  if (!std::isfinite(grid.dlat_deg) || grid.dlat_deg == 0 || !std::isfinite(grid.dlon_deg) ||
      grid.dlon_deg <= 0 || !std::isfinite(grid.lat0_deg) || !std::isfinite(grid.lon0_deg)) {
    return InvalidArgument("field '%s': grid steps must be finite, dlat != 0 and dlon > 0", name);
  }
  const double lat_end = grid.lat0_deg + grid.dlat_deg * (grid.nlat - 1);
  if (std::fabs(grid.lat0_deg) > 90 + 1e-9 || std::fabs(lat_end) > 90 + 1e-9) {
    return InvalidArgument("field '%s': latitudes %g..%g leave [-90, 90]", name, grid.lat0_deg,
                           lat_end);
  }
  if (grid.nlon * grid.dlon_deg > 360.0 + 1e-6) {
    return InvalidArgument("field '%s': %d columns of %g degrees span more than 360 degrees", name,
                           grid.nlon, grid.dlon_deg);
  }
  if (times_hours.empty()) return InvalidArgument("field '%s': no time steps", name);
  for (size_t i = 0; i < times_hours.size(); ++i) {
    if (!std::isfinite(times_hours[i]) || (i > 0 && !(times_hours[i] > times_hours[i - 1]))) {
      return InvalidArgument("field '%s': time steps must be finite and strictly increasing", name);
    }
  }
  if (components < 1 || components > 8) {
    return InvalidArgument("field '%s': %d components; 1 to 8 are allowed", name, components);
  }
  const size_t expected =
      times_hours.size() * size_t(components) * size_t(grid.nlat) * size_t(grid.nlon);
  if (values.size() != expected) {
    return InvalidArgument("field '%s': %d values where %d were expected", name, values.size(),
                           expected);
  }
  GriddedField f;
  f.name_ = std::move(name);
  f.grid_ = grid;
  f.times_hours_ = std::move(times_hours);
  f.components_ = components;
  f.values_ = std::move(values);
  return f;
}

bool GriddedField::Locate(double lat_deg, double lon_deg, double* row, double* col) const {
  const double r = (lat_deg - grid_.lat0_deg) / grid_.dlat_deg;
  if (!(r >= -1e-9 && r <= grid_.nlat - 1 + 1e-9)) return false;
  const double c = Wrap360(lon_deg - grid_.lon0_deg) / grid_.dlon_deg;
  if (!grid_.IsGlobal()) {
    // A regional grid: the point must lie between the first and last columns. A point just
    // west of column 0 wraps to nearly 360 degrees and is rejected here, as it should be.
    const double c_west = c - 360.0 / grid_.dlon_deg;  // the same point, measured westwards
    if (c <= grid_.nlon - 1 + 1e-9) {
      *col = std::min(c, double(grid_.nlon - 1));
    } else if (c_west >= -1e-9) {
      *col = 0;
    } else {
      return false;
    }
  } else {
    *col = c;
  }
  *row = std::clamp(r, 0.0, double(grid_.nlat - 1));
  return true;
}

bool GriddedField::SampleStep(size_t t, double row, double col, double* out) const {
  const int nlat = grid_.nlat, nlon = grid_.nlon;
  int r0 = std::min(static_cast<int>(row), nlat - 2);
  const double wr = row - r0;
  int c0 = static_cast<int>(col);
  int c1;
  double wc;
  if (grid_.IsGlobal()) {
    c0 %= nlon;
    c1 = (c0 + 1) % nlon;
    wc = col - std::floor(col);
  } else {
    c0 = std::min(c0, nlon - 2);
    c1 = c0 + 1;
    wc = col - c0;
  }
  // A corner with zero weight is not used, so a point on a grid line next to a masked value
  // still has data; a masked corner with any weight makes the point "no data".
  const double w[4] = {(1 - wr) * (1 - wc), (1 - wr) * wc, wr * (1 - wc), wr * wc};
  for (int comp = 0; comp < components_; ++comp) {
    const float v[4] = {value(t, comp, r0, c0), value(t, comp, r0, c1), value(t, comp, r0 + 1, c0),
                        value(t, comp, r0 + 1, c1)};
    double sum = 0;
    for (int q = 0; q < 4; ++q) {
      if (w[q] == 0) continue;
      if (std::isnan(v[q])) return false;
      sum += w[q] * double(v[q]);
    }
    out[comp] = sum;
  }
  return true;
}

bool GriddedField::Sample(double lat_deg, double lon_deg, double t_hours, TimeInterpolation interp,
                          double* out) const {
  if (!std::isfinite(t_hours)) return false;
  double row = 0, col = 0;
  if (!Locate(lat_deg, lon_deg, &row, &col)) return false;
  const auto& ts = times_hours_;
  if (t_hours < ts.front() || t_hours > ts.back()) return false;
  if (ts.size() == 1) return SampleStep(0, row, col, out);
  size_t hi = static_cast<size_t>(std::upper_bound(ts.begin(), ts.end(), t_hours) - ts.begin());
  if (hi >= ts.size()) hi = ts.size() - 1;  // t == last step
  const size_t lo = hi - 1;
  const double w = (t_hours - ts[lo]) / (ts[hi] - ts[lo]);
  if (interp == TimeInterpolation::kNearest) {
    return SampleStep(w > 0.5 ? hi : lo, row, col, out);
  }
  if (w == 0) return SampleStep(lo, row, col, out);
  if (w == 1) return SampleStep(hi, row, col, out);
  double a[8], b[8];
  if (!SampleStep(lo, row, col, a) || !SampleStep(hi, row, col, b)) return false;
  for (int comp = 0; comp < components_; ++comp) out[comp] = (1 - w) * a[comp] + w * b[comp];
  return true;
}

}  // namespace wxroute
