#include "client/fetch/fetcher.h"

#include <time.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>

#include "absl/strings/numbers.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "core/weather/dataset.h"
#include "nlohmann/json.hpp"

namespace wxroute::fetch {
namespace fs = std::filesystem;
namespace {

constexpr char kNoaaLicence[] =
    "NOAA/NCEP operational model output: US government work, public domain";
constexpr char kNoaaAttribution[] = "NOAA National Centers for Environmental Prediction (NCEP)";
constexpr char kEcmwfLicence[] = "ECMWF open data: CC-BY-4.0";
constexpr char kEcmwfAttribution[] =
    "Copyright European Centre for Medium-Range Weather Forecasts (ECMWF), CC-BY-4.0";

const std::vector<VariableWanted> kNoaaWind = {{"UGRD", "10 m above ground"},
                                               {"VGRD", "10 m above ground"}};
const std::vector<VariableWanted> kEcmwfWind = {{"10u", "sfc"}, {"10v", "sfc"}};

ModelInfo Noaa(std::string name, std::string description, std::string data, std::string filter,
               bool ensemble) {
  ModelInfo m;
  m.name = std::move(name);
  m.description = std::move(description);
  m.format = InventoryFormat::kNoaaIdx;
  m.sources.data = std::move(data);
  m.sources.inventory = m.sources.data + ".idx";
  m.sources.filter = std::move(filter);
  m.wind = kNoaaWind;
  m.ensemble = ensemble;
  m.licence = kNoaaLicence;
  m.attribution = kNoaaAttribution;
  return m;
}

ModelInfo Ecmwf(std::string name, std::string description, std::string stem, bool ensemble) {
  ModelInfo m;
  m.name = std::move(name);
  m.description = std::move(description);
  m.format = InventoryFormat::kEcmwfIndex;
  m.sources.data = stem + ".grib2";
  m.sources.inventory = stem + ".index";
  m.wind = kEcmwfWind;
  m.ensemble = ensemble;
  m.licence = kEcmwfLicence;
  m.attribution = kEcmwfAttribution;
  return m;
}

std::string NomadsFilter(const std::string& script, const std::string& dir,
                         const std::string& file) {
  return "https://nomads.ncep.noaa.gov/cgi-bin/" + script + "?dir=" + dir + "&file=" + file +
         "&{vars}&subregion=&toplat={north}&leftlon={west}&rightlon={east}&bottomlat={south}";
}

bool IsId(const std::string& s) {
  return !s.empty() && s.size() <= 64 && std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_';
  });
}

StatusOr<std::string> ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrFormat("cannot open \"%s\"", path));
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Writes `bytes` to `path` through a temporary file and a rename, so `path` is whole or absent.
Status WriteAtomically(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), std::streamsize(bytes.size()));
    out.flush();
    if (!out) {
      return absl::PermissionDeniedError(absl::StrFormat("cannot write \"%s\"", tmp));
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    return absl::PermissionDeniedError(
        absl::StrFormat("cannot rename \"%s\" to \"%s\": %s", tmp, path, ec.message()));
  }
  return absl::OkStatus();
}

std::string Pad(int value, int width) { return absl::StrFormat("%0*d", width, value); }

Run RunHoursBefore(time_t t, int cycles_back) {
  t -= t % (6 * 3600);
  t -= time_t(cycles_back) * 6 * 3600;
  struct tm tm;
  gmtime_r(&t, &tm);
  Run r;
  r.date = absl::StrFormat("%04d%02d%02d", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday);
  r.cycle = tm.tm_hour;
  return r;
}

std::string NowUtc() {
  const time_t t = time(nullptr);
  struct tm tm;
  gmtime_r(&t, &tm);
  return absl::StrFormat("%04d-%02d-%02dT%02d:%02d:%02dZ", tm.tm_year + 1900, tm.tm_mon + 1,
                         tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec);
}

std::string FilterVars(const std::vector<VariableWanted>& vars) {
  std::set<std::string> parts;
  for (const VariableWanted& v : vars) {
    parts.insert("var_" + v.variable + "=on");
    if (!v.level.empty()) parts.insert("lev_" + absl::StrReplaceAll(v.level, {{" ", "_"}}) + "=on");
  }
  return absl::StrJoin(parts, "&");
}

// Messages in a verified piece (0 when it does not verify).
int CountGribMessages(const std::string& bytes) {
  int n = 0;
  size_t p = 0;
  while (p + 16 <= bytes.size() && std::memcmp(bytes.data() + p, "GRIB", 4) == 0) {
    uint64_t len = 0;
    const auto* b = reinterpret_cast<const unsigned char*>(bytes.data() + p);
    if (b[7] == 2) {
      for (int i = 8; i < 16; ++i) len = (len << 8) | b[i];
    } else {
      len = (uint64_t(b[4]) << 16) | (uint64_t(b[5]) << 8) | b[6];
    }
    if (len < 20 || len > bytes.size() - p) return 0;
    p += len;
    ++n;
  }
  return p == bytes.size() ? n : 0;
}

}  // namespace

const std::vector<ModelInfo>& KnownModels() {
  static const std::vector<ModelInfo> models = [] {
    const std::string aws = "https://noaa-gfs-bdp-pds.s3.amazonaws.com/gfs.{date}/{hh}/atmos/";
    const std::string gefs = "https://noaa-gefs-pds.s3.amazonaws.com/gefs.{date}/{hh}/atmos/";
    const std::string dir = "%2Fgfs.{date}%2F{hh}%2Fatmos";
    const std::string gdir = "%2Fgefs.{date}%2F{hh}%2Fatmos%2F";
    const std::string ecmwf = "https://data.ecmwf.int/forecasts/{date}/{hh}z/";
    return std::vector<ModelInfo>{
        Noaa("gfs-0p25", "NOAA GFS 0.25 deg", aws + "gfs.t{hh}z.pgrb2.0p25.f{fff}",
             NomadsFilter("filter_gfs_0p25.pl", dir, "gfs.t{hh}z.pgrb2.0p25.f{fff}"), false),
        Noaa("gfs-0p50", "NOAA GFS 0.5 deg", aws + "gfs.t{hh}z.pgrb2full.0p50.f{fff}",
             NomadsFilter("filter_gfs_0p50.pl", dir, "gfs.t{hh}z.pgrb2full.0p50.f{fff}"), false),
        Noaa("gfs-1p00", "NOAA GFS 1.0 deg", aws + "gfs.t{hh}z.pgrb2.1p00.f{fff}",
             NomadsFilter("filter_gfs_1p00.pl", dir, "gfs.t{hh}z.pgrb2.1p00.f{fff}"), false),
        Noaa("gefs-0p25", "NOAA GEFS 0.25 deg (one member)",
             gefs + "pgrb2sp25/ge{member}.t{hh}z.pgrb2s.0p25.f{fff}",
             NomadsFilter("filter_gefs_atmos_0p25s.pl", gdir + "pgrb2sp25",
                          "ge{member}.t{hh}z.pgrb2s.0p25.f{fff}"),
             true),
        Noaa("gefs-0p50", "NOAA GEFS 0.5 deg (one member)",
             gefs + "pgrb2ap5/ge{member}.t{hh}z.pgrb2a.0p50.f{fff}",
             NomadsFilter("filter_gefs_atmos_0p50a.pl", gdir + "pgrb2ap5",
                          "ge{member}.t{hh}z.pgrb2a.0p50.f{fff}"),
             true),
        Ecmwf("ecmwf-ifs", "ECMWF IFS 0.25 deg (open data)",
              ecmwf + "ifs/0p25/{stream}/{date}{hh}0000-{step}h-{stream}-fc", false),
        Ecmwf("ecmwf-aifs", "ECMWF AIFS single 0.25 deg (open data)",
              ecmwf + "aifs-single/0p25/oper/{date}{hh}0000-{step}h-oper-fc", false),
        Ecmwf("ecmwf-ens", "ECMWF ENS 0.25 deg (open data; one member)",
              ecmwf + "ifs/0p25/enfo/{date}{hh}0000-{step}h-enfo-ef", true),
    };
  }();
  return models;
}

void SetDataUrl(ModelInfo* model, const std::string& url) {
  model->sources.data = url;
  model->sources.inventory =
      model->format == InventoryFormat::kNoaaIdx
          ? url + ".idx"
          : (url.ends_with(".grib2") ? url.substr(0, url.size() - 6) : url) + ".index";
}

StatusOr<ModelInfo> FindModel(const std::string& name) {
  std::vector<std::string> names;
  for (const ModelInfo& m : KnownModels()) {
    if (m.name == name) return m;
    names.push_back(m.name);
  }
  return InvalidArgument("--model '%s' is not known; use one of %s", name,
                         absl::StrJoin(names, ", "));
}

StatusOr<std::map<std::string, SourceTemplates>> ParseSourcesFile(const std::string& json_text,
                                                                  const std::string& source) {
  const nlohmann::json j = nlohmann::json::parse(json_text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return InvalidArgument(
        "sources file %s must be a JSON object: {\"MODEL\": {\"data\": URL, \"inventory\": URL, "
        "\"filter\": URL}}",
        source);
  }
  std::map<std::string, SourceTemplates> out;
  for (const auto& [name, v] : j.items()) {
    auto model = FindModel(name);
    if (!model.ok()) {
      return InvalidArgument("sources file %s: %s", source, model.status().message());
    }
    if (!v.is_object()) {
      return InvalidArgument("sources file %s: \"%s\" must be an object", source, name);
    }
    SourceTemplates t = model->sources;
    for (const auto& [key, url] : v.items()) {
      if (!url.is_string()) {
        return InvalidArgument("sources file %s: %s.%s must be a string", source, name, key);
      }
      if (key == "data") {
        t.data = url.get<std::string>();
      } else if (key == "inventory") {
        t.inventory = url.get<std::string>();
      } else if (key == "filter") {
        t.filter = url.get<std::string>();
      } else {
        return InvalidArgument(
            "sources file %s: key \"%s\" of %s is not known; use data, inventory or filter", source,
            key, name);
      }
    }
    out[name] = t;
  }
  return out;
}

std::string Run::Text() const {
  return absl::StrFormat("%s-%s-%s %02dZ", date.substr(0, 4), date.substr(4, 2), date.substr(6, 2),
                         cycle);
}

StatusOr<Run> ParseRun(const std::string& text) {
  std::string digits;
  for (char c : text) {
    if (std::isdigit(static_cast<unsigned char>(c))) {
      digits += c;
    } else if (c != '-' && c != 'T' && c != '/' && c != 'Z' && c != 'z' && c != ':') {
      digits = "x";
      break;
    }
  }
  // YYYYMMDDHH, optionally followed by minutes "00".
  if (digits.size() == 12 && digits.substr(10) == "00") digits.resize(10);
  int y = 0, mo = 0, d = 0, h = 0;
  if (digits.size() != 10 || !absl::SimpleAtoi(digits.substr(0, 4), &y) ||
      !absl::SimpleAtoi(digits.substr(4, 2), &mo) || !absl::SimpleAtoi(digits.substr(6, 2), &d) ||
      !absl::SimpleAtoi(digits.substr(8, 2), &h) || y < 1990 || y > 2200 || mo < 1 || mo > 12 ||
      d < 1 || d > 31) {
    return InvalidArgument(
        "--run '%s' is not allowed; use a date and cycle such as 2017-09-06T18Z, or latest", text);
  }
  if (h % 6 != 0) {
    return InvalidArgument("--run '%s': the cycle must be 00, 06, 12 or 18 UTC, not %02d", text, h);
  }
  return Run{digits.substr(0, 8), h};
}

StatusOr<std::vector<int>> ParseSteps(const std::string& text) {
  std::set<int> steps;
  const auto bad = [&](const std::string& part) {
    return InvalidArgument(
        "--steps '%s': \"%s\" is not allowed; use hours 0-1000 as a list and ranges such as "
        "0-144/3 or 0,3,6 (at most 500 steps)",
        text, part);
  };
  for (absl::string_view part_view : absl::StrSplit(text, ',')) {
    const std::string part(part_view);
    int a = 0, b = 0, every = 1;
    const std::vector<std::string> slash = absl::StrSplit(part, '/');
    if (slash.size() > 2 || (slash.size() == 2 && !absl::SimpleAtoi(slash[1], &every))) {
      return bad(part);
    }
    const std::vector<std::string> dash = absl::StrSplit(slash[0], '-');
    if (dash.size() == 1) {
      if (!absl::SimpleAtoi(dash[0], &a) || slash.size() == 2) return bad(part);
      b = a;
    } else if (dash.size() != 2 || !absl::SimpleAtoi(dash[0], &a) ||
               !absl::SimpleAtoi(dash[1], &b)) {
      return bad(part);
    }
    if (a < 0 || b > 1000 || a > b || every < 1 || every > 1000) return bad(part);
    for (int s = a; s <= b; s += every) {
      steps.insert(s);
      if (steps.size() > 500) return bad(part);
    }
  }
  if (steps.empty()) return bad(text);
  return std::vector<int>(steps.begin(), steps.end());
}

StatusOr<BoundingBox> ParseBoundingBox(const std::string& text) {
  std::vector<double> v;
  for (absl::string_view p : absl::StrSplit(text, ',')) {
    double x = 0;
    if (!absl::SimpleAtod(p, &x) || !std::isfinite(x)) {
      v.clear();
      break;
    }
    v.push_back(x);
  }
  if (v.size() != 4 || v[0] < -90 || v[2] > 90 || v[0] >= v[2] || v[1] < -180 || v[1] > 360 ||
      v[3] < -180 || v[3] > 360) {
    return InvalidArgument(
        "--bbox '%s' is not allowed; use SOUTH,WEST,NORTH,EAST in degrees (latitudes -90..90 with "
        "south < north, longitudes -180..360)",
        text);
  }
  return BoundingBox{v[0], v[1], v[2], v[3]};
}

std::string ExpandTemplate(const std::string& tmpl, const Run& run, int step,
                           std::optional<int> member, const std::string& model) {
  const std::string hh = Pad(run.cycle, 2);
  std::string m = member ? (*member == 0 ? "c00" : "p" + Pad(*member, 2)) : "";
  return absl::StrReplaceAll(tmpl, {{"{date}", run.date},
                                    {"{hh}", hh},
                                    {"{fff}", Pad(step, 3)},
                                    {"{step}", std::to_string(step)},
                                    {"{member}", m},
                                    {"{stream}", run.cycle % 12 == 0 ? "oper" : "scda"},
                                    {"{model}", model}});
}

Status CheckGribMessages(const std::string& bytes, const std::vector<int64_t>& lengths,
                         const std::string& what) {
  size_t p = 0;
  size_t index = 0;
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  while (p < bytes.size()) {
    if (bytes.size() - p < 20 || std::memcmp(b + p, "GRIB", 4) != 0) {
      return absl::DataLossError(absl::StrFormat(
          "%s: byte %d does not start a GRIB message (\"GRIB\" expected); the server sent "
          "something else or the inventory's offsets are wrong",
          what, p));
    }
    uint64_t len = 0;
    if (b[p + 7] == 2) {
      for (size_t i = 8; i < 16; ++i) len = (len << 8) | b[p + i];
    } else if (b[p + 7] == 1) {
      len = (uint64_t(b[p + 4]) << 16) | (uint64_t(b[p + 5]) << 8) | b[p + 6];
    } else {
      return absl::DataLossError(absl::StrFormat(
          "%s: GRIB message at byte %d has edition %d; 1 or 2 expected", what, p, int(b[p + 7])));
    }
    if (len < 20 || len > bytes.size() - p) {
      return absl::DataLossError(
          absl::StrFormat("%s: the GRIB message at byte %d says it is %d bytes long but %d bytes "
                          "remain (cut short)",
                          what, p, len, bytes.size() - p));
    }
    if (std::memcmp(b + p + len - 4, "7777", 4) != 0) {
      return absl::DataLossError(
          absl::StrFormat("%s: the GRIB message at byte %d does not end with \"7777\"", what, p));
    }
    if (!lengths.empty()) {
      if (index >= lengths.size()) {
        return absl::DataLossError(absl::StrFormat(
            "%s: more GRIB messages than the %d the inventory lists", what, lengths.size()));
      }
      if (lengths[index] >= 0 && uint64_t(lengths[index]) != len) {
        return absl::DataLossError(
            absl::StrFormat("%s: GRIB message %d is %d bytes long but the inventory says %d", what,
                            index + 1, len, lengths[index]));
      }
    }
    p += len;
    ++index;
  }
  if (!lengths.empty() && index != lengths.size()) {
    return absl::DataLossError(absl::StrFormat("%s: %d GRIB messages where the inventory lists %d",
                                               what, index, lengths.size()));
  }
  if (index == 0) return absl::DataLossError(absl::StrFormat("%s: no GRIB message", what));
  return absl::OkStatus();
}

namespace {

struct Fetcher {
  const FetchRequest& req;
  const FetchProgressFn& progress;
  FetchReport report;
  std::vector<std::string> sources;

  std::string Url(const std::string& tmpl, int step) const {
    return ExpandTemplate(tmpl, report.run, step,
                          req.model.ensemble && req.model.format == InventoryFormat::kNoaaIdx
                              ? req.member
                              : std::nullopt,
                          req.model.name);
  }

  Status NotPublished(const Status& s, const std::string& url) const {
    if (s.code() != absl::StatusCode::kNotFound) return s;
    return absl::NotFoundError(
        absl::StrFormat("run %s of %s is not published (yet): HTTP 404 for %s", report.run.Text(),
                        req.model.name, url));
  }

  // Fetches one step into `final_path` (through pieces under `work`).
  Status Step(int step, const std::string& work, const std::string& final_path) {
    std::error_code ec;
    if (fs::exists(final_path, ec)) {
      auto bytes = ReadAll(final_path);
      if (bytes.ok() && CountGribMessages(*bytes) > 0) {
        report.messages_kept += CountGribMessages(*bytes);
        sources.push_back(req.grib_filter ? Url(req.model.sources.filter, step)
                                          : Url(req.model.sources.data, step));
        return absl::OkStatus();
      }
      fs::remove(final_path, ec);
    }
    const std::vector<VariableWanted>& vars =
        req.variables.empty() ? req.model.wind : req.variables;
    if (req.grib_filter) {
      std::string url = absl::StrReplaceAll(Url(req.model.sources.filter, step),
                                            {{"{vars}", FilterVars(vars)},
                                             {"{south}", absl::StrFormat("%g", req.bbox->south)},
                                             {"{west}", absl::StrFormat("%g", req.bbox->west)},
                                             {"{north}", absl::StrFormat("%g", req.bbox->north)},
                                             {"{east}", absl::StrFormat("%g", req.bbox->east)}});
      auto body = HttpGet(url, std::nullopt, -1, req.http);
      ++report.requests;
      if (!body.ok()) return NotPublished(body.status(), url);
      if (Status s = CheckGribMessages(*body, {}, url); !s.ok()) return s;
      report.messages_fetched += CountGribMessages(*body);
      report.bytes_fetched += int64_t(body->size());
      sources.push_back(url);
      return WriteAtomically(final_path, *body);
    }
    const std::string inv_url = Url(req.model.sources.inventory, step);
    const std::string data_url = Url(req.model.sources.data, step);
    const std::string inv_path = work + "/f" + Pad(step, 3) + ".inventory";
    std::string inv_text;
    if (auto kept = ReadAll(inv_path); kept.ok()) {
      inv_text = *kept;
    } else {
      auto got = HttpGet(inv_url, std::nullopt, -1, req.http);
      ++report.requests;
      if (!got.ok()) return NotPublished(got.status(), inv_url);
      inv_text = *got;
      // Parsed before it is kept, so a bad inventory is fetched again next time.
      if (auto parsed = ParseInventory(req.model.format, inv_text, inv_url); !parsed.ok()) {
        return parsed.status();
      }
      if (Status s = WriteAtomically(inv_path, inv_text); !s.ok()) return s;
    }
    auto all = ParseInventory(req.model.format, inv_text, inv_url);
    if (!all.ok()) return all.status();
    Selection sel;
    sel.variables = vars;
    sel.step_hours = step;
    if (req.member && req.model.format == InventoryFormat::kEcmwfIndex) sel.members = {*req.member};
    auto chosen = SelectMessages(*all, sel, inv_url);
    if (!chosen.ok()) return chosen.status();
    std::string joined;
    for (const ByteRange& r : MergeRanges(*chosen)) {
      std::vector<int64_t> lengths;
      for (const InventoryMessage& m : r.messages) lengths.push_back(m.length);
      const std::string piece =
          work + "/f" + Pad(step, 3) + "_" + std::to_string(r.offset) + ".piece";
      const std::string what = absl::StrFormat("%s %s", data_url, r.HeaderValue());
      if (auto kept = ReadAll(piece); kept.ok()) {
        if ((r.length < 0 || int64_t(kept->size()) == r.length) &&
            CheckGribMessages(*kept, lengths, what).ok()) {
          report.messages_kept += int(r.messages.size());
          joined += *kept;
          continue;
        }
        fs::remove(piece, ec);
      }
      auto body = HttpGet(data_url, r.offset, r.length, req.http);
      ++report.requests;
      if (!body.ok()) {
        if (body.status().code() == absl::StatusCode::kNotFound) {
          return absl::NotFoundError(absl::StrFormat(
              "run %s of %s: the inventory is published but the data file is not (HTTP 404 for "
              "%s)",
              report.run.Text(), req.model.name, data_url));
        }
        return body.status();
      }
      if (Status s = CheckGribMessages(*body, lengths, what); !s.ok()) return s;
      if (Status s = WriteAtomically(piece, *body); !s.ok()) return s;
      report.messages_fetched += int(r.messages.size());
      report.bytes_fetched += int64_t(body->size());
      joined += *body;
    }
    sources.push_back(data_url);
    if (req.bbox) {
      auto cut = SubsetGribMessages(joined, *req.bbox, data_url);
      if (!cut.ok()) return cut.status();
      joined = std::move(*cut);
    }
    if (Status s = WriteAtomically(final_path, joined); !s.ok()) return s;
    for (const auto& entry : fs::directory_iterator(work, ec)) {
      const std::string name = entry.path().filename().string();
      if (name.starts_with("f" + Pad(step, 3) + "_")) fs::remove(entry.path(), ec);
    }
    return absl::OkStatus();
  }

  StatusOr<Run> Latest() {
    time_t now = time(nullptr);
    if (req.probe_from) {
      struct tm tm = {};
      tm.tm_year = std::stoi(req.probe_from->date.substr(0, 4)) - 1900;
      tm.tm_mon = std::stoi(req.probe_from->date.substr(4, 2)) - 1;
      tm.tm_mday = std::stoi(req.probe_from->date.substr(6, 2));
      tm.tm_hour = req.probe_from->cycle;
      now = timegm(&tm);
    }
    const int first = req.steps.front();
    std::vector<std::string> tried;
    for (int i = 0; i < req.probe_cycles; ++i) {
      report.run = RunHoursBefore(now, i);
      const std::string url = Url(req.model.sources.inventory, first);
      auto got = HttpGet(url, std::nullopt, -1, req.http);
      ++report.requests;
      if (got.ok()) return report.run;
      if (got.status().code() != absl::StatusCode::kNotFound) return got.status();
      tried.push_back(report.run.Text());
    }
    return absl::NotFoundError(absl::StrFormat(
        "no run of %s is published among the last %d cycles (%s back to %s): every inventory "
        "answered HTTP 404",
        req.model.name, req.probe_cycles, tried.front(), tried.back()));
  }

  // The request's options, checked before anything is fetched.
  Status Validate() const {
    if (Status s = ValidateHttpOptions(req.http); !s.ok()) return s;
    if (req.steps.empty()) return InvalidArgument("--steps lists no step");
    if (req.probe_cycles < 1 || req.probe_cycles > 40) {
      return InvalidArgument("--probe-cycles %d is not allowed; use 1 to 40", req.probe_cycles);
    }
    if (req.member && (*req.member < 0 || *req.member > 50)) {
      return InvalidArgument("--member %d is not allowed; use 0 (control) to 50", *req.member);
    }
    if (req.member && !req.model.ensemble) {
      return InvalidArgument(
          "--member: %s is not an ensemble; use gefs-0p25, gefs-0p50 or ecmwf-ens", req.model.name);
    }
    if (req.grib_filter && !req.bbox) {
      return InvalidArgument("--grib-filter needs --bbox (the box the server cuts out)");
    }
    if (req.grib_filter && req.model.sources.filter.empty()) {
      return InvalidArgument(
          "--grib-filter needs a GRIB filter URL (a server-side subset, as NOAA's NOMADS has); %s "
          "has none: leave it out and --bbox cuts the messages after download",
          req.model.name);
    }
    if (req.out_dir.empty()) return InvalidArgument("--out (the weather folder) is required");
    return absl::OkStatus();
  }

  // The run (the request's, or the latest published) and the dataset's id.
  Status RunAndId() {
    if (req.run) {
      report.run = *req.run;
    } else {
      auto latest = Latest();
      if (!latest.ok()) return latest.status();
      if (progress) progress(0, int(req.steps.size()), "latest published run: " + latest->Text());
    }
    report.id = req.id;
    if (report.id.empty()) {
      report.id = (req.id_prefix.empty() ? req.model.name : req.id_prefix) + "-" + report.run.date +
                  Pad(report.run.cycle, 2) + (req.member ? "-m" + Pad(*req.member, 2) : "");
    }
    if (!IsId(report.id)) {
      return InvalidArgument("--id '%s' is not allowed; use 1-64 letters, digits, '-' or '_'",
                             report.id);
    }
    return absl::OkStatus();
  }

  // The weather folder (created), with the manifest's path in the report; an error when the
  // dataset exists already.
  StatusOr<std::string> OutFolder() {
    std::error_code ec;
    fs::create_directories(req.out_dir, ec);
    if (!fs::is_directory(req.out_dir, ec)) {
      return InvalidArgument("--out \"%s\" is not a folder that can be created", req.out_dir);
    }
    const std::string out = fs::absolute(req.out_dir).lexically_normal().string();
    report.manifest_path = out + "/" + report.id + ".json";
    if (fs::exists(report.manifest_path, ec)) {
      return absl::AlreadyExistsError(
          absl::StrFormat("dataset %s already exists (%s); choose another --id or remove it first",
                          report.id, report.manifest_path));
    }
    return out;
  }

  // The staging folder with its work and files folders; a different request left in it is not
  // resumed.
  Status Stage(const std::string& staging, const std::string& work, const std::string& files) {
    std::error_code ec;
    nlohmann::json sig = {{"model", req.model.name},
                          {"run", report.run.Text()},
                          {"steps", req.steps},
                          {"data", req.model.sources.data},
                          {"inventory", req.model.sources.inventory},
                          {"filter", req.grib_filter ? req.model.sources.filter : ""},
                          {"member", req.member ? *req.member : -1}};
    nlohmann::json vars = nlohmann::json::array();
    for (const VariableWanted& v : req.variables) vars.push_back({v.variable, v.level});
    sig["variables"] = vars;
    if (req.bbox) sig["bbox"] = {req.bbox->south, req.bbox->west, req.bbox->north, req.bbox->east};
    const std::string sig_text = sig.dump();
    if (auto old = ReadAll(work + "/request.json"); old.ok() && *old != sig_text) {
      if (progress)
        progress(0, int(req.steps.size()),
                 "a different earlier fetch was left in " + staging + "; starting afresh");
      fs::remove_all(staging, ec);
    }
    fs::create_directories(work, ec);
    fs::create_directories(files, ec);
    return WriteAtomically(work + "/request.json", sig_text);
  }

  // Every step fetched into `files`, with progress after each.
  Status Steps(const std::string& work, const std::string& files) {
    const std::string member_tag = req.member ? "_m" + Pad(*req.member, 2) : "";
    int done = 0;
    for (int step : req.steps) {
      const std::string name =
          absl::StrFormat("%s_%s%s_f%s%s.grib2", req.model.name, report.run.date,
                          Pad(report.run.cycle, 2), Pad(step, 3), member_tag);
      const int kept_before = report.messages_kept;
      const int64_t bytes_before = report.bytes_fetched;
      if (Status s = Step(step, work, files + "/" + name); !s.ok()) return s;
      report.files.push_back(report.id + "/" + name);
      ++done;
      if (progress) {
        progress(done, int(req.steps.size()),
                 absl::StrFormat("f%s: %d bytes fetched%s", Pad(step, 3),
                                 report.bytes_fetched - bytes_before,
                                 report.messages_kept > kept_before
                                     ? absl::StrFormat(", %d message(s) kept from before",
                                                       report.messages_kept - kept_before)
                                     : std::string()));
      }
    }
    return absl::OkStatus();
  }

  // The dataset's manifest (with the files' SHA-256) written to `path` in the staging folder.
  Status WriteManifest(const std::string& staging, const std::string& path) {
    nlohmann::json manifest;
    manifest["id"] = report.id;
    manifest["description"] = absl::StrFormat(
        "%s, run %s, steps %d-%d h (%d), fetched by wxroute weather fetch", req.model.description,
        report.run.Text(), req.steps.front(), req.steps.back(), req.steps.size());
    manifest["licence"] = req.model.licence;
    manifest["attribution"] = req.model.attribution;
    nlohmann::json file_list = nlohmann::json::array();
    for (const std::string& f : report.files) {
      auto sha = Sha256OfFile(staging + "/" + f);
      if (!sha.ok()) return sha.status();
      report.sha256.push_back(*sha);
      file_list.push_back({{"path", f}, {"sha256", *sha}});
    }
    manifest["files"] = file_list;
    manifest["model"] = req.model.name;
    manifest["run"] = report.run.date + "T" + Pad(report.run.cycle, 2) + "Z";
    manifest["steps"] = req.steps;
    manifest["sources"] = sources;
    manifest["fetched_at"] = NowUtc();
    if (req.member) manifest["member"] = *req.member;
    if (req.bbox) {
      manifest["bbox"] = {req.bbox->south, req.bbox->west, req.bbox->north, req.bbox->east};
      manifest["subset"] = req.grib_filter ? "GRIB filter (server)" : "ecCodes (after download)";
    }
    return WriteAtomically(path, manifest.dump(2) + "\n");
  }

  // The same check a solve makes: the files load as one dataset (when they hold the wind).
  Status CheckLoads(const std::string& staged_manifest, const std::string& staging) const {
    const bool wind =
        req.variables.empty() ||
        std::all_of(req.model.wind.begin(), req.model.wind.end(), [&](const auto& w) {
          return std::any_of(req.variables.begin(), req.variables.end(),
                             [&](const VariableWanted& v) { return v.variable == w.variable; });
        });
    if (!wind) return absl::OkStatus();
    auto loaded = Dataset::FromManifest(staged_manifest);
    if (!loaded.ok()) {
      return absl::DataLossError(absl::StrFormat(
          "the fetched files do not load as a dataset (%s); kept in %s for inspection",
          loaded.status().message(), staging));
    }
    return absl::OkStatus();
  }

  // Publish: the files' folder, then the manifest (what makes the dataset visible).
  Status Publish(const std::string& out, const std::string& files,
                 const std::string& staged_manifest, const std::string& staging) {
    std::error_code ec;
    const std::string final_files = out + "/" + report.id;
    if (fs::exists(final_files, ec)) fs::remove_all(final_files, ec);  // a crash's leftover
    fs::rename(files, final_files, ec);
    if (ec) {
      return absl::PermissionDeniedError(
          absl::StrFormat("cannot move %s to %s: %s", files, final_files, ec.message()));
    }
    fs::rename(staged_manifest, report.manifest_path, ec);
    if (ec) {
      return absl::PermissionDeniedError(absl::StrFormat(
          "cannot move %s to %s: %s", staged_manifest, report.manifest_path, ec.message()));
    }
    fs::remove_all(staging, ec);
    return absl::OkStatus();
  }

  StatusOr<FetchReport> Go() {
    if (Status s = Validate(); !s.ok()) return s;
    if (Status s = RunAndId(); !s.ok()) return s;
    auto out = OutFolder();
    if (!out.ok()) return out.status();
    const std::string staging = *out + "/." + report.id + ".partial";
    const std::string work = staging + "/work";
    const std::string files = staging + "/" + report.id;
    if (Status s = Stage(staging, work, files); !s.ok()) return s;
    if (Status s = Steps(work, files); !s.ok()) return s;
    const std::string staged_manifest = staging + "/" + report.id + ".json";
    if (Status s = WriteManifest(staging, staged_manifest); !s.ok()) return s;
    if (Status s = CheckLoads(staged_manifest, staging); !s.ok()) return s;
    if (Status s = Publish(*out, files, staged_manifest, staging); !s.ok()) return s;
    return report;
  }
};

}  // namespace

StatusOr<std::vector<VariableWanted>> ParseVariables(const std::string& text,
                                                     const ModelInfo& model) {
  std::vector<VariableWanted> out;
  for (absl::string_view part : absl::StrSplit(text, ',')) {
    if (part == "wind") {
      out.insert(out.end(), model.wind.begin(), model.wind.end());
      continue;
    }
    const std::vector<std::string> nl = absl::StrSplit(part, absl::MaxSplits('@', 1));
    if (nl[0].empty() || nl[0].size() > 64) {
      return InvalidArgument(
          "--vars '%s': \"%s\" is not allowed; use wind or NAME[@LEVEL] such as UGRD@10 m above "
          "ground",
          text, std::string(part));
    }
    out.push_back({nl[0], nl.size() > 1 ? nl[1] : ""});
  }
  return out;
}

StatusOr<FetchReport> Fetch(const FetchRequest& request, const FetchProgressFn& progress) {
  Fetcher f{request, progress, {}, {}};
  return f.Go();
}

}  // namespace wxroute::fetch
