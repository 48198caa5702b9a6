// Function multi-versioning for the solver's vector loops (core/cost/arc_cost.cc and
// core/solver/earliest_arrival.cc): a WXROUTE_KERNEL function is compiled for AVX-512,
// AVX2+FMA and the baseline, and the best the CPU supports is picked at load time, so one binary
// is both portable and fast. (FMA contraction is off in core, so every version gives the same
// bits.) WXROUTE_INLINE forces a helper into each clone: large helpers would otherwise be kept
// as one out-of-line (baseline) copy for every clone.
#pragma once

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(WXROUTE_NO_MULTIVERSION)
#define WXROUTE_KERNEL __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define WXROUTE_KERNEL
#endif

#if defined(__GNUC__)
#define WXROUTE_INLINE inline __attribute__((always_inline))
#define WXROUTE_LAMBDA_INLINE __attribute__((always_inline))
#else
#define WXROUTE_INLINE inline
#define WXROUTE_LAMBDA_INLINE
#endif
