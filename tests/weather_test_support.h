// Small helpers the weather, dataset and reader tests share.
#pragma once

#include <gtest/gtest.h>

#include "core/common/time_utc.h"

namespace wxroute::testing_support {

// Epoch hours of an ISO 8601 UTC time written in a test ("2020-01-01T06:00Z"); a test failure
// (and 0) when it does not parse.
inline double Hours(const char* iso) {
  auto h = ParseUtcHours(iso);
  EXPECT_TRUE(h.ok()) << iso << ": " << h.status();
  return h.ok() ? *h : 0;
}

}  // namespace wxroute::testing_support
