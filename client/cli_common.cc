#include "client/cli_common.h"

#include <charconv>
#include <cmath>
#include <iostream>

#include "absl/strings/str_split.h"

namespace wxroute::cli {

int ReportError(const std::string& command, const Status& status) {
  std::cerr << "wxroute " << command << ": " << status.message() << "\n";
  switch (status.code()) {
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kOutOfRange:
    case absl::StatusCode::kNotFound:
    case absl::StatusCode::kResourceExhausted:
    case absl::StatusCode::kFailedPrecondition:
      return kExitBadInput;
    case absl::StatusCode::kCancelled:
      return kExitCancelled;
    default:
      return kExitInternal;
  }
}

StatusOr<std::vector<double>> ParseNumberList(const std::string& text, const char* what) {
  std::vector<double> out;
  for (absl::string_view part : absl::StrSplit(text, ',')) {
    double v = 0;
    const char* begin = part.data();
    const char* end = part.data() + part.size();
    if (begin != end && *begin == '+') ++begin;
    auto [ptr, ec] = std::from_chars(begin, end, v);
    if (part.empty() || ec != std::errc() || ptr != end || !std::isfinite(v)) {
      return InvalidArgument("%s: '%s' is not a finite number (in '%s')", what, std::string(part),
                             text);
    }
    out.push_back(v);
  }
  return out;
}

StatusOr<LatLon> ParseLatLon(const std::string& text, const char* what) {
  auto numbers = ParseNumberList(text, what);
  if (!numbers.ok()) return numbers.status();
  if (numbers->size() != 2) {
    return InvalidArgument(
        "%s '%s' is not LAT,LON in decimal degrees (for example "
        "-13.917,-171.750)",
        what, text);
  }
  return LatLon{(*numbers)[0], (*numbers)[1]};
}

}  // namespace wxroute::cli
