// Aertssen-style speed retention against significant wave height (docs/paper-method.md §3 item 5):
// linear between the tabulated points, flat outside them.
#pragma once

namespace wxroute {

// Fraction of the polar speed retained in waves of significant height hs_m (metres).
// 1.0 for Hs <= 0.2 m, 0.60 for Hs >= 8.2 m. NaN is treated as calm water.
double WaveSpeedFactor(double hs_m);

}  // namespace wxroute
