#include "core/common/time_utc.h"

#include <cmath>

#include "absl/time/time.h"

namespace wxroute {

StatusOr<double> ParseUtcHours(std::string_view text) {
  // absl's %Ez accepts "Z" as well as numeric offsets.
  static constexpr const char* kFormats[] = {
      "%Y-%m-%d%ET%H:%M:%E*S%Ez",
      "%Y-%m-%d%ET%H:%M%Ez",
      "%Y-%m-%d%ET%H%Ez",
  };
  const std::string input(text);
  absl::Time t;
  std::string err;
  for (const char* format : kFormats) {
    if (absl::ParseTime(format, input, absl::UTCTimeZone(), &t, &err)) {
      return absl::ToDoubleHours(t - absl::UnixEpoch());
    }
  }
  if (absl::ParseTime("%Y-%m-%d", input, absl::UTCTimeZone(), &t, &err)) {
    return absl::ToDoubleHours(t - absl::UnixEpoch());
  }
  return InvalidArgument(
      "time '%s' is not an ISO-8601 UTC timestamp; allowed: YYYY-MM-DDTHH:MM[:SS]Z (or an "
      "offset such as +10:00), or a date YYYY-MM-DD",
      input);
}

std::string FormatUtcHours(double epoch_hours, bool seconds) {
  if (!std::isfinite(epoch_hours)) return "never";
  const double rounded =
      seconds ? std::round(epoch_hours * 3600.0) / 3600.0 : std::round(epoch_hours * 60.0) / 60.0;
  const absl::Time t = absl::UnixEpoch() + absl::Seconds(std::llround(rounded * 3600.0));
  return absl::FormatTime(seconds ? "%Y-%m-%dT%H:%M:%SZ" : "%Y-%m-%dT%H:%MZ", t,
                          absl::UTCTimeZone());
}

}  // namespace wxroute
