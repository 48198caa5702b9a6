#include "core/polar/polar_io.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <system_error>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace wxroute {
namespace {

constexpr std::string_view kByteOrderMark = "\xEF\xBB\xBF";
constexpr size_t kMaxListedDefects = 20;
constexpr size_t kMaxFileBytes = size_t{16} << 20;
constexpr double kExpeditionGridStepDeg = 5.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr std::string_view kHeaderHelp =
    "expected a header line whose first cell is TWA\\TWS (or TWA/TWS, TWA, twa_deg\\tws_kn) "
    "followed by the TWS values in kn, e.g. \"TWA\\TWS;6;8;10\"";

struct Line {
  int number = 0;         // 1-based
  std::string_view text;  // without the line break and trailing blanks
};

struct Cell {
  std::string_view text;  // without surrounding blanks
  int column = 0;         // 1-based, in characters
  int end_column = 0;     // column just after the cell
};

// Debian's abseil has its own absl::string_view (ABSL_OPTION_USE_STD_STRING_VIEW is 0), which
// absl::StrCat and friends do not build from std::string_view: these adapt.
absl::string_view Sv(std::string_view s) { return absl::string_view(s.data(), s.size()); }
template <typename T>
const T& Sv(const T& value) {
  return value;
}
template <typename... Args>
std::string Cat(const Args&... args) {
  return absl::StrCat(Sv(args)...);
}

bool StartsWithIgnoreCase(std::string_view text, std::string_view prefix) {
  if (text.size() < prefix.size()) return false;
  for (size_t i = 0; i < prefix.size(); ++i) {
    if (absl::ascii_tolower(static_cast<unsigned char>(text[i])) !=
        absl::ascii_tolower(static_cast<unsigned char>(prefix[i]))) {
      return false;
    }
  }
  return true;
}

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; }

std::string_view TrimLeft(std::string_view s) {
  while (!s.empty() && IsBlank(s.front())) s.remove_prefix(1);
  return s;
}

std::string_view TrimRight(std::string_view s) {
  while (!s.empty() && IsBlank(s.back())) s.remove_suffix(1);
  return s;
}

// Converts increasing byte offsets of one line into 1-based character columns in one pass, so
// that a very long line costs linear time.
class ColumnCounter {
 public:
  explicit ColumnCounter(std::string_view line) : line_(line) {}
  int At(size_t offset) {
    for (; pos_ < offset && pos_ < line_.size(); ++pos_) {
      // UTF-8 continuation bytes (10xxxxxx) do not start a character.
      if ((static_cast<unsigned char>(line_[pos_]) & 0xC0) != 0x80) ++column_;
    }
    return column_;
  }

 private:
  std::string_view line_;
  size_t pos_ = 0;
  int column_ = 1;
};

// Splits on LF, CRLF or CR; drops trailing blanks of each line.
std::vector<Line> SplitLines(std::string_view text) {
  std::vector<Line> lines;
  size_t start = 0;
  int number = 0;
  while (start < text.size()) {
    size_t end = start;
    while (end < text.size() && text[end] != '\n' && text[end] != '\r') ++end;
    lines.push_back({++number, TrimRight(text.substr(start, end - start))});
    if (end + 1 < text.size() && text[end] == '\r' && text[end + 1] == '\n') ++end;
    start = end + 1;
  }
  return lines;
}

bool IsComment(const Line& line) {
  const std::string_view t = TrimLeft(line.text);
  return !t.empty() && (t.front() == '#' || t.front() == '!');
}

bool IsContent(const Line& line) { return !TrimLeft(line.text).empty() && !IsComment(line); }

size_t NextContent(const std::vector<Line>& lines, size_t from) {
  while (from < lines.size() && !IsContent(lines[from])) ++from;
  return from;
}

enum class Delimiter { kSemicolon, kTab, kComma, kSpaces };

const char* DelimiterName(Delimiter d) {
  switch (d) {
    case Delimiter::kSemicolon:
      return "';'";
    case Delimiter::kTab:
      return "tab";
    case Delimiter::kComma:
      return "','";
    case Delimiter::kSpaces:
      return "spaces";
  }
  return "?";
}

std::vector<Cell> SplitCells(std::string_view line, Delimiter delimiter) {
  std::vector<Cell> cells;
  ColumnCounter columns(line);
  const size_t n = line.size();
  if (delimiter == Delimiter::kSpaces) {
    size_t i = 0;
    while (i < n) {
      while (i < n && IsBlank(line[i])) ++i;
      if (i == n) break;
      const size_t begin = i;
      while (i < n && !IsBlank(line[i])) ++i;
      const int column = columns.At(begin);
      cells.push_back({line.substr(begin, i - begin), column, columns.At(i)});
    }
    return cells;
  }
  const char c = delimiter == Delimiter::kSemicolon ? ';'
                 : delimiter == Delimiter::kTab     ? '\t'
                                                    : ',';
  size_t start = 0;
  while (true) {
    size_t end = line.find(c, start);
    if (end == std::string_view::npos) end = n;
    size_t b = start;
    while (b < end && IsBlank(line[b])) ++b;
    size_t e = end;
    while (e > b && IsBlank(line[e - 1])) --e;
    const int column = columns.At(b);
    cells.push_back({line.substr(b, e - b), column, columns.At(e)});
    if (end == n) break;
    start = end + 1;
  }
  // Trailing delimiters are tolerated: "52;5.3;" has two cells.
  while (!cells.empty() && cells.back().text.empty()) cells.pop_back();
  return cells;
}

// The first word of a line, cut at any of the delimiters (used before the delimiter is known).
std::string_view FirstWord(std::string_view line) {
  line = TrimLeft(line);
  return line.substr(0, std::min(line.find_first_of(";\t, "), line.size()));
}

// "twa", optionally a unit suffix not starting with a letter or digit, optionally '\' or '/'
// and text starting with "tws".
bool IsLabel(std::string_view cell, std::string_view first, std::string_view second) {
  std::string lower(cell);
  for (char& c : lower) c = absl::ascii_tolower(static_cast<unsigned char>(c));
  if (!std::string_view(lower).starts_with(first)) return false;
  const size_t sep = lower.find_first_of("\\/");
  const std::string_view head = std::string_view(lower).substr(0, sep);
  if (head.size() > first.size() &&
      absl::ascii_isalnum(static_cast<unsigned char>(head[first.size()]))) {
    return false;
  }
  if (sep == std::string::npos) return true;
  return std::string_view(lower).substr(sep + 1).starts_with(second);
}
bool IsTwaLabel(std::string_view cell) { return IsLabel(cell, "twa", "tws"); }
bool IsTwsLabel(std::string_view cell) { return IsLabel(cell, "tws", "twa"); }

enum class NumberKind { kOk, kEmpty, kNotANumber, kOutOfRange };

NumberKind ParseNumber(std::string_view s, double* value) {
  if (s.empty()) return NumberKind::kEmpty;
  if (s.front() == '+') {
    s.remove_prefix(1);
    if (s.empty() || s.front() == '+' || s.front() == '-') return NumberKind::kNotANumber;
  }
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, *value);
  if (ptr != end) return NumberKind::kNotANumber;
  if (ec == std::errc::result_out_of_range) return NumberKind::kOutOfRange;
  if (ec != std::errc()) return NumberKind::kNotANumber;
  return NumberKind::kOk;
}

bool IsNumber(std::string_view s) {
  double v;
  const NumberKind kind = ParseNumber(s, &v);
  return kind == NumberKind::kOk || kind == NumberKind::kOutOfRange;
}

// What a cell holds, for the messages.
struct Quantity {
  const char* name;     // "TWA"
  const char* allowed;  // "TWA must be a number of degrees within 0-180"
};
constexpr Quantity kTwa = {"TWA", "TWA must be a number of degrees within 0-180"};
constexpr Quantity kTws = {"TWS", "TWS must be a number of knots >= 0"};
constexpr Quantity kSpeed = {"boat speed", "speeds must be finite numbers >= 0 kn"};

std::string Quote(std::string_view s) { return Cat("\"", s, "\""); }

// A value read from a cell, remembered for the "strictly increasing" checks.
struct AxisValue {
  double value = 0;
  std::string text;
  int line = 0;
  int column = 0;
};

class Checker {
 public:
  explicit Checker(std::string_view file, std::vector<PolarDefect>* defects)
      : file_(file), defects_(defects) {}

  void Add(int line, int column, std::string message) {
    defects_->push_back({file_, line, column, std::move(message)});
  }
  size_t count() const { return defects_->size(); }
  PolarDefect& at(size_t i) { return (*defects_)[i]; }

  // Parses a finite number, reporting empty / non-numeric / out-of-range / non-finite cells.
  bool Number(int line, const Cell& cell, const Quantity& q, double* value) {
    switch (ParseNumber(cell.text, value)) {
      case NumberKind::kEmpty:
        Add(line, cell.column, Cat("empty ", q.name, " cell; ", q.allowed));
        return false;
      case NumberKind::kNotANumber: {
        std::string hint;
        if (cell.text.find(',') != std::string_view::npos) {
          std::string dotted(cell.text);
          std::replace(dotted.begin(), dotted.end(), ',', '.');
          double ignored;
          if (ParseNumber(dotted, &ignored) == NumberKind::kOk) {
            hint = " (use '.' as the decimal point)";
          }
        }
        Add(line, cell.column,
            Cat(q.name, " ", Quote(cell.text), " is not a number; ", q.allowed, hint));
        return false;
      }
      case NumberKind::kOutOfRange:
        Add(line, cell.column, Cat(q.name, " ", Quote(cell.text), " is out of range; ", q.allowed));
        return false;
      case NumberKind::kOk:
        break;
    }
    if (!std::isfinite(*value)) {
      Add(line, cell.column,
          Cat(q.name, " ", Quote(cell.text), " is not a finite number; ", q.allowed));
      return false;
    }
    return true;
  }

  bool Twa(int line, const Cell& cell, double* value) {
    if (!Number(line, cell, kTwa, value)) return false;
    if (*value < 0 || *value > 180) {
      Add(line, cell.column,
          Cat("TWA ", Quote(cell.text), " is outside 0-180; TWA must be within 0-180 deg"));
      return false;
    }
    return true;
  }

  bool Tws(int line, const Cell& cell, double* value) {
    if (!Number(line, cell, kTws, value)) return false;
    if (*value < 0) {
      Add(line, cell.column, Cat("TWS ", Quote(cell.text), " is negative; TWS must be >= 0 kn"));
      return false;
    }
    return true;
  }

  bool Speed(int line, const Cell& cell, double* value) {
    if (!Number(line, cell, kSpeed, value)) return false;
    if (*value < 0) {
      Add(line, cell.column,
          Cat("boat speed ", Quote(cell.text), " is negative; speeds must be >= 0 kn"));
      return false;
    }
    return true;
  }

  // Checks that `value` is greater than `*previous` (when set) and makes it the new previous.
  // `where` says where the previous value was, `rule` states what is allowed.
  void Increasing(int line, const Cell& cell, double value, const char* name,
                  std::optional<AxisValue>* previous, const std::string& where, const char* rule) {
    if (previous->has_value() && !(value > (*previous)->value)) {
      Add(line, cell.column,
          Cat(name, " ", Quote(cell.text), " is not greater than the previous ", name, " ",
              Quote((*previous)->text), " (", where, "); ", rule));
    }
    *previous = AxisValue{value, std::string(cell.text), line, cell.column};
  }

 private:
  std::string file_;
  std::vector<PolarDefect>* defects_;
};

struct Table {
  std::vector<double> twa_deg;
  std::vector<double> tws_kn;
  std::vector<double> speed_kn;  // row-major [twa][tws]
};

void ReadGrid(const std::vector<Line>& lines, Checker* check, PolarLintReport* report,
              Table* table) {
  report->dialect = "unknown";
  size_t h = NextContent(lines, 0);
  if (h == lines.size()) {
    check->Add(1, 1,
               Cat("no header found: the file is empty or holds only comments; ", kHeaderHelp));
    return;
  }
  std::string_view word = FirstWord(lines[h].text);
  const int word_column =
      ColumnCounter(lines[h].text).At(static_cast<size_t>(word.data() - lines[h].text.data()));
  if (!IsTwaLabel(word)) {
    if (IsNumber(word)) {
      check->Add(lines[h].number, word_column,
                 Cat("no header found: the line starts with the number ", Quote(word), "; ",
                     kHeaderHelp, " (a bare matrix of speeds needs its TWA and TWS axes added)"));
      return;
    }
    if (IsTwsLabel(word)) {
      check->Add(lines[h].number, word_column,
                 Cat("header ", Quote(word),
                     " has TWS rows; this reader needs TWA rows and TWS columns: ", kHeaderHelp));
      return;
    }
    // A free-text description line; the header must follow it.
    const int description_line = lines[h].number;
    h = NextContent(lines, h + 1);
    if (h == lines.size()) {
      check->Add(description_line, 1,
                 Cat("no header found after the description line; ", kHeaderHelp));
      return;
    }
    word = FirstWord(lines[h].text);
    if (!IsTwaLabel(word)) {
      const int column =
          ColumnCounter(lines[h].text).At(static_cast<size_t>(word.data() - lines[h].text.data()));
      check->Add(lines[h].number, column,
                 Cat("no header found: found ", Quote(word), " after the description line (line ",
                     description_line, "); ", kHeaderHelp));
      return;
    }
  }

  const Line& header = lines[h];
  const std::string_view t = header.text;
  const Delimiter delimiter = t.find(';') != std::string_view::npos    ? Delimiter::kSemicolon
                              : t.find('\t') != std::string_view::npos ? Delimiter::kTab
                              : t.find(',') != std::string_view::npos  ? Delimiter::kComma
                                                                       : Delimiter::kSpaces;
  report->dialect = Cat("grid ", DelimiterName(delimiter));
  const std::vector<Cell> header_cells = SplitCells(t, delimiter);
  const size_t tws_count = header_cells.size() - 1;
  if (tws_count == 0) {
    check->Add(header.number, header_cells[0].end_column,
               Cat("header has no TWS columns; ", kHeaderHelp));
    return;
  }
  std::optional<AxisValue> previous;
  for (size_t j = 1; j < header_cells.size(); ++j) {
    const Cell& cell = header_cells[j];
    double v;
    if (check->Tws(header.number, cell, &v)) {
      const std::string where = previous ? Cat("column ", previous->column) : "";
      check->Increasing(header.number, cell, v, "TWS", &previous, where,
                        "the TWS axis must be strictly increasing");
      table->tws_kn.push_back(v);
    } else {
      table->tws_kn.push_back(kNaN);
    }
  }

  const size_t expected = tws_count + 1;
  const std::string count_rule = absl::StrFormat(
      "expected %d: the TWA then one speed for each of the %d TWS values of the header (line %d)",
      expected, tws_count, header.number);
  int rows = 0;
  size_t too_many_rows_defect = 0;
  previous.reset();
  for (size_t i = h + 1; i < lines.size(); ++i) {
    const Line& line = lines[i];
    if (!IsContent(line)) continue;
    const std::vector<Cell> cells = SplitCells(line.text, delimiter);
    if (cells.empty()) continue;  // a line of bare delimiters, as spreadsheets write
    ++rows;
    if (rows == PolarCurve::kMaxKnots + 1) {
      too_many_rows_defect = check->count();
      check->Add(line.number, 1, "");  // message set below, once the row count is known
    }
    double twa;
    if (check->Twa(line.number, cells[0], &twa)) {
      const std::string where = previous ? Cat("line ", previous->line) : "";
      check->Increasing(line.number, cells[0], twa, "TWA", &previous, where,
                        "the TWA axis must be strictly increasing");
    } else {
      twa = kNaN;
    }
    table->twa_deg.push_back(twa);
    if (cells.size() < expected) {
      check->Add(line.number, cells.back().end_column,
                 absl::StrFormat("row has %d cells; %s", cells.size(), count_rule));
    } else if (cells.size() > expected) {
      check->Add(line.number, cells[expected].column,
                 absl::StrFormat("row has %d cells; %s", cells.size(), count_rule));
    }
    for (size_t j = 1; j < expected; ++j) {
      double v = kNaN;
      if (j < cells.size() && !check->Speed(line.number, cells[j], &v)) v = kNaN;
      table->speed_kn.push_back(v);
    }
  }
  if (rows == 0) {
    check->Add(header.number, 1,
               "no data rows after the header; expected one row per TWA: the TWA (deg) then one "
               "speed (kn) per TWS value of the header");
  }
  if (rows > PolarCurve::kMaxKnots) {
    check->at(too_many_rows_defect).message =
        absl::StrFormat("the table has %d TWA rows; at most %d are allowed (this is row %d)", rows,
                        PolarCurve::kMaxKnots, PolarCurve::kMaxKnots + 1);
  }
}

bool IsExpeditionHeader(const Line& line) {
  return StartsWithIgnoreCase(TrimLeft(line.text), "!expedition polar");
}

// Speed of one Expedition line at `twa`: linear between its pairs, 0 below its first TWA, its
// last speed above its last TWA.
double LineSpeedAt(const std::vector<double>& twa, const std::vector<double>& speed, double t) {
  if (t < twa.front()) return 0.0;
  if (t >= twa.back()) return speed.back();
  const size_t hi = static_cast<size_t>(std::upper_bound(twa.begin(), twa.end(), t) - twa.begin());
  const double w = (t - twa[hi - 1]) / (twa[hi] - twa[hi - 1]);
  return (1 - w) * speed[hi - 1] + w * speed[hi];
}

void ReadExpedition(const std::vector<Line>& lines, size_t header_index, Checker* check,
                    PolarLintReport* report, Table* table) {
  report->dialect = "expedition";
  struct ExpLine {
    double tws = 0;
    std::vector<double> twa;
    std::vector<double> speed;
  };
  std::vector<ExpLine> exp_lines;
  bool sniffed = false;
  Delimiter delimiter = Delimiter::kSpaces;
  std::optional<AxisValue> previous_tws;
  for (size_t i = header_index + 1; i < lines.size(); ++i) {
    const Line& line = lines[i];
    if (!IsContent(line)) continue;
    if (!sniffed) {
      sniffed = true;
      delimiter = line.text.find(';') != std::string_view::npos   ? Delimiter::kSemicolon
                  : line.text.find(',') != std::string_view::npos ? Delimiter::kComma
                                                                  : Delimiter::kSpaces;
    }
    const std::vector<Cell> cells = SplitCells(line.text, delimiter);
    if (cells.empty()) continue;
    ExpLine parsed;
    if (check->Tws(line.number, cells[0], &parsed.tws)) {
      const std::string where = previous_tws ? Cat("line ", previous_tws->line) : std::string();
      check->Increasing(line.number, cells[0], parsed.tws, "TWS", &previous_tws, where,
                        "the TWS values of the lines must be strictly increasing");
    } else {
      parsed.tws = kNaN;
    }
    const size_t values = cells.size() - 1;
    if (values == 0) {
      check->Add(line.number, cells[0].end_column,
                 "no TWA/speed pairs after the TWS; an Expedition line is TWS then TWA/speed "
                 "pairs: TWS twa1 spd1 twa2 spd2 ...");
    } else if (values % 2 == 1) {
      check->Add(line.number, cells.back().column,
                 absl::StrFormat("odd number of values after the TWS (%d); an Expedition line "
                                 "is TWS then TWA/speed pairs: TWS twa1 spd1 twa2 spd2 ...",
                                 values));
    }
    std::optional<AxisValue> previous_twa;
    for (size_t k = 1; k + 1 < cells.size(); k += 2) {
      double twa;
      double speed;
      bool ok = check->Twa(line.number, cells[k], &twa);
      if (ok) {
        check->Increasing(line.number, cells[k], twa, "TWA", &previous_twa, "on this line",
                          "the TWAs of a line must be strictly increasing");
      }
      ok = check->Speed(line.number, cells[k + 1], &speed) && ok;
      if (ok) {
        parsed.twa.push_back(twa);
        parsed.speed.push_back(speed);
      }
    }
    exp_lines.push_back(std::move(parsed));
  }
  if (exp_lines.empty()) {
    check->Add(lines[header_index].number, 1,
               "no data rows after the \"!Expedition polar\" line; expected lines of TWS "
               "twa1 spd1 twa2 spd2 ...");
    return;
  }
  if (check->count() > 0) return;  // nothing sound to resample

  std::vector<double> all_twa;
  for (const ExpLine& l : exp_lines) all_twa.insert(all_twa.end(), l.twa.begin(), l.twa.end());
  std::sort(all_twa.begin(), all_twa.end());
  all_twa.erase(std::unique(all_twa.begin(), all_twa.end()), all_twa.end());
  if (all_twa.size() > static_cast<size_t>(PolarCurve::kMaxKnots)) {
    const double first = all_twa.front();
    all_twa.clear();
    for (int k = 0;; ++k) {
      const double t = first + kExpeditionGridStepDeg * k;
      if (t > 180) break;
      all_twa.push_back(t);
    }
    if (all_twa.back() < 180) all_twa.push_back(180);
  }
  table->twa_deg = all_twa;
  for (const ExpLine& l : exp_lines) table->tws_kn.push_back(l.tws);
  table->speed_kn.resize(all_twa.size() * exp_lines.size());
  for (size_t a = 0; a < all_twa.size(); ++a) {
    for (size_t s = 0; s < exp_lines.size(); ++s) {
      table->speed_kn[a * exp_lines.size() + s] =
          LineSpeedAt(exp_lines[s].twa, exp_lines[s].speed, all_twa[a]);
    }
  }
}

std::string PolarName(std::string_view source_name) {
  const size_t slash = source_name.find_last_of("/\\");
  std::string_view base =
      slash == std::string_view::npos ? source_name : source_name.substr(slash + 1);
  const size_t dot = base.find_last_of('.');
  if (dot != std::string_view::npos && dot > 0) base = base.substr(0, dot);
  return base.empty() ? std::string("polar") : std::string(base);
}

// Runs the reader; on success (no defects) `polar` holds the result.
PolarLintReport Analyze(std::string_view text, std::string_view source_name,
                        std::unique_ptr<Polar>* polar) {
  PolarLintReport report;
  Checker check(source_name, &report.defects);
  if (text.starts_with(kByteOrderMark)) text.remove_prefix(kByteOrderMark.size());
  const std::vector<Line> lines = SplitLines(text);
  Table table;
  size_t first = 0;
  while (first < lines.size() && TrimLeft(lines[first].text).empty()) ++first;
  if (first < lines.size() && IsExpeditionHeader(lines[first])) {
    ReadExpedition(lines, first, &check, &report, &table);
  } else {
    ReadGrid(lines, &check, &report, &table);
  }
  if (!report.defects.empty()) return report;
  StatusOr<Polar> made = Polar::Create(PolarName(source_name), std::move(table.twa_deg),
                                       std::move(table.tws_kn), std::move(table.speed_kn));
  if (!made.ok()) {
    // The checks above cover Polar::Create's rules; this keeps the linter honest if they drift.
    check.Add(1, 1, std::string(made.status().message()));
    return report;
  }
  if (polar != nullptr) *polar = std::make_unique<Polar>(*std::move(made));
  return report;
}

}  // namespace

std::string FormatPolarDefect(const PolarDefect& defect) {
  return absl::StrFormat("%s:%d:%d: %s", defect.file, defect.line, defect.column, defect.message);
}

PolarLintReport LintPolarText(std::string_view text, std::string_view source_name) {
  return Analyze(text, source_name, nullptr);
}

StatusOr<Polar> ParsePolarText(std::string_view text, std::string_view source_name) {
  std::unique_ptr<Polar> polar;
  const PolarLintReport report = Analyze(text, source_name, &polar);
  if (report.ok()) return std::move(*polar);
  std::string message;
  const size_t listed = std::min(report.defects.size(), kMaxListedDefects);
  for (size_t i = 0; i < listed; ++i) {
    if (i > 0) message += '\n';
    message += FormatPolarDefect(report.defects[i]);
  }
  if (report.defects.size() > listed) {
    absl::StrAppend(&message, "\n... and ", report.defects.size() - listed, " more");
  }
  return absl::InvalidArgumentError(message);
}

StatusOr<Polar> ReadPolarFile(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (status.type() == fs::file_type::not_found) {
    return absl::NotFoundError(absl::StrFormat("polar file \"%s\" does not exist", path));
  }
  if (status.type() == fs::file_type::directory) {
    return InvalidArgument("polar file \"%s\" is a directory; expected a polar text file", path);
  }
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) {
    const std::string reason = std::error_code(errno, std::generic_category()).message();
    return InvalidArgument("cannot open polar file \"%s\": %s", path, reason);
  }
  std::string text;
  char buffer[1 << 16];
  size_t got;
  while ((got = std::fread(buffer, 1, sizeof(buffer), file)) > 0) {
    text.append(buffer, got);
    if (text.size() > kMaxFileBytes) break;
  }
  const bool read_error = std::ferror(file) != 0;
  std::fclose(file);
  if (read_error) {
    return InvalidArgument("cannot read polar file \"%s\"", path);
  }
  if (text.size() > kMaxFileBytes) {
    return InvalidArgument("polar file \"%s\" is larger than 16 MiB; a polar is a small text table",
                           path);
  }
  return ParsePolarText(text, path);
}

}  // namespace wxroute
