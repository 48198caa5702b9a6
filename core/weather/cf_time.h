// Calendar arithmetic the weather file readers share: days from civil dates (GRIB validity
// dates, NetCDF reference times) and the CF time units of a NetCDF time coordinate
// ("hours since 1900-01-01 00:00:0.0").
#pragma once

#include <cstdint>
#include <string>

#include "core/common/status.h"

namespace wxroute {

// Days from 1970-01-01 to the proleptic Gregorian date y-m-d (H. Hinnant's days_from_civil).
// Any y; m in 1..12, d in 1..31 (not checked against the month). Pure.
int64_t DaysFromCivil(int64_t y, int64_t m, int64_t d);

// A CF time axis: time = reference_epoch_seconds + value * seconds_per_unit (UTC).
struct CfTimeUnits {
  double seconds_per_unit = 3600;
  double reference_epoch_seconds = 0;
};

// Parses CF time units "<unit> since <date>[ <time>][ <zone>]", e.g. "hours since 1900-01-01
// 00:00:0.0", "days since 1950-01-01", "seconds since 1970-01-01T00:00:00Z", in `calendar`
// ("" = standard, "standard", "gregorian" from 1582-10-15 on, or "proleptic_gregorian").
// Units seconds, minutes, hours or days; zones Z, UTC, GMT, +hh, +hh:mm, +hhmm. InvalidArgument
// starting with `where` (e.g. "time coordinate time of f.nc") for anything else. Pure.
StatusOr<CfTimeUnits> ParseCfTimeUnits(const std::string& units, const std::string& calendar,
                                       const std::string& where);

}  // namespace wxroute
