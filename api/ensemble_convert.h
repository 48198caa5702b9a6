// wxroute.v1 ensemble messages <-> the core's ensemble types: the checks of a SolveEnsemble
// request before its route, and the answer of a finished ensemble.
#pragma once

#include <cstdint>
#include <vector>

#include "core/common/status.h"
#include "core/ensemble/ensemble.h"
#include "wxroute/v1/routing.pb.h"

namespace wxroute::api {

// What a SolveEnsemble asks for besides its route.
struct EnsembleAsk {
  std::vector<int> members;  // empty: every member of the dataset
  double performance_fraction = 0.05;
};

// The member count first (at most kMaxEnsembleMembers: nothing else is looked at over it), the
// numbers (0..999, each once), the fraction (0..0.5, default 0.05) and that a route is given;
// InvalidArgument naming the field and what is allowed.
StatusOr<EnsembleAsk> CheckEnsembleRequest(const v1::SolveEnsembleRequest& request);

// The arrival distribution of members departing at `departure_hours` (its P50 also as an ETA).
void ArrivalToProto(const ArrivalDistribution& a, double departure_hours,
                    v1::ArrivalDistribution* out);
// The uncertainty budget with the performance solves' times (NaN: absent) and their member.
void BudgetToProto(const UncertaintyBudget& b, double performance_low_hours,
                   double performance_high_hours, int performance_member,
                   v1::UncertaintyBudget* out);

// Adds to `out` the members, the arrival distribution, the corridor (also as GeoJSON), the
// budget and the total time of a finished ensemble departing at `departure_hours`. Returns the
// arcs evaluated by all its solves.
int64_t EnsembleResultToProto(const EnsembleResult& result, double departure_hours,
                              v1::SolveEnsembleResponse* out);

}  // namespace wxroute::api
