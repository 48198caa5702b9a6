// A reusable barrier for the threads of one solve that spins before it yields.
//
// Why not std::barrier: libstdc++'s barrier parks waiting threads on a futex, and waking them
// costs tens of microseconds on a virtual machine, paid once per rank: at d_n = 10 nm a rank's
// work is only about 25 us, so the wake-ups ate the whole gain of a second thread. Here waiting
// threads spin (with a pause instruction) for a bounded time, then fall back to yielding, so an
// oversubscribed machine still makes progress. The bound is short (kSpins pauses, tens of
// microseconds): with 200 000 a thread whose partner had lost its core spun for milliseconds at
// every barrier, and a two-thread solve on a loaded machine ran 10 times slower than one thread.
#pragma once

#include <atomic>
#include <thread>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace wxroute {

template <typename Completion>
class SpinBarrier {
 public:
  SpinBarrier(int parties, Completion completion)
      : parties_(parties), completion_(std::move(completion)) {}

  // Blocks until all parties have arrived; the last to arrive runs the completion first.
  void ArriveAndWait() {
    const unsigned phase = phase_.load(std::memory_order_acquire);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) + 1 == parties_) {
      completion_();
      arrived_.store(0, std::memory_order_relaxed);
      phase_.store(phase + 1, std::memory_order_release);
      return;
    }
    for (int spins = 0; phase_.load(std::memory_order_acquire) == phase; ++spins) {
      if (spins < kSpins) {
        Pause();
      } else {
        std::this_thread::yield();
      }
    }
  }

 private:
  static constexpr int kSpins = 4096;

  static void Pause() {
#if defined(__x86_64__) || defined(__i386__)
    _mm_pause();
#endif
  }

  const int parties_;
  Completion completion_;
  std::atomic<int> arrived_{0};
  std::atomic<unsigned> phase_{0};
};

}  // namespace wxroute
