// One or more scalar components on a regular latitude/longitude grid with a time axis, stored
// as float with NaN for missing values. The building block of gridded weather (synthetic fields
// now, GRIB and NetCDF readers later).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/weather/weather.h"

namespace wxroute {

struct LatLonGrid {
  double lat0_deg = 0;  // latitude of row 0
  double dlat_deg = 1;  // row step, positive (south to north) or negative (north to south)
  int nlat = 0;
  double lon0_deg = 0;  // longitude of column 0, any convention
  double dlon_deg = 1;  // column step, > 0 (west to east)
  int nlon = 0;
  // True when the columns wrap all the way round the globe (nlon * dlon == 360).
  bool IsGlobal() const;
};

// The tolerance of SameGrid, relative to the value compared (and at least this many degrees):
// GRIB2 stores coordinates in micro-degrees and NetCDF files often in single precision (about
// 7 digits), so the same grid written by two encoders differs by up to about 1e-6 of a value;
// grids meant to differ (steps of 0.01 degree or more) differ by far more.
inline constexpr double kSameGridTolerance = 1e-6;

// Whether two grids are one: the same numbers of rows and columns, and origin and steps within
// kSameGridTolerance * max(1, |value|) degrees of each other, the longitudes of the origin
// compared modulo 360 (-180 and 180 are the same column). The readers (GRIB, NetCDF) use it
// for the components of one field and the dataset loader for files joined along time. Pure.
bool SameGrid(const LatLonGrid& a, const LatLonGrid& b);

// A point and time located on a field's grid and time axis (GriddedField::Find): the four
// corners of the bilinear interpolation and their weights, and the one or two time steps with
// the weight of the later one. Fields with the same grid and time axis (SameAxes) share it, so
// a weather sample locates the point once for wind, waves and currents.
struct FieldPoint {
  size_t cell[4];  // corners' offsets within a plane (lat_index * nlon + lon_index)
  double weight[4];
  size_t step_lo = 0, step_hi = 0;
  double step_weight = 0;  // of step_hi; 0 when only step_lo is used
  bool two_steps = false;
};

class GriddedField {
 public:
  // values: [time][component][lat][lon], size times * components * nlat * nlon; NaN = missing.
  // times_hours strictly increasing epoch hours (one step is allowed: it covers that instant).
  static StatusOr<GriddedField> Create(std::string name, LatLonGrid grid,
                                       std::vector<double> times_hours, int components,
                                       std::vector<float> values);

  // Bilinear in space, linear or nearest in time, per component, into out[0..components).
  // False when outside the grid or the time axis, or when any grid value used is missing.
  bool Sample(double lat_deg, double lon_deg, double t_hours, TimeInterpolation interp,
              double* out) const;

  // Sample in two steps: Find locates the point and time (false when outside the grid or the
  // time axis), SampleAt interpolates components [first, first + count) there into
  // out[0..count) (false when any grid value used is missing). Find then SampleAt of every
  // component gives Sample's answer bit for bit.
  bool Find(double lat_deg, double lon_deg, double t_hours, TimeInterpolation interp,
            FieldPoint* point) const;
  bool SampleAt(const FieldPoint& point, int first, int count, double* out) const;
  // The same grid and time axis (exactly), so that a FieldPoint of one is valid for the other.
  bool SameAxes(const GriddedField& other) const;

  const std::string& name() const { return name_; }
  const LatLonGrid& grid() const { return grid_; }
  const std::vector<double>& times_hours() const { return times_hours_; }
  int components() const { return components_; }
  TimeCoverage time_coverage() const { return {times_hours_.front(), times_hours_.back()}; }
  float value(size_t t, int component, int lat_index, int lon_index) const {
    return values_[((t * components_ + component) * grid_.nlat + lat_index) * grid_.nlon +
                   lon_index];
  }

 private:
  GriddedField() = default;
  // Bilinear at one time step of components [first, first + count); false when masked.
  bool SampleStep(const FieldPoint& p, size_t t, int first, int count, double* out) const;
  bool Locate(double lat_deg, double lon_deg, double* row, double* col) const;

  std::string name_;
  LatLonGrid grid_;
  std::vector<double> times_hours_;
  int components_ = 0;
  bool global_ = false;  // grid_.IsGlobal()
  size_t plane_ = 0;     // nlat * nlon
  std::vector<float> values_;
};

}  // namespace wxroute
