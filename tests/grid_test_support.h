// Building a route grid in the core tests (grid_test, solver_test, land_test).
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <optional>

#include "core/grid/route_grid.h"

namespace wxroute::testing_support {

// RouteGrid::Build of a -> b at d_n `dn` (a failure fails the test and gives nullptr).
inline std::shared_ptr<const RouteGrid> BuildGrid(
    LatLon a, LatLon b, double dn, std::optional<double> half_width_nm = std::nullopt,
    Lattice lattice = Lattice::kPaper) {
  GridSpec s;
  s.start = a;
  s.finish = b;
  s.dn_nm = dn;
  s.half_width_nm = half_width_nm;
  s.lattice = lattice;
  auto g = RouteGrid::Build(s);
  EXPECT_TRUE(g.ok()) << g.status();
  return g.ok() ? *g : nullptr;
}

}  // namespace wxroute::testing_support
