#include "client/fetch/inventory.h"

#include <algorithm>
#include <charconv>
#include <map>
#include <set>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "nlohmann/json.hpp"

namespace wxroute::fetch {
namespace {

// Offsets and lengths beyond 2^50 bytes (a petabyte) are refused as nonsense.
constexpr int64_t kMaxBytes = int64_t(1) << 50;
constexpr size_t kMaxLines = 1'000'000;

std::optional<int64_t> ParseInt(absl::string_view s) {
  s = absl::StripAsciiWhitespace(s);
  int64_t v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) return std::nullopt;
  return v;
}

// "anl" -> 0, "7 hour fcst" -> 7, "0-6 hour acc fcst" -> 6, "2 day fcst" -> 48.
std::optional<int> NoaaStepHours(absl::string_view forecast) {
  if (forecast == "anl") return 0;
  const std::vector<absl::string_view> words = absl::StrSplit(forecast, ' ');
  if (words.size() < 3 || words.back() != "fcst") return std::nullopt;
  absl::string_view span = words[0];
  if (const size_t dash = span.find('-'); dash != absl::string_view::npos) {
    span = span.substr(dash + 1);
  }
  const auto n = ParseInt(span);
  if (!n || *n < 0 || *n > 100000) return std::nullopt;
  if (words[1] == "hour") return int(*n);
  if (words[1] == "day") return int(*n * 24);
  return std::nullopt;
}

// "0", "6", "0-6" -> the end in hours.
std::optional<int> EcmwfStepHours(absl::string_view step) {
  if (const size_t dash = step.find('-'); dash != absl::string_view::npos) {
    step = step.substr(dash + 1);
  }
  const auto n = ParseInt(step);
  if (!n || *n < 0 || *n > 100000) return std::nullopt;
  return int(*n);
}

// "ENS=low-res ctl" / "ENS=hi-res ctl" -> 0, "ENS=+3" / "ENS=-3" -> 3.
std::optional<int> NoaaMember(absl::string_view text) {
  if (!absl::ConsumePrefix(&text, "ENS=")) return std::nullopt;
  if (absl::EndsWith(text, "ctl")) return 0;
  if (!text.empty() && (text[0] == '+' || text[0] == '-')) text.remove_prefix(1);
  const auto n = ParseInt(text);
  if (!n || *n < 0 || *n > 1000) return std::nullopt;
  return int(*n);
}

// Fills in each message's length from the next larger offset (sub-messages share offsets).
Status FillNoaaLengths(std::vector<InventoryMessage>* messages, absl::string_view source) {
  for (size_t i = 0; i < messages->size(); ++i) {
    InventoryMessage& m = (*messages)[i];
    if (i > 0 && m.offset < (*messages)[i - 1].offset) {
      return InvalidArgument(
          "inventory %s line %d: offset %d is before the previous line's %d; offsets must not "
          "decrease",
          std::string(source), m.line, m.offset, (*messages)[i - 1].offset);
    }
    m.length = -1;
    for (size_t j = i + 1; j < messages->size(); ++j) {
      if ((*messages)[j].offset > m.offset) {
        m.length = (*messages)[j].offset - m.offset;
        break;
      }
    }
  }
  return absl::OkStatus();
}

std::string JsonText(const nlohmann::json& j, const char* key) {
  if (!j.contains(key)) return "";
  if (j[key].is_string()) return j[key].get<std::string>();
  if (j[key].is_number_integer()) return std::to_string(j[key].get<int64_t>());
  return "";
}

}  // namespace

StatusOr<std::vector<InventoryMessage>> ParseNoaaIdx(absl::string_view text,
                                                     absl::string_view source) {
  std::vector<InventoryMessage> out;
  int line_no = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (absl::StripAsciiWhitespace(line).empty()) continue;
    if (out.size() >= kMaxLines) {
      return InvalidArgument("inventory %s has more than %d messages", std::string(source),
                             kMaxLines);
    }
    const std::vector<absl::string_view> f = absl::StrSplit(line, ':');
    if (f.size() < 6) {
      return InvalidArgument(
          "inventory %s line %d is not a NOAA .idx line "
          "(record:offset:d=YYYYMMDDHH:VARIABLE:LEVEL:FORECAST:): \"%s\"",
          std::string(source), line_no, std::string(line.substr(0, 120)));
    }
    InventoryMessage m;
    m.line = line_no;
    m.record = std::string(f[0]);
    const auto offset = ParseInt(f[1]);
    if (!offset || *offset < 0 || *offset > kMaxBytes) {
      return InvalidArgument("inventory %s line %d: byte offset \"%s\" is not a number of bytes",
                             std::string(source), line_no, std::string(f[1]));
    }
    m.offset = *offset;
    absl::string_view date = f[2];
    if (!absl::ConsumePrefix(&date, "d=")) {
      return InvalidArgument("inventory %s line %d: the third field \"%s\" should be d=YYYYMMDDHH",
                             std::string(source), line_no, std::string(f[2]));
    }
    m.date = std::string(date);
    m.variable = std::string(f[3]);
    m.level = std::string(f[4]);
    m.forecast = std::string(f[5]);
    m.step_hours = NoaaStepHours(m.forecast);
    for (size_t k = 6; k < f.size(); ++k) {
      if (f[k].empty()) continue;
      if (absl::StartsWith(f[k], "ENS=") || f[k] == "ens mean" || f[k] == "ens spread") {
        m.member = std::string(f[k]);
        m.member_number = NoaaMember(f[k]);
      }
    }
    out.push_back(std::move(m));
  }
  if (out.empty()) {
    return InvalidArgument("inventory %s lists no messages", std::string(source));
  }
  if (Status s = FillNoaaLengths(&out, source); !s.ok()) return s;
  return out;
}

StatusOr<std::vector<InventoryMessage>> ParseEcmwfIndex(absl::string_view text,
                                                        absl::string_view source) {
  std::vector<InventoryMessage> out;
  int line_no = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_no;
    if (absl::StripAsciiWhitespace(line).empty()) continue;
    if (out.size() >= kMaxLines) {
      return InvalidArgument("inventory %s has more than %d messages", std::string(source),
                             kMaxLines);
    }
    const nlohmann::json j = nlohmann::json::parse(line.begin(), line.end(), nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
      return InvalidArgument(
          "inventory %s line %d is not a JSON object (ECMWF .index files hold one per line)",
          std::string(source), line_no);
    }
    auto number = [&](const char* key) -> std::optional<int64_t> {
      if (!j.contains(key) || !j[key].is_number_integer()) return std::nullopt;
      return j[key].get<int64_t>();
    };
    const auto offset = number("_offset");
    const auto length = number("_length");
    if (!offset || !length || *offset < 0 || *offset > kMaxBytes || *length <= 0 ||
        *length > kMaxBytes) {
      return InvalidArgument(
          "inventory %s line %d: \"_offset\" (>= 0) and \"_length\" (> 0) must be integers of "
          "bytes",
          std::string(source), line_no);
    }
    InventoryMessage m;
    m.line = line_no;
    m.record = std::to_string(line_no);
    m.offset = *offset;
    m.length = *length;
    m.variable = JsonText(j, "param");
    if (m.variable.empty()) {
      return InvalidArgument("inventory %s line %d has no \"param\"", std::string(source), line_no);
    }
    m.date = JsonText(j, "date") + JsonText(j, "time");
    m.level = JsonText(j, "levtype");
    if (const std::string l = JsonText(j, "levelist"); !l.empty()) m.level += "/" + l;
    m.forecast = JsonText(j, "step");
    m.step_hours = EcmwfStepHours(m.forecast);
    m.member = JsonText(j, "number");
    if (!m.member.empty()) {
      const auto n = ParseInt(m.member);
      if (n && *n >= 0 && *n <= 1000) m.member_number = int(*n);
    } else if (JsonText(j, "type") == "cf") {
      m.member = "cf";  // ENS's control forecast: member 0
      m.member_number = 0;
    }
    out.push_back(std::move(m));
  }
  if (out.empty()) {
    return InvalidArgument("inventory %s lists no messages", std::string(source));
  }
  std::sort(out.begin(), out.end(), [](const InventoryMessage& a, const InventoryMessage& b) {
    return a.offset < b.offset;
  });
  for (size_t i = 1; i < out.size(); ++i) {
    if (out[i].offset < out[i - 1].offset + out[i - 1].length) {
      return InvalidArgument("inventory %s: the messages of lines %d and %d overlap",
                             std::string(source), out[i - 1].line, out[i].line);
    }
  }
  return out;
}

StatusOr<std::vector<InventoryMessage>> ParseInventory(InventoryFormat format,
                                                       absl::string_view text,
                                                       absl::string_view source) {
  return format == InventoryFormat::kNoaaIdx ? ParseNoaaIdx(text, source)
                                             : ParseEcmwfIndex(text, source);
}

StatusOr<std::vector<InventoryMessage>> SelectMessages(
    const std::vector<InventoryMessage>& messages, const Selection& selection,
    absl::string_view source) {
  std::vector<InventoryMessage> out;
  std::vector<bool> found(selection.variables.size(), false);
  for (const InventoryMessage& m : messages) {
    if (selection.step_hours && m.step_hours != selection.step_hours) continue;
    if (!selection.members.empty() &&
        (!m.member_number || std::find(selection.members.begin(), selection.members.end(),
                                       *m.member_number) == selection.members.end())) {
      continue;
    }
    bool wanted = false;
    for (size_t i = 0; i < selection.variables.size(); ++i) {
      const VariableWanted& v = selection.variables[i];
      if (m.variable == v.variable && (v.level.empty() || m.level == v.level)) {
        wanted = true;
        found[i] = true;
      }
    }
    if (wanted) out.push_back(m);
  }
  std::vector<std::string> missing;
  for (size_t i = 0; i < found.size(); ++i) {
    if (found[i]) continue;
    const VariableWanted& v = selection.variables[i];
    missing.push_back(v.level.empty() ? v.variable : v.variable + " at \"" + v.level + "\"");
  }
  if (!missing.empty()) {
    std::set<std::string> held;
    for (const InventoryMessage& m : messages) held.insert(m.variable + " at \"" + m.level + "\"");
    std::vector<std::string> some(held.begin(), held.end());
    if (some.size() > 12) some.resize(12), some.push_back("...");
    std::string where;
    if (selection.step_hours) where += absl::StrFormat(" at step %d h", *selection.step_hours);
    if (!selection.members.empty()) {
      where += " for member(s) " + absl::StrJoin(selection.members, ",");
    }
    return absl::NotFoundError(absl::StrFormat("inventory %s has no message for %s%s; it holds %s",
                                               std::string(source), absl::StrJoin(missing, ", "),
                                               where, absl::StrJoin(some, ", ")));
  }
  return out;
}

std::string ByteRange::HeaderValue() const {
  if (length < 0) return absl::StrFormat("bytes=%d-", offset);
  return absl::StrFormat("bytes=%d-%d", offset, offset + length - 1);
}

std::vector<ByteRange> MergeRanges(std::vector<InventoryMessage> messages) {
  std::sort(
      messages.begin(), messages.end(),
      [](const InventoryMessage& a, const InventoryMessage& b) { return a.offset < b.offset; });
  std::vector<ByteRange> out;
  for (InventoryMessage& m : messages) {
    if (!out.empty() && out.back().offset == m.offset) continue;  // a sub-message: same bytes
    if (!out.empty() && out.back().length >= 0 &&
        out.back().offset + out.back().length == m.offset) {
      ByteRange& r = out.back();
      r.length = m.length < 0 ? -1 : r.length + m.length;
      r.messages.push_back(std::move(m));
      continue;
    }
    ByteRange r;
    r.offset = m.offset;
    r.length = m.length;
    r.messages.push_back(std::move(m));
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace wxroute::fetch
