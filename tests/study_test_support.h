// The study spec of the core study tests (study_test, study_ensemble_test).
#pragma once

#include <string>

#include "core/common/time_utc.h"
#include "core/study/study.h"

namespace wxroute::testing_support {

// Open sea east of Tahiti (no land near), 60-odd nm: departures 00Z, 06Z, 12Z of 2000-07-01 at
// P 0.8, 1, 1.25 on the ladder 2, 3, 4 nm, no land (the spec of study_test's pinned ids).
inline StudySpec OpenSeaSpec(const std::string& weather) {
  StudySpec s;
  s.start = {-20.0, -150.0};
  s.finish = {-19.2, -149.3};
  s.schedule = {ParseUtcHours("2000-07-01T00:00Z").value(),
                ParseUtcHours("2000-07-01T12:00Z").value(), 6};
  s.factors = {0.8, 1.0, 1.25};
  s.ladder_nm = {2, 3, 4};
  s.weather = weather;
  s.land.reset();
  return NormalizedStudySpec(s);
}

}  // namespace wxroute::testing_support
