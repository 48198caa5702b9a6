// `wxroute weather fetch`: downloads the messages a request needs from a forecast run, by byte
// range from the run's inventories, into a dataset (docs/forecast-download.md).
//
// The dataset appears atomically: everything is written under <out>/.<id>.partial/ (resumable:
// verified pieces are kept across restarts, a piece being written when the process died is
// discarded), loaded once as a check, then <out>/<id>/ (the GRIB files) and last <out>/<id>.json
// (the manifest) are renamed into place. A solve only ever finds datasets by their manifest, so it
// sees the whole dataset or none of it.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "client/fetch/http.h"
#include "client/fetch/inventory.h"
#include "client/fetch/subset.h"
#include "core/common/status.h"

namespace wxroute::fetch {

// Where a model's files are. Placeholders: {date} YYYYMMDD, {hh} the cycle (00, 06, 12, 18),
// {fff} the step in hours on 3 digits, {step} the step in hours, {member} the GEFS member
// (c00, p01, ...), {stream} ECMWF's stream (oper for 00/12 runs, scda for 06/18); in the GRIB
// filter template also {vars} and {south} {west} {north} {east}.
struct SourceTemplates {
  std::string data;
  std::string inventory;
  std::string filter;  // NOAA's GRIB filter (server-side subset); empty when none
};

struct ModelInfo {
  std::string name;  // "gfs-0p25", ...
  std::string description;
  InventoryFormat format = InventoryFormat::kNoaaIdx;
  SourceTemplates sources;
  std::vector<VariableWanted> wind;  // the 10 m wind pair in the inventory's names
  bool ensemble = false;             // members: GEFS one file each, ECMWF ENS within the file
  std::string licence, attribution;
};

// Points the model at another data URL template; the inventory follows (NOAA: + ".idx"; ECMWF:
// ".index" in place of ".grib2").
void SetDataUrl(ModelInfo* model, const std::string& url);

// The models known, by name.
const std::vector<ModelInfo>& KnownModels();
StatusOr<ModelInfo> FindModel(const std::string& name);

// Reads a sources file: {"gfs-0p25": {"data": "...", "inventory": "...", "filter": "..."}, ...}
// (keys given override the defaults).
StatusOr<std::map<std::string, SourceTemplates>> ParseSourcesFile(const std::string& json_text,
                                                                  const std::string& source);

struct Run {
  std::string date;          // YYYYMMDD
  int cycle = 0;             // hour
  std::string Text() const;  // "2017-09-06 18Z"
};

// "2017-09-06T18Z", "2017-09-06T18", "20170906T18", "20170906/18"; the cycle must be 0, 6, 12
// or 18.
StatusOr<Run> ParseRun(const std::string& text);
// "0-144/3", "0,3,6", "0-24/3,30-120/6": hours 0-1000, at most 500 steps, sorted, unique.
StatusOr<std::vector<int>> ParseSteps(const std::string& text);
// "S,W,N,E" in degrees.
StatusOr<BoundingBox> ParseBoundingBox(const std::string& text);

std::string ExpandTemplate(const std::string& tmpl, const Run& run, int step,
                           std::optional<int> member, const std::string& model);

struct FetchRequest {
  ModelInfo model;
  std::optional<Run> run;         // none: the latest run, found by probing
  int probe_cycles = 8;           // how many cycles back from now "latest" looks (1-40)
  std::optional<Run> probe_from;  // "latest" looks back from this run instead of now (replays)
  std::vector<int> steps;
  std::vector<VariableWanted> variables;  // empty: the model's wind
  std::optional<int> member;
  std::optional<BoundingBox> bbox;  // cut with ecCodes after download, or on the server:
  bool grib_filter = false;         // through NOAA's GRIB filter (whole files, no inventory)
  std::string out_dir;              // the weather folder the dataset goes into
  std::string id;                   // empty: <id_prefix>-<date><hh>[-mNN]
  std::string id_prefix;            // empty: the model's name
  HttpOptions http;
};

// What happened, for the command's output and the tests.
struct FetchReport {
  std::string id;
  std::string manifest_path;
  Run run;
  int messages_fetched = 0, messages_kept = 0;  // kept: verified pieces from an earlier attempt
  int requests = 0;
  int64_t bytes_fetched = 0;
  std::vector<std::string> files;  // relative to out_dir
  std::vector<std::string> sha256;
};

// Progress: one call per message range (done of total) with a line of text.
using FetchProgressFn = std::function<void(int done, int total, const std::string& line)>;

StatusOr<FetchReport> Fetch(const FetchRequest& request, const FetchProgressFn& progress);

// The model's 10 m wind plus NAME[@LEVEL] variables: "wind", "wind,PRMSL@mean sea level".
StatusOr<std::vector<VariableWanted>> ParseVariables(const std::string& text,
                                                     const ModelInfo& model);

// Checks that `bytes` is a sequence of whole GRIB messages (each "GRIB" ... "7777", its length
// from its own header) and, when `lengths` is not empty, that they have those lengths.
Status CheckGribMessages(const std::string& bytes, const std::vector<int64_t>& lengths,
                         const std::string& what);

}  // namespace wxroute::fetch
