#include "core/polar/polar_io.h"

#include <algorithm>
#include <array>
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
#include "absl/strings/str_join.h"

namespace wxroute {
namespace {

constexpr std::string_view kByteOrderMark = "\xEF\xBB\xBF";
constexpr size_t kMaxListedDefects = 20;
constexpr size_t kMaxFileBytes = size_t{16} << 20;
constexpr double kExpeditionGridStepDeg = 5.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr int kMaxLines = 100000;      // lines with something on them
constexpr int kMaxAllLines = 1000000;  // blank lines included (they cost only their entry)
constexpr size_t kMaxCellsPerLine = 1024;
// A zero-speed row followed by a positive one further than this is reported: interpolation
// between them invents speed the table does not state.
constexpr double kZeroRowGapDeg = 10.0;

struct Line {
  int number = 0;         // 1-based
  std::string_view text;  // without the line break and trailing blanks
};

struct Cell {
  std::string_view text;  // without surrounding blanks; may end with a unit ("6kn", "52°")
  int column = 0;         // 1-based, in characters
  int end_column = 0;     // column just after the cell
  size_t offset = 0;      // byte offset in the line
};

// Where a value came from, for the messages.
struct Origin {
  int line = 0;
  int column = 0;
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

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (absl::ascii_tolower(static_cast<unsigned char>(a[i])) !=
        absl::ascii_tolower(static_cast<unsigned char>(b[i]))) {
      return false;
    }
  }
  return true;
}

bool StartsWithIgnoreCase(std::string_view text, std::string_view prefix) {
  return text.size() >= prefix.size() && EqualsIgnoreCase(text.substr(0, prefix.size()), prefix);
}

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; }
bool IsDigit(char c) { return c >= '0' && c <= '9'; }
bool IsAlpha(char c) { return absl::ascii_isalpha(static_cast<unsigned char>(c)); }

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

// Splits on LF, CRLF or CR; drops trailing blanks of each line. Stops at the kMaxLines + 1-th
// line that is not blank, or after kMaxAllLines lines in all (`*too_many` is set then, and
// `*too_many_at` is the line where it stopped).
std::vector<Line> SplitLines(std::string_view text, bool* too_many, int* too_many_at) {
  std::vector<Line> lines;
  size_t start = 0;
  int number = 0, filled = 0;
  *too_many = false;
  while (start < text.size()) {
    if (number == kMaxAllLines) {
      *too_many = true;
      *too_many_at = number + 1;
      break;
    }
    size_t end = start;
    while (end < text.size() && text[end] != '\n' && text[end] != '\r') ++end;
    const std::string_view line = TrimRight(text.substr(start, end - start));
    if (!TrimLeft(line).empty() && ++filled > kMaxLines) {
      *too_many = true;
      *too_many_at = number + 1;
      break;
    }
    lines.push_back({++number, line});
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

// A comment "# wxroute KEY VALUES..." (or "!wxroute", "# wxroute:"): the byte offset of KEY in
// the line, or npos.
size_t DirectiveOffset(const Line& line) {
  const std::string_view t = TrimLeft(line.text);
  if (t.empty() || (t.front() != '#' && t.front() != '!')) return std::string_view::npos;
  std::string_view rest = TrimLeft(t.substr(1));
  if (!StartsWithIgnoreCase(rest, "wxroute")) return std::string_view::npos;
  rest.remove_prefix(7);
  if (!rest.empty() && !IsBlank(rest.front()) && rest.front() != ':') {
    return std::string_view::npos;
  }
  if (!rest.empty() && rest.front() == ':') rest.remove_prefix(1);
  rest = TrimLeft(rest);
  return static_cast<size_t>(rest.data() - line.text.data());
}

enum class CommaMode { kSeparator, kDecimal };

// On a line that has a ';', a ',' between two digits is a decimal comma (the spreadsheet export
// of locales that write 5,31); elsewhere a ',' separates cells.
CommaMode DefaultCommaMode(std::string_view line) {
  return line.find(';') != std::string_view::npos ? CommaMode::kDecimal : CommaMode::kSeparator;
}
CommaMode OtherCommaMode(CommaMode m) {
  return m == CommaMode::kDecimal ? CommaMode::kSeparator : CommaMode::kDecimal;
}

enum class Units { kDegrees, kKnots, kAny };
enum class NumberKind { kOk, kEmpty, kNotANumber, kOutOfRange, kWrongUnit };

template <typename List>
bool UnitIn(std::string_view unit, const List& list) {
  for (std::string_view u : list) {
    if (EqualsIgnoreCase(unit, u)) return true;
  }
  return false;
}
constexpr std::array<std::string_view, 6> kDegreeUnits = {"\xC2\xB0", "\xC2\xBA", "deg",
                                                          "degs",     "degree",   "degrees"};
constexpr std::array<std::string_view, 6> kKnotUnits = {"kn", "kt", "kts", "knot", "knots", "kn."};
constexpr std::array<std::string_view, 10> kOtherUnits = {"m/s", "mps", "ms",  "km/h", "kmh",
                                                          "kph", "mph", "bft", "%",    "rad"};

// A unit written as a cell of its own after a number ("10 kts", "52 °", "3 m/s").
bool IsUnitWord(std::string_view w) {
  return UnitIn(w, kDegreeUnits) || UnitIn(w, kKnotUnits) || UnitIn(w, kOtherUnits);
}

// Splits a line into cells. ';' and ',' (see CommaMode) separate cells; so do runs of blanks
// (spaces and tabs), which may also surround a ';' or ','. Two separators with nothing but
// blanks between them hold an empty cell, and so does a ';' or ',' at the start of the line;
// empty cells at the end of the line are dropped. A unit standing alone after a number joins
// it. At most kMaxCellsPerLine + 1 cells are returned (`*too_many` is set when there are more).
std::vector<Cell> Tokenize(std::string_view line, CommaMode mode, bool* too_many = nullptr) {
  std::vector<Cell> cells;
  ColumnCounter columns(line);
  const size_t n = line.size();
  auto is_hard = [&](size_t k) {
    const char c = line[k];
    if (c == ';') return true;
    if (c != ',') return false;
    return !(mode == CommaMode::kDecimal && k > 0 && k + 1 < n && IsDigit(line[k - 1]) &&
             IsDigit(line[k + 1]));
  };
  bool hard_pending = false;
  bool first = true;
  if (too_many != nullptr) *too_many = false;
  size_t i = 0;
  while (i < n) {
    while (i < n && IsBlank(line[i])) ++i;
    if (i == n) break;
    if (is_hard(i)) {
      if (first || hard_pending) {
        const int column = columns.At(i);
        cells.push_back({line.substr(i, 0), column, column, i});
      }
      hard_pending = true;
      first = false;
      ++i;
    } else {
      const size_t begin = i;
      while (i < n && !IsBlank(line[i]) && !is_hard(i)) ++i;
      const std::string_view text = line.substr(begin, i - begin);
      if (!hard_pending && !cells.empty() && !cells.back().text.empty() && IsUnitWord(text)) {
        Cell& previous = cells.back();
        previous.text = line.substr(previous.offset, i - previous.offset);
        previous.end_column = columns.At(i);
      } else {
        const int column = columns.At(begin);
        cells.push_back({text, column, columns.At(i), begin});
      }
      hard_pending = false;
      first = false;
    }
    if (cells.size() > kMaxCellsPerLine) {
      if (too_many != nullptr) *too_many = true;
      break;
    }
  }
  while (!cells.empty() && cells.back().text.empty()) cells.pop_back();
  return cells;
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

// The rest of a header label written over several cells: "TWA - TWS", "TWA / TWS [kn]".
bool IsLabelPart(std::string_view cell) {
  if (cell.empty()) return false;
  if (IsTwaLabel(cell) || IsTwsLabel(cell) || IsUnitWord(cell)) return true;
  if (cell.find_first_not_of("-\\/|x") == std::string_view::npos) return true;
  return (cell.front() == '(' || cell.front() == '[') && (cell.back() == ')' || cell.back() == ']');
}

// Parses a number with an optional unit suffix (blanks allowed before it). A ',' left in the
// cell by the tokenizer is a decimal comma. `*unit` receives the suffix.
NumberKind ParseNumber(std::string_view s, Units units, double* value, std::string* unit) {
  unit->clear();
  if (s.empty()) return NumberKind::kEmpty;
  std::string text(s);
  std::replace(text.begin(), text.end(), ',', '.');
  std::string_view t = text;
  if (t.front() == '+') {
    t.remove_prefix(1);
    if (t.empty() || t.front() == '+' || t.front() == '-') return NumberKind::kNotANumber;
  }
  const char* end = t.data() + t.size();
  const auto [ptr, ec] = std::from_chars(t.data(), end, *value);
  if (ptr == t.data() || (ec != std::errc() && ec != std::errc::result_out_of_range)) {
    return NumberKind::kNotANumber;
  }
  const std::string_view rest = TrimLeft(std::string_view(ptr, static_cast<size_t>(end - ptr)));
  if (!rest.empty()) {
    const bool degrees = UnitIn(rest, kDegreeUnits), knots = UnitIn(rest, kKnotUnits);
    const bool ok = units == Units::kAny       ? degrees || knots
                    : units == Units::kDegrees ? degrees
                                               : knots;
    if (!ok) {
      if (!degrees && !knots && !UnitIn(rest, kOtherUnits)) return NumberKind::kNotANumber;
      *unit = std::string(rest);
      return NumberKind::kWrongUnit;
    }
    *unit = std::string(rest);
  }
  if (ec == std::errc::result_out_of_range) return NumberKind::kOutOfRange;
  return NumberKind::kOk;
}

bool IsNumber(std::string_view s) {
  double v;
  std::string unit;
  const NumberKind kind = ParseNumber(s, Units::kAny, &v, &unit);
  return kind == NumberKind::kOk || kind == NumberKind::kOutOfRange;
}

// What a cell holds, for the messages.
struct Quantity {
  const char* name;     // "TWA"
  const char* allowed;  // "TWA must be a number of degrees within 0-180"
  Units units;
  const char* unit_rule;
};
constexpr Quantity kTwa = {"TWA", "TWA must be a number of degrees within 0-180", Units::kDegrees,
                           "TWA must be in degrees: a bare number, or with \xC2\xB0 or deg"};
constexpr Quantity kTws = {"TWS", "TWS must be a number of knots >= 0", Units::kKnots,
                           "TWS must be in knots: a bare number, or with kn, kt, kts or knots"};
constexpr Quantity kSpeed = {
    "boat speed", "speeds must be finite numbers >= 0 kn", Units::kKnots,
    "boat speeds must be in knots: a bare number, or with kn, kt, kts or knots"};
constexpr Quantity kAngle = {"angle", "beat and run angles must be degrees within 0-180",
                             Units::kDegrees,
                             "angles must be in degrees: a bare number, or with \xC2\xB0 or deg"};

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
  Checker(std::string_view file, std::vector<PolarDefect>* defects,
          std::vector<PolarDefect>* warnings)
      : file_(file), defects_(defects), warnings_(warnings) {}

  void Add(int line, int column, std::string message) {
    defects_->push_back({file_, line, column, std::move(message)});
  }
  void Warn(int line, int column, std::string message) {
    warnings_->push_back({file_, line, column, Cat("warning: ", message)});
  }
  size_t count() const { return defects_->size(); }
  PolarDefect& at(size_t i) { return (*defects_)[i]; }

  // Parses a finite number, reporting empty / non-numeric / out-of-range / non-finite cells.
  bool Number(int line, const Cell& cell, const Quantity& q, double* value) {
    std::string unit;
    switch (ParseNumber(cell.text, q.units, value, &unit)) {
      case NumberKind::kEmpty:
        Add(line, cell.column, Cat("empty ", q.name, " cell; ", q.allowed));
        return false;
      case NumberKind::kNotANumber:
        Add(line, cell.column, Cat(q.name, " ", Quote(cell.text), " is not a number; ", q.allowed));
        return false;
      case NumberKind::kWrongUnit:
        Add(line, cell.column,
            Cat(q.name, " ", Quote(cell.text), " has the unit ", Quote(unit), "; ", q.unit_rule));
        return false;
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

  bool Angle(int line, const Cell& cell, const Quantity& q, double* value) {
    if (!Number(line, cell, q, value)) return false;
    if (*value < 0 || *value > 180) {
      Add(line, cell.column,
          Cat(q.name, " ", Quote(cell.text), " is outside 0-180; ", q.name,
              " must be within 0-180 deg"));
      return false;
    }
    return true;
  }
  bool Twa(int line, const Cell& cell, double* value) { return Angle(line, cell, kTwa, value); }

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
  std::vector<PolarDefect>* warnings_;
};

// Beat or run angles stated by a table row or a "# wxroute" line: one value, or one per TWS.
struct StatedAngles {
  int line = 0;        // 0: not stated
  std::string source;  // "the beat angle row", "the \"# wxroute beat\" line"
  std::vector<Cell> cells;
};

struct Table {
  std::vector<double> twa_deg;
  std::vector<double> tws_kn;
  std::vector<double> speed_kn;    // row-major [twa][tws]
  std::vector<Origin> twa_origin;  // where each TWA was read
  StatedAngles beat, run;
};

enum class RowLabel { kNone, kBeat, kRun, kIgnored, kUnknown };

// A row whose first cells are words: "Beat angle", "Gybe angles:", "Run VMG (kn)".
RowLabel ClassifyRowLabel(const std::vector<Cell>& cells, size_t* value_start, std::string* label) {
  *value_start = 0;
  if (cells.empty() || cells[0].text.empty() || !IsAlpha(cells[0].text.front())) {
    return RowLabel::kNone;
  }
  if (IsNumber(cells[0].text)) return RowLabel::kNone;  // "nan", "inf": checked as numbers
  std::string words;
  size_t k = 0;
  for (; k < cells.size() && !cells[k].text.empty() && !IsNumber(cells[k].text); ++k) {
    if (!words.empty()) words += ' ';
    words += std::string(cells[k].text);
  }
  *value_start = k;
  *label = words;
  // Lower case, letters and single spaces only; a unit word at the end is dropped.
  std::string norm;
  for (char c : words) {
    if (IsAlpha(c)) {
      norm += absl::ascii_tolower(static_cast<unsigned char>(c));
    } else if (!norm.empty() && norm.back() != ' ') {
      norm += ' ';
    }
  }
  while (!norm.empty() && norm.back() == ' ') norm.pop_back();
  for (std::string_view unit : {" deg", " degrees", " kn", " kts", " kt", " knots"}) {
    if (std::string_view(norm).ends_with(unit)) norm.resize(norm.size() - unit.size());
  }
  auto in = [&](std::initializer_list<std::string_view> list) {
    for (std::string_view w : list) {
      if (norm == w) return true;
    }
    return false;
  };
  if (in({"beat", "beat angle", "beat angles", "beat twa", "upwind", "upwind angle",
          "upwind angles", "upwind twa"})) {
    return RowLabel::kBeat;
  }
  if (in({"run", "run angle", "run angles", "run twa", "gybe", "gybe angle", "gybe angles",
          "gybe twa", "jibe angle", "jibe angles", "downwind", "downwind angle", "downwind angles",
          "downwind twa"})) {
    return RowLabel::kRun;
  }
  if (in({"beat vmg", "run vmg", "gybe vmg", "upwind vmg", "downwind vmg", "beat speed",
          "run speed", "gybe speed", "beat bsp", "run bsp", "upwind speed", "downwind speed"})) {
    return RowLabel::kIgnored;
  }
  return RowLabel::kUnknown;
}

constexpr std::string_view kHeaderHelp =
    "expected a header line whose first cell is TWA\\TWS (or TWA/TWS, TWA, twa_deg\\tws_kn; "
    "TWS\\TWA for a table with TWS rows) followed by the TWS values in kn, e.g. "
    "\"TWA\\TWS;6;8;10\"";

std::string DialectName(std::string_view header, bool transposed) {
  const char* d = header.find(';') != std::string_view::npos    ? "';'"
                  : header.find('\t') != std::string_view::npos ? "tab"
                  : header.find(',') != std::string_view::npos  ? "','"
                                                                : "spaces";
  return Cat("grid ", d, transposed ? " (TWS rows)" : "");
}

// Cells of a data row: the split whose cell count is `expected`, trying the line's default
// comma mode first.
std::vector<Cell> RowCells(std::string_view text, size_t expected, bool* too_many) {
  const CommaMode mode = DefaultCommaMode(text);
  std::vector<Cell> cells = Tokenize(text, mode, too_many);
  if (cells.size() != expected && text.find(',') != std::string_view::npos) {
    bool other_too_many = false;
    std::vector<Cell> other = Tokenize(text, OtherCommaMode(mode), &other_too_many);
    if (other.size() == expected) {
      *too_many = other_too_many;
      return other;
    }
  }
  return cells;
}

bool AllNumbers(const std::vector<Cell>& cells) {
  for (const Cell& c : cells) {
    if (!IsNumber(c.text)) return false;
  }
  return !cells.empty();
}

// A grid's header line: where it is, which way the table runs and its cells.
struct GridHeader {
  size_t h = 0;  // index of the header line
  bool transposed = false;
  size_t label_cells = 0;  // cells of the header before its first value
  std::vector<Cell> cells;
  bool too_long = false;
};

// A header without a corner cell ("    6   8   10" over "52 5.3 6.1 6.9"): every cell of the
// line at h is a number and the next content row has one cell more.
bool IsBareHeader(const std::vector<Line>& lines, size_t h, const std::vector<Cell>& cells) {
  size_t next = h + 1;
  while (next < lines.size() && !IsContent(lines[next])) ++next;
  if (!AllNumbers(cells) || next >= lines.size()) return false;
  const std::vector<Cell> row = Tokenize(lines[next].text, DefaultCommaMode(lines[next].text));
  return row.size() == cells.size() + 1 && AllNumbers(row);
}

// Finds the header: title lines (their first cell neither a number nor a label) may come
// before it. False (with the defect added) when there is none.
bool FindGridHeader(const std::vector<Line>& lines, Checker* check, GridHeader* out) {
  int first_title_line = 0;
  for (size_t& h = out->h;; ++h) {
    while (h < lines.size() && !IsContent(lines[h])) ++h;
    if (h == lines.size()) {
      if (first_title_line == 0) {
        check->Add(1, 1,
                   Cat("no header found: the file is empty or holds only comments; ", kHeaderHelp));
      } else {
        check->Add(first_title_line, 1,
                   Cat("no header found after the title line(s) starting on line ",
                       first_title_line, "; ", kHeaderHelp));
      }
      return false;
    }
    out->cells = Tokenize(lines[h].text, DefaultCommaMode(lines[h].text), &out->too_long);
    if (out->cells.empty()) continue;  // a line of bare delimiters
    const Cell& first = out->cells[0];
    if (first.text.empty()) {
      out->label_cells = 1;  // ";6;8;10": an empty corner cell
      return true;
    }
    if (IsTwaLabel(first.text) || IsTwsLabel(first.text)) {
      out->transposed = IsTwsLabel(first.text);
      out->label_cells = 1;
      while (out->label_cells < out->cells.size() &&
             IsLabelPart(out->cells[out->label_cells].text)) {
        ++out->label_cells;
      }
      return true;
    }
    if (IsNumber(first.text)) {
      if (IsBareHeader(lines, h, out->cells)) {
        out->label_cells = 0;
        return true;
      }
      if (first_title_line == 0) {
        check->Add(lines[h].number, first.column,
                   Cat("no header found: the line starts with the number ", Quote(first.text), "; ",
                       kHeaderHelp, " (a bare matrix of speeds needs its TWA and TWS axes added)"));
      } else {
        check->Add(
            lines[h].number, first.column,
            Cat("no header found: found ", Quote(first.text),
                " after the title line(s) starting on line ", first_title_line, "; ", kHeaderHelp));
      }
      return false;
    }
    if (first_title_line == 0) first_title_line = lines[h].number;  // a title line
  }
}

// The rows of a grid after its header: the axis values, the speeds, the stated beat and run
// angle rows, with a defect for each bad cell.
class GridBody {
 public:
  GridBody(const GridHeader& header, const Line& line, Checker* check, Table* table)
      : header_(header),
        line_(line),
        check_(check),
        table_(table),
        transposed_(header.transposed),
        column_q_(transposed_ ? kTwa : kTws),
        row_q_(transposed_ ? kTws : kTwa),
        column_max_(transposed_ ? Polar::kMaxTwaRows : Polar::kMaxTwsColumns),
        row_max_(transposed_ ? Polar::kMaxTwsColumns : Polar::kMaxTwaRows),
        value_count_(header.cells.size() - header.label_cells),
        expected_(value_count_ + 1) {}

  // The header's axis: TWS values (TWA rows), or TWA values (TWS rows). False (with the
  // defect) when it has none or too many.
  bool ReadAxis() {
    const std::vector<Cell>& cells = header_.cells;
    if (value_count_ == 0) {
      check_->Add(line_.number, cells.back().end_column,
                  Cat("header has no ", column_q_.name, " columns; ", kHeaderHelp));
      return false;
    }
    if (value_count_ > column_max_) {
      check_->Add(
          line_.number, cells[header_.label_cells + column_max_].column,
          absl::StrFormat("the header has %s%d %s values; at most %d are allowed",
                          header_.too_long ? "more than " : "",
                          std::min(value_count_, kMaxCellsPerLine), column_q_.name, column_max_));
      return false;
    }
    std::optional<AxisValue> previous;
    for (size_t j = header_.label_cells; j < cells.size(); ++j) {
      const Cell& cell = cells[j];
      double v;
      const bool ok =
          transposed_ ? check_->Twa(line_.number, cell, &v) : check_->Tws(line_.number, cell, &v);
      if (ok) {
        const std::string where = previous ? Cat("column ", previous->column) : "";
        check_->Increasing(line_.number, cell, v, column_q_.name, &previous, where,
                           transposed_ ? "the TWA axis must be strictly increasing"
                                       : "the TWS axis must be strictly increasing");
        columns_.push_back(v);
      } else {
        columns_.push_back(kNaN);
      }
      if (transposed_) table_->twa_origin.push_back({line_.number, cell.column});
    }
    count_rule_ = absl::StrFormat(
        "expected %d: the %s then one speed for each of the %d %s values of the header (line %d)",
        expected_, row_q_.name, value_count_, column_q_.name, line_.number);
    return true;
  }

  // One line after the header.
  void ReadLine(const Line& line) {
    if (!IsContent(line)) return;
    bool too_many_cells = false;
    const std::vector<Cell> cells = RowCells(line.text, expected_, &too_many_cells);
    if (cells.empty()) return;  // a line of bare delimiters, as spreadsheets write
    size_t value_start = 0;
    std::string label;
    const RowLabel kind = ClassifyRowLabel(cells, &value_start, &label);
    if (kind == RowLabel::kIgnored) return;
    if (kind == RowLabel::kBeat || kind == RowLabel::kRun) {
      ReadAngleRow(kind, line, cells, value_start, label);
      return;
    }
    if (kind == RowLabel::kUnknown && value_start > 1) {
      check_->Add(
          line.number, cells[0].column,
          Cat("row label ", Quote(label), " is not known; a row starts with its ", row_q_.name,
              ", or is a \"beat angle\" or \"run angle\" row (\"beat VMG\" and \"run "
              "VMG\" rows are skipped)"));
      return;
    }
    ReadDataRow(line, cells, too_many_cells);
  }

  // The table from the rows read; false (with the defect) when there are none or too many.
  bool Finish() {
    if (rows_.empty()) {
      check_->Add(line_.number, 1,
                  Cat("no data rows after the header; expected one row per ", row_q_.name, ": the ",
                      row_q_.name, " then one speed per ", column_q_.name, " value of the header"));
      return false;
    }
    if (rows_.size() > row_max_) {
      check_->at(too_many_rows_defect_).message =
          absl::StrFormat("the table has %d %s rows; at most %d are allowed (this is row %d)%s",
                          rows_.size(), row_q_.name, row_max_, row_max_ + 1,
                          transposed_ ? "" : " (0.5 degree steps over 0-180 need 361)");
      return false;
    }
    if (!transposed_) {
      table_->twa_deg = std::move(rows_);
      table_->tws_kn = std::move(columns_);
      table_->speed_kn = std::move(speeds_);
      return true;
    }
    table_->twa_deg = std::move(columns_);
    table_->tws_kn = std::move(rows_);
    const size_t nt = table_->twa_deg.size(), ns = table_->tws_kn.size();
    table_->speed_kn.assign(nt * ns, kNaN);
    for (size_t s = 0; s < ns; ++s) {
      for (size_t a = 0; a < nt; ++a) table_->speed_kn[a * ns + s] = speeds_[s * nt + a];
    }
    return true;
  }

 private:
  // A "beat angle" or "run angle" row: the angles stated per TWS (tables with TWA rows only).
  void ReadAngleRow(RowLabel kind, const Line& line, const std::vector<Cell>& cells,
                    size_t value_start, const std::string& label) {
    StatedAngles& stated = kind == RowLabel::kBeat ? table_->beat : table_->run;
    const char* what = kind == RowLabel::kBeat ? "beat" : "run";
    if (transposed_) {
      check_->Add(line.number, cells[0].column,
                  Cat("a ", Quote(label),
                      " row is read in tables with TWA rows only; in a table with TWS rows state "
                      "the angles with a line \"# wxroute ",
                      what, " ANGLE...\""));
      return;
    }
    if (stated.line != 0) {
      check_->Add(
          line.number, cells[0].column,
          Cat("a second ", what, " angle row; the first is on line ", stated.line, "; keep one"));
      return;
    }
    stated.line = line.number;
    stated.source = Cat("the ", Quote(label), " row");
    stated.cells.assign(cells.begin() + static_cast<std::ptrdiff_t>(value_start), cells.end());
    if (stated.cells.size() != value_count_) {
      const int column = stated.cells.size() < value_count_ ? cells.back().end_column
                                                            : stated.cells[value_count_].column;
      check_->Add(line.number, column,
                  absl::StrFormat("%s row has %d angles; expected one for each of the %d TWS "
                                  "values of the header (line %d)",
                                  Quote(label), stated.cells.size(), value_count_, line_.number));
      stated.cells.clear();
    }
  }

  // A row of speeds after its TWA (or TWS).
  void ReadDataRow(const Line& line, const std::vector<Cell>& cells, bool too_many_cells) {
    rows_.push_back(kNaN);
    if (rows_.size() == row_max_ + 1) {
      too_many_rows_defect_ = check_->count();
      check_->Add(line.number, 1, "");  // message set in Finish, once the row count is known
    }
    if (rows_.size() > row_max_) return;  // counted only: memory stays bounded
    double v;
    const bool ok = transposed_ ? check_->Tws(line.number, cells[0], &v)
                                : check_->Twa(line.number, cells[0], &v);
    if (ok) {
      const std::string where = previous_row_ ? Cat("line ", previous_row_->line) : "";
      check_->Increasing(line.number, cells[0], v, row_q_.name, &previous_row_, where,
                         transposed_ ? "the TWS axis must be strictly increasing"
                                     : "the TWA axis must be strictly increasing");
      rows_.back() = v;
    }
    if (!transposed_) table_->twa_origin.push_back({line.number, cells[0].column});
    if (cells.size() < expected_) {
      check_->Add(line.number, cells.back().end_column,
                  absl::StrFormat("row has %d cells; %s", cells.size(), count_rule_));
    } else if (cells.size() > expected_) {
      check_->Add(line.number, cells[expected_].column,
                  absl::StrFormat("row has %s%d cells; %s", too_many_cells ? "more than " : "",
                                  std::min(cells.size(), kMaxCellsPerLine), count_rule_));
    }
    for (size_t j = 1; j < expected_; ++j) {
      double speed = kNaN;
      if (j < cells.size() && !check_->Speed(line.number, cells[j], &speed)) speed = kNaN;
      speeds_.push_back(speed);
    }
  }

  const GridHeader& header_;
  const Line& line_;  // the header's
  Checker* check_;
  Table* table_;
  const bool transposed_;
  const Quantity& column_q_;
  const Quantity& row_q_;
  const size_t column_max_, row_max_;
  const size_t value_count_, expected_;
  std::string count_rule_;
  std::vector<double> columns_;
  std::vector<double> rows_;
  std::vector<double> speeds_;  // [row][column]
  size_t too_many_rows_defect_ = 0;
  std::optional<AxisValue> previous_row_;
};

void ReadGrid(const std::vector<Line>& lines, Checker* check, PolarLintReport* report,
              Table* table) {
  report->dialect = "unknown";
  GridHeader header;
  if (!FindGridHeader(lines, check, &header)) return;
  const Line& line = lines[header.h];
  report->dialect = DialectName(line.text, header.transposed);
  GridBody body(header, line, check, table);
  if (!body.ReadAxis()) return;
  for (size_t i = header.h + 1; i < lines.size(); ++i) body.ReadLine(lines[i]);
  body.Finish();
}

bool IsExpeditionHeader(const Line& line) {
  return StartsWithIgnoreCase(TrimLeft(line.text), "!expedition polar");
}

// Speed of one Expedition line at `twa`: linear between its pairs, its first speed below its
// first TWA (the line's beat angle: the polar is no-go below it), its last speed above its last.
double LineSpeedAt(const std::vector<double>& twa, const std::vector<double>& speed, double t) {
  if (t <= twa.front()) return speed.front();
  if (t >= twa.back()) return speed.back();
  const size_t hi = static_cast<size_t>(std::upper_bound(twa.begin(), twa.end(), t) - twa.begin());
  const double w = (t - twa[hi - 1]) / (twa[hi] - twa[hi - 1]);
  return (1 - w) * speed[hi - 1] + w * speed[hi];
}

void ReadExpedition(const std::vector<Line>& lines, size_t header_index, Checker* check,
                    PolarLintReport* report, Table* table, std::vector<double>* line_beats) {
  report->dialect = "expedition";
  struct ExpLine {
    double tws = 0;
    std::vector<double> twa;
    std::vector<double> speed;
    std::vector<Origin> origin;
  };
  std::vector<ExpLine> exp_lines;
  std::optional<AxisValue> previous_tws;
  for (size_t i = header_index + 1; i < lines.size(); ++i) {
    const Line& line = lines[i];
    if (!IsContent(line)) continue;
    bool too_many = false;
    const std::vector<Cell> cells = Tokenize(line.text, DefaultCommaMode(line.text), &too_many);
    if (cells.empty()) continue;
    if (too_many) {
      check->Add(line.number, cells.back().column,
                 absl::StrFormat("the line has more than %d values; an Expedition line holds a "
                                 "TWS and at most %d TWA/speed pairs",
                                 kMaxCellsPerLine, Polar::kMaxTwaRows));
      continue;
    }
    if (exp_lines.size() == static_cast<size_t>(Polar::kMaxTwsColumns)) {
      check->Add(line.number, 1,
                 absl::StrFormat("more than %d TWS lines; at most %d are allowed",
                                 Polar::kMaxTwsColumns, Polar::kMaxTwsColumns));
      break;
    }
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
        parsed.origin.push_back({line.number, cells[k].column});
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

  std::vector<std::pair<double, Origin>> all;
  for (const ExpLine& l : exp_lines) {
    for (size_t k = 0; k < l.twa.size(); ++k) all.push_back({l.twa[k], l.origin[k]});
  }
  std::stable_sort(all.begin(), all.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<double> all_twa;
  for (const auto& [twa, origin] : all) {
    if (all_twa.empty() || twa != all_twa.back()) {
      all_twa.push_back(twa);
      table->twa_origin.push_back(origin);
    }
  }
  if (all_twa.size() > static_cast<size_t>(Polar::kMaxTwaRows)) {
    const double first = all_twa.front();
    all_twa.clear();
    table->twa_origin.clear();
    for (int k = 0;; ++k) {
      const double t = first + kExpeditionGridStepDeg * k;
      if (t > 180) break;
      all_twa.push_back(t);
    }
    if (all_twa.back() < 180) all_twa.push_back(180);
    table->twa_origin.assign(all_twa.size(), {lines[header_index].number, 1});
  }
  table->twa_deg = all_twa;
  for (const ExpLine& l : exp_lines) {
    table->tws_kn.push_back(l.tws);
    line_beats->push_back(l.twa.front());
  }
  table->speed_kn.resize(all_twa.size() * exp_lines.size());
  for (size_t a = 0; a < all_twa.size(); ++a) {
    for (size_t s = 0; s < exp_lines.size(); ++s) {
      table->speed_kn[a * exp_lines.size() + s] =
          LineSpeedAt(exp_lines[s].twa, exp_lines[s].speed, all_twa[a]);
    }
  }
}

// "# wxroute beat 42" and "# wxroute run 150 155 170" lines.
void ReadDirectives(const std::vector<Line>& lines, Checker* check, Table* table) {
  for (const Line& line : lines) {
    const size_t offset = DirectiveOffset(line);
    if (offset == std::string_view::npos) continue;
    // Tokenize the whole line so that columns count from its start; skip up to the key.
    std::vector<Cell> cells = Tokenize(line.text, DefaultCommaMode(line.text));
    size_t k = 0;
    while (k < cells.size() && cells[k].offset < offset) ++k;
    if (k == cells.size()) {
      check->Add(line.number, ColumnCounter(line.text).At(offset),
                 "a \"# wxroute\" line needs a key: \"# wxroute beat ANGLE...\" or \"# wxroute "
                 "run ANGLE...\"");
      continue;
    }
    const Cell key = cells[k];
    const bool beat = EqualsIgnoreCase(key.text, "beat");
    if (!beat && !EqualsIgnoreCase(key.text, "run")) {
      check->Add(line.number, key.column,
                 Cat("unknown \"# wxroute\" key ", Quote(key.text),
                     "; the keys are beat and run, each followed by one angle or one per TWS"));
      continue;
    }
    StatedAngles& stated = beat ? table->beat : table->run;
    const char* what = beat ? "beat" : "run";
    if (stated.line != 0) {
      check->Add(line.number, key.column,
                 Cat(what, " angles are stated twice: by ", stated.source, " on line ", stated.line,
                     " and here; keep one"));
      continue;
    }
    stated.line = line.number;
    stated.source = Cat("the \"# wxroute ", what, "\" line");
    stated.cells.assign(cells.begin() + static_cast<std::ptrdiff_t>(k + 1), cells.end());
    if (stated.cells.empty()) {
      check->Add(line.number, key.end_column,
                 Cat("\"# wxroute ", what, "\" needs one angle, or one per TWS of the table"));
    }
  }
}

// Turns the stated angles into one per TWS column, checking them.
std::vector<double> ResolveAngles(const StatedAngles& stated, const char* what, size_t tws_count,
                                  Checker* check, std::vector<Origin>* origins) {
  std::vector<double> out;
  if (stated.line == 0 || stated.cells.empty()) return out;
  if (stated.cells.size() != 1 && stated.cells.size() != tws_count) {
    check->Add(stated.line, stated.cells.front().column,
               absl::StrFormat("%s gives %d %s angles; give one for all TWS or one for each of "
                               "the %d TWS of the table",
                               stated.source, stated.cells.size(), what, tws_count));
    return {};
  }
  std::vector<double> values;
  for (const Cell& cell : stated.cells) {
    double v;
    if (!check->Angle(stated.line, cell, kAngle, &v)) return {};
    values.push_back(v);
  }
  for (size_t j = 0; j < tws_count; ++j) {
    const Cell& cell = stated.cells[values.size() == 1 ? 0 : j];
    out.push_back(values[values.size() == 1 ? 0 : j]);
    origins->push_back({stated.line, cell.column});
  }
  return out;
}

// The lint's warnings about a sound table: interpolation from a zero row that invents speed,
// and beat angles below the first tabulated angle.
void Warn(const Polar& polar, const Table& table, const std::vector<Origin>& beat_origin,
          Checker* check) {
  const std::vector<double>& twa = polar.twa_deg();
  const std::vector<double>& tws = polar.tws_kn();
  const std::vector<double>& beat = polar.angles().beat_deg;
  for (size_t a = 0; a + 1 < twa.size(); ++a) {
    const double gap = twa[a + 1] - twa[a];
    if (!(gap > kZeroRowGapDeg)) continue;
    std::vector<double> columns;
    for (size_t j = 0; j < tws.size(); ++j) {
      const bool rises = polar.At(a, j) == 0 && polar.At(a + 1, j) > 0;
      const bool stated = !beat.empty() && beat[j] > twa[a];
      if (rises && !stated) columns.push_back(tws[j]);
    }
    if (columns.empty()) continue;
    const Origin& o = table.twa_origin[a];
    const Origin& next = table.twa_origin[a + 1];
    const double probe = twa[a] + 0.75 * gap;
    check->Warn(
        o.line, o.column,
        absl::StrFormat(
            "the speeds rise from 0 kn at TWA %g to the TWA %g row (line %d) at %s; linear "
            "interpolation invents speed between them (at %g deg it gives 75%% of the %g deg "
            "speed) that the table does not state. State the beat angle (a \"beat angle\" row, "
            "or a line \"# wxroute beat ANGLE\") or drop the zero row, and the polar sails "
            "nothing closer to the wind than that angle",
            twa[a], twa[a + 1], next.line,
            columns.size() == tws.size()
                ? std::string("every TWS")
                : Cat("TWS ", absl::StrJoin(columns, ", ",
                                            [](std::string* out, double v) {
                                              absl::StrAppend(out, absl::StrFormat("%g", v));
                                            })),
            probe, twa[a + 1]));
  }
  for (size_t j = 0; j < beat.size(); ++j) {
    if (beat[j] < twa.front()) {
      const Origin& o = beat_origin[j];
      check->Warn(o.line, o.column,
                  absl::StrFormat("the beat angle %g at TWS %g kn is below the first TWA row "
                                  "(%g deg): the table holds no speed there, so the polar sails "
                                  "from %g deg",
                                  beat[j], tws[j], twa.front(), twa.front()));
      break;  // once: the other columns are alike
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
  Checker check(source_name, &report.defects, &report.warnings);
  if (text.starts_with(kByteOrderMark)) text.remove_prefix(kByteOrderMark.size());
  bool too_many_lines = false;
  int too_many_at = 0;
  const std::vector<Line> lines = SplitLines(text, &too_many_lines, &too_many_at);
  if (too_many_lines) {
    report.dialect = "unknown";
    check.Add(too_many_at, 1,
              absl::StrFormat("the file has more than %d lines that are not blank (or more than "
                              "%d lines in all); a polar holds at most %d TWA rows and %d TWS "
                              "columns",
                              kMaxLines, kMaxAllLines, Polar::kMaxTwaRows, Polar::kMaxTwsColumns));
    return report;
  }
  Table table;
  std::vector<double> line_beats;
  size_t first = 0;
  while (first < lines.size() && TrimLeft(lines[first].text).empty()) ++first;
  const bool expedition = first < lines.size() && IsExpeditionHeader(lines[first]);
  if (expedition) {
    ReadExpedition(lines, first, &check, &report, &table, &line_beats);
  } else {
    ReadGrid(lines, &check, &report, &table);
  }
  ReadDirectives(lines, &check, &table);
  if (!report.defects.empty()) return report;

  const size_t ns = table.tws_kn.size();
  PolarAngles angles;
  std::vector<Origin> beat_origin, run_origin;
  angles.beat_deg = ResolveAngles(table.beat, "beat", ns, &check, &beat_origin);
  angles.run_deg = ResolveAngles(table.run, "run", ns, &check, &run_origin);
  if (table.beat.line == 0 &&
      std::any_of(line_beats.begin(), line_beats.end(), [](double b) { return b > 0; })) {
    // Expedition: each line's first TWA is its beat angle.
    angles.beat_deg = line_beats;
  }
  if (!angles.beat_deg.empty() && !angles.run_deg.empty()) {
    for (size_t j = 0; j < ns; ++j) {
      if (!(angles.beat_deg[j] < angles.run_deg[j])) {
        check.Add(run_origin[j].line, run_origin[j].column,
                  absl::StrFormat("at TWS %g kn the run angle %g is not above the beat angle %g",
                                  table.tws_kn[j], angles.run_deg[j], angles.beat_deg[j]));
        break;
      }
    }
  }
  if (!report.defects.empty()) return report;
  StatusOr<Polar> made =
      Polar::Create(PolarName(source_name), std::move(table.twa_deg), std::move(table.tws_kn),
                    std::move(table.speed_kn), std::move(angles));
  if (!made.ok()) {
    // The checks above cover Polar::Create's rules; this keeps the linter honest if they drift.
    check.Add(1, 1, std::string(made.status().message()));
    return report;
  }
  Warn(*made, table, beat_origin, &check);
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
