// `wxroute runs list` and `wxroute runs show ID`: the server's run log.
#include <iostream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "api/timestamps.h"
#include "client/cli_common.h"
#include "client/commands.h"
#include "client/server_client.h"
#include "core/common/time_utc.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/time_util.h"

namespace wxroute::cli {

struct RunsArgs {
  CLI::App* list = nullptr;
  CLI::App* show = nullptr;
  std::string server = "localhost:50051", token, id, from, to, route, status, page_token;
  int page_size = 20;
  bool json = false;
};

std::shared_ptr<RunsArgs> AddRunsCommands(CLI::App& app) {
  auto a = std::make_shared<RunsArgs>();
  CLI::App* runs = app.add_subcommand("runs", "The server's run log");
  runs->require_subcommand(1);
  a->list = runs->add_subcommand("list", "List runs, newest first");
  a->show = runs->add_subcommand("show", "Show one run");
  for (CLI::App* c : {a->list, a->show}) {
    c->add_option("--server", a->server, "wxroute-server gRPC address")->capture_default_str();
    c->add_option("--token", a->token, "Bearer token, when the server needs one");
    c->add_flag("--json", a->json, "Print JSON");
  }
  a->list->add_option("--from", a->from, "Received at or after (ISO-8601 UTC)");
  a->list->add_option("--to", a->to, "Received at or before (ISO-8601 UTC)");
  a->list->add_option("--route", a->route, "Route key START_LAT,START_LON>FINISH_LAT,FINISH_LON");
  a->list->add_option("--status", a->status, "Status code, e.g. OK or INVALID_ARGUMENT");
  a->list->add_option("--page-size", a->page_size, "Runs per page (1-1000)")->capture_default_str();
  a->list->add_option("--page-token", a->page_token, "From a previous page");
  a->show->add_option("id", a->id, "Run id")->required();
  return a;
}

bool RunsCommandParsed(const RunsArgs& a) { return a.list->parsed() || a.show->parsed(); }

int RunRuns(const RunsArgs& a) {
  ServerClient client(a.server, a.token);
  client.set_deadline_seconds(30);
  google::protobuf::util::JsonPrintOptions json_options;
  json_options.add_whitespace = true;
  if (a.show->parsed()) {
    auto run = client.GetRun(a.id);
    if (!run.ok()) return ReportError("runs show", run.status());
    std::string out;
    (void)google::protobuf::util::MessageToJsonString(*run, &out, json_options);
    std::cout << out;
    return kExitOk;
  }
  v1::ListRunsRequest request;
  for (const bool from : {true, false}) {
    const std::string& text = from ? a.from : a.to;
    if (text.empty()) continue;  // (mutable_received_* would set the field)
    auto t = ParseUtcHours(text);
    if (!t.ok()) return ReportError("runs list", t.status());
    *(from ? request.mutable_received_from() : request.mutable_received_to()) =
        api::ToTimestamp(*t);
  }
  request.set_route_key(a.route);
  request.set_status_code(a.status);
  request.set_page_size(a.page_size);
  request.set_page_token(a.page_token);
  auto page = client.ListRuns(request);
  if (!page.ok()) return ReportError("runs list", page.status());
  if (a.json) {
    std::string out;
    (void)google::protobuf::util::MessageToJsonString(*page, &out, json_options);
    std::cout << out;
    return kExitOk;
  }
  std::cout << absl::StrFormat("%-32s  %-24s %-10s %-5s %-18s %9s %8s  %-34s %s\n", "id",
                               "received", "method", "via", "status", "hours", "GCI %",
                               "lattice/arcs/estimator x grids", "route");
  for (const v1::Run& r : page->runs()) {
    // "-" where the run solved nothing or was logged before the server recorded it.
    const std::string discretisation =
        r.has_lattice()
            ? absl::StrFormat("%s/%s/%s x %s", r.lattice(), r.has_arc_model() ? r.arc_model() : "-",
                              r.has_estimator() ? r.estimator() : "none",
                              r.has_ladder_grids() ? absl::StrCat(r.ladder_grids()) : "-")
            : "-";
    std::cout << absl::StrFormat(
        "%-32s  %-24s %-10s %-5s %-18s %9s %8s  %-34s %s\n", r.id(),
        google::protobuf::util::TimeUtil::ToString(r.received()), r.method(), r.transport(),
        r.status_code(), r.has_voyage_hours() ? absl::StrFormat("%.2f", r.voyage_hours()) : "-",
        r.has_gci_fine() ? absl::StrFormat("%.3f", 100 * r.gci_fine()) : "-", discretisation,
        r.route_key());
  }
  if (!page->next_page_token().empty()) {
    std::cout << "more: --page-token " << page->next_page_token() << "\n";
  }
  return kExitOk;
}

}  // namespace wxroute::cli
