#include "core/weather/gridded_field.h"

#include <algorithm>
#include <cmath>

#include "core/common/units.h"

namespace wxroute {

bool LatLonGrid::IsGlobal() const { return std::fabs(nlon * dlon_deg - 360.0) < 1e-6 * 360.0; }

bool SameGrid(const LatLonGrid& a, const LatLonGrid& b) {
  auto within = [](double difference, double x) {
    return std::fabs(difference) <= kSameGridTolerance * std::max(1.0, std::fabs(x));
  };
  return a.nlat == b.nlat && a.nlon == b.nlon && within(a.lat0_deg - b.lat0_deg, a.lat0_deg) &&
         within(a.dlat_deg - b.dlat_deg, a.dlat_deg) &&
         within(std::remainder(a.lon0_deg - b.lon0_deg, 360.0), a.lon0_deg) &&
         within(a.dlon_deg - b.dlon_deg, a.dlon_deg);
}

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
  f.global_ = grid.IsGlobal();
  f.plane_ = size_t(grid.nlat) * size_t(grid.nlon);
  f.values_ = std::move(values);
  return f;
}

bool GriddedField::Locate(double lat_deg, double lon_deg, double* row, double* col) const {
  const double r = (lat_deg - grid_.lat0_deg) / grid_.dlat_deg;
  if (!(r >= -1e-9 && r <= grid_.nlat - 1 + 1e-9)) return false;
  const double c = Wrap360(lon_deg - grid_.lon0_deg) / grid_.dlon_deg;
  if (!global_) {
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

bool GriddedField::Find(double lat_deg, double lon_deg, double t_hours, TimeInterpolation interp,
                        FieldPoint* p) const {
  if (!std::isfinite(t_hours)) return false;
  double row = 0, col = 0;
  if (!Locate(lat_deg, lon_deg, &row, &col)) return false;
  const auto& ts = times_hours_;
  if (t_hours < ts.front() || t_hours > ts.back()) return false;
  // The corners and their weights.
  const int nlat = grid_.nlat, nlon = grid_.nlon;
  const int r0 = std::min(static_cast<int>(row), nlat - 2);
  const double wr = row - r0;
  int c0 = static_cast<int>(col);
  int c1;
  double wc;
  if (global_) {
    c0 %= nlon;
    c1 = (c0 + 1) % nlon;
    wc = col - std::floor(col);
  } else {
    c0 = std::min(c0, nlon - 2);
    c1 = c0 + 1;
    wc = col - c0;
  }
  const size_t row0 = size_t(r0) * nlon, row1 = size_t(r0 + 1) * nlon;
  p->cell[0] = row0 + c0;
  p->cell[1] = row0 + c1;
  p->cell[2] = row1 + c0;
  p->cell[3] = row1 + c1;
  p->weight[0] = (1 - wr) * (1 - wc);
  p->weight[1] = (1 - wr) * wc;
  p->weight[2] = wr * (1 - wc);
  p->weight[3] = wr * wc;
  // The time steps.
  p->two_steps = false;
  p->step_weight = 0;
  if (ts.size() == 1) {
    p->step_lo = p->step_hi = 0;
    return true;
  }
  size_t hi = static_cast<size_t>(std::upper_bound(ts.begin(), ts.end(), t_hours) - ts.begin());
  if (hi >= ts.size()) hi = ts.size() - 1;  // t == last step
  const size_t lo = hi - 1;
  const double w = (t_hours - ts[lo]) / (ts[hi] - ts[lo]);
  size_t one = lo;
  if (interp == TimeInterpolation::kNearest) {
    one = w > 0.5 ? hi : lo;
  } else if (w == 1) {
    one = hi;
  } else if (w != 0) {
    p->step_lo = lo;
    p->step_hi = hi;
    p->step_weight = w;
    p->two_steps = true;
    return true;
  }
  p->step_lo = p->step_hi = one;
  return true;
}

bool GriddedField::SampleStep(const FieldPoint& p, size_t t, int first, int count,
                              double* out) const {
  // A corner with zero weight is not used, so a point on a grid line next to a masked value
  // still has data; a masked corner with any weight makes the point "no data".
  for (int k = 0; k < count; ++k) {
    const float* plane = &values_[(t * components_ + size_t(first + k)) * plane_];
    double sum = 0;
    for (int q = 0; q < 4; ++q) {
      if (p.weight[q] == 0) continue;
      const float v = plane[p.cell[q]];
      if (std::isnan(v)) return false;
      sum += p.weight[q] * double(v);
    }
    out[k] = sum;
  }
  return true;
}

bool GriddedField::SampleAt(const FieldPoint& p, int first, int count, double* out) const {
  if (!p.two_steps) return SampleStep(p, p.step_lo, first, count, out);
  double a[8], b[8];
  if (!SampleStep(p, p.step_lo, first, count, a) || !SampleStep(p, p.step_hi, first, count, b)) {
    return false;
  }
  const double w = p.step_weight;
  for (int k = 0; k < count; ++k) out[k] = (1 - w) * a[k] + w * b[k];
  return true;
}

bool GriddedField::Sample(double lat_deg, double lon_deg, double t_hours, TimeInterpolation interp,
                          double* out) const {
  FieldPoint p;
  return Find(lat_deg, lon_deg, t_hours, interp, &p) && SampleAt(p, 0, components_, out);
}

bool GriddedField::SameAxes(const GriddedField& other) const {
  const LatLonGrid &a = grid_, &b = other.grid_;
  return a.lat0_deg == b.lat0_deg && a.dlat_deg == b.dlat_deg && a.nlat == b.nlat &&
         a.lon0_deg == b.lon0_deg && a.dlon_deg == b.dlon_deg && a.nlon == b.nlon &&
         times_hours_ == other.times_hours_;
}

}  // namespace wxroute
