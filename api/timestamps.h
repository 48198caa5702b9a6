// The one conversion between the core's times (hours since 1970-01-01T00:00Z, doubles) and
// google.protobuf.Timestamp, at millisecond resolution, for every wire message.
#pragma once

#include <cmath>

#include "google/protobuf/timestamp.pb.h"
#include "google/protobuf/util/time_util.h"

namespace wxroute::api {

inline constexpr double kMillisecondsPerHour = 3.6e6;

// Rounded to the nearest millisecond.
inline google::protobuf::Timestamp ToTimestamp(double epoch_hours) {
  return google::protobuf::util::TimeUtil::MillisecondsToTimestamp(
      std::llround(epoch_hours * kMillisecondsPerHour));
}

inline double ToEpochHours(const google::protobuf::Timestamp& t) {
  return double(google::protobuf::util::TimeUtil::TimestampToMilliseconds(t)) /
         kMillisecondsPerHour;
}

}  // namespace wxroute::api
