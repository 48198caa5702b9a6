// Waiting for a condition in a test, always with a bound (never a fixed sleep standing for one).
#pragma once

#include <chrono>
#include <thread>

namespace wxroute::testing_support {

// Polls `done` every `poll` until it holds or `bound` has passed; whether it held (asked once
// more at the bound).
template <typename F>
bool WaitUntil(F&& done, std::chrono::milliseconds bound,
               std::chrono::milliseconds poll = std::chrono::milliseconds(20)) {
  const auto until = std::chrono::steady_clock::now() + bound;
  while (std::chrono::steady_clock::now() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(poll);
  }
  return done();
}

}  // namespace wxroute::testing_support
