#include "core/cost/wave_factor.h"

#include <cmath>

namespace wxroute {

double WaveSpeedFactor(double hs_m) {
  static constexpr double kHs[] = {0.2, 0.6, 1.5, 2.3, 4.2, 8.2};
  static constexpr double kRetained[] = {1.00, 0.99, 0.97, 0.94, 0.83, 0.60};
  constexpr int kCount = 6;
  if (!(hs_m > kHs[0])) return kRetained[0];
  if (hs_m >= kHs[kCount - 1]) return kRetained[kCount - 1];
  int i = 1;
  while (hs_m > kHs[i]) ++i;
  const double w = (hs_m - kHs[i - 1]) / (kHs[i] - kHs[i - 1]);
  return (1 - w) * kRetained[i - 1] + w * kRetained[i];
}

}  // namespace wxroute
