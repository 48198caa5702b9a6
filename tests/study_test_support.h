// The study spec the study tests share.
#pragma once

#include <string>

#include "core/common/time_utc.h"
#include "core/study/study.h"

namespace wxroute::testing_support {

// Open sea east of Tahiti (no land near), 60-odd nm: factors 0.8, 1 and 1.25 on a 2, 3, 4 nm
// ladder, land off, departures every `every_hours` from 2000-07-01T00:00Z to `depart_to`. With
// the defaults it is the spec of study_test's pinned ids.
inline StudySpec OpenSeaSpec(const std::string& weather,
                             const std::string& depart_to = "2000-07-01T12:00Z",
                             double every_hours = 6) {
  StudySpec s;
  s.start = {-20.0, -150.0};
  s.finish = {-19.2, -149.3};
  s.schedule = {ParseUtcHours("2000-07-01T00:00Z").value(), ParseUtcHours(depart_to).value(),
                every_hours};
  s.factors = {0.8, 1.0, 1.25};
  s.ladder_nm = {2, 3, 4};
  s.weather = weather;
  s.land.reset();
  return NormalizedStudySpec(s);
}

}  // namespace wxroute::testing_support
