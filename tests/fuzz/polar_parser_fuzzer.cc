// libFuzzer target: the polar parser and linter on arbitrary bytes. They must never crash, and
// must agree: the lint report is empty exactly when the parse succeeds.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "core/polar/polar_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto polar = wxroute::ParsePolarText(text, "fuzz.csv");
  const auto report = wxroute::LintPolarText(text, "fuzz.csv");
  if (polar.ok() != report.ok()) std::abort();
  if (polar.ok()) {
    // Any angle and wind speed gives a finite, non-negative speed.
    for (double twa : {-720.0, -1.0, 0.0, 45.5, 180.0, 1e9}) {
      for (double tws : {-1.0, 0.0, 7.3, 1e9}) {
        const double v = polar->SpeedKn(twa, tws);
        if (!(v >= 0) || v > 1e300) std::abort();
      }
    }
  }
  return 0;
}
