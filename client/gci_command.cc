// `wxroute gci`: the Grid Convergence Index analysis of three given (h, value) pairs.
#include <iostream>

#include "client/cli_common.h"
#include "client/commands.h"
#include "client/route_output.h"
#include "core/gci/gci.h"

namespace wxroute::cli {

struct GciArgs {
  std::string h, values;
  bool json = false;
};

std::shared_ptr<GciArgs> AddGciCommand(CLI::App& app) {
  auto a = std::make_shared<GciArgs>();
  CLI::App* c = app.add_subcommand("gci", "Grid Convergence Index of three solutions");
  c->add_option("--h", a->h, "Grid spacings H1,H2,H3, finest first")->required();
  c->add_option("--values", a->values, "Solutions V1,V2,V3 on those grids")->required();
  c->add_flag("--json", a->json, "Print JSON");
  return a;
}

int RunGci(const GciArgs& a) {
  const std::string cmd = "gci";
  auto h = ParseNumberList(a.h, "--h");
  if (!h.ok()) return ReportError(cmd, h.status());
  auto v = ParseNumberList(a.values, "--values");
  if (!v.ok()) return ReportError(cmd, v.status());
  if (h->size() != 3 || v->size() != 3) {
    return ReportError(cmd, InvalidArgument("--h and --values need exactly three numbers each "
                                            "(finest grid first); got %d and %d",
                                            h->size(), v->size()));
  }
  auto gci = AnalyzeGci({(*h)[0], (*h)[1], (*h)[2]}, {(*v)[0], (*v)[1], (*v)[2]});
  if (!gci.ok()) return ReportError(cmd, gci.status());
  if (a.json) {
    std::cout << GciToJson(*gci).dump(2) << "\n";
  } else {
    std::cout << GciToTable(*gci);
  }
  return kExitOk;
}

}  // namespace wxroute::cli
