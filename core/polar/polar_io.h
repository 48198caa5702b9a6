// Reading polar tables from text files, and a linter that reports every defect of such a file.
//
// The format is sniffed from the content, never from the file name:
//
//  1. Grid ("TWA rows, TWS columns"), the common CSV form:
//       [description line]
//       TWA\TWS;6;8;10          <- header: a TWA label, then the TWS values (kn)
//       52;5.31;6.39;7.23       <- one row per TWA (deg): the TWA then one speed (kn) per TWS
//     The header's first cell is a TWA label: "TWA\TWS", "TWA/TWS", "TWA", "twa_deg\tws_kn", any
//     case; that is, it starts with "twa", optionally followed by a unit suffix that does not
//     start with a letter or digit ("_deg", "(deg)"), optionally followed by '\' or '/' and text
//     starting with "tws". The delimiter is sniffed from the header line: ';' if the line has
//     one, else tab, else ',', else runs of spaces/tabs. Every row must use the same delimiter.
//     An optional free-text description line may come before the header (its first word is
//     neither a TWA label nor a number); it is ignored.
//  2. Expedition: the first non-blank line starts with "!Expedition polar" (any case, any text
//     after it); every other line is "TWS twa1 spd1 twa2 spd2 ..." separated by runs of spaces or
//     tabs (or by ';' / ',' if the first data line has one). The lines are resampled onto one
//     grid: the TWS axis is the lines' TWS values (strictly increasing); the TWA axis is the
//     sorted union of all the lines' TWAs if that is at most PolarCurve::kMaxKnots values, else
//     a uniform 5 degree grid from the smallest TWA up to 180 (180 itself is appended when the
//     step does not land on it). On each line the speed is linear between its pairs, 0 below its
//     first TWA (no-go) and holds its last speed above its last TWA. No TWA 0 row is added.
//
// Both: lines starting with '#' or '!' (after optional blanks) are comments, except that a first
// line "!Expedition polar" selects the Expedition format; blank lines and lines holding nothing
// but delimiters are ignored; LF, CRLF and CR line ends, a UTF-8 byte order mark at the start,
// trailing delimiters and trailing blanks are accepted. Numbers are parsed with std::from_chars
// (independent of the locale; '.' is the decimal point; a leading '+' is accepted).
//
// The Polar's name is the stem of `source_name` (the file name without directories and without
// its last extension: "data/polars/boeck-v2.csv" gives "boeck-v2"), or "polar" if that is empty.
// A description line is not used as the name: names must be stable identifiers, and a
// description is free text.
//
// Defects carry the 1-based line and the 1-based column of the offending cell, counted in
// characters (UTF-8 code points; a tab counts as one) after the byte order mark is removed. A row
// with too few cells is reported at the column just after its last cell; a row with too many at
// its first extra cell; a defect of the file as a whole (empty, no data rows) at column 1.
//
// All functions are pure and thread-safe.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/common/status.h"
#include "core/polar/polar.h"

namespace wxroute {

struct PolarDefect {
  std::string file;     // the source name given to the parser (the file path)
  int line = 0;         // 1-based
  int column = 0;       // 1-based, in characters, after a leading byte order mark
  std::string message;  // what is wrong and what is allowed
};

struct PolarLintReport {
  std::vector<PolarDefect> defects;  // in file order, every defect found
  // Doubts about a table that reads (the message starts with "warning: "): interpolation from
  // a zero row that invents speed, a beat angle below the first tabulated angle. They do not
  // stop ParsePolarText.
  std::vector<PolarDefect> warnings;
  // The sniffed dialect: "grid ';'", "grid ','", "grid tab", "grid spaces", "expedition", or
  // "unknown" when no header was found.
  std::string dialect;

  bool ok() const { return defects.empty(); }
};

// "FILE:LINE:COL: message".
std::string FormatPolarDefect(const PolarDefect& defect);

// Parses a polar file's text; `source_name` (normally the file path) names the file in the
// messages and gives the polar its name. On any defect returns InvalidArgument whose message is
// the defects as "FILE:LINE:COL: message" lines, one per line, the first 20 of them followed by
// "... and N more" when there are more.
StatusOr<Polar> ParsePolarText(std::string_view text, std::string_view source_name);

// Reads and parses a polar file. NotFound if `path` does not exist; InvalidArgument (message
// naming the path) if it cannot be read, is a directory, is larger than 16 MiB, or has defects.
StatusOr<Polar> ReadPolarFile(const std::string& path);

// Every defect of a polar file's text (no early stop, except that nothing after a missing header
// can be checked), and the dialect it was read as. The report is empty iff ParsePolarText
// succeeds.
PolarLintReport LintPolarText(std::string_view text, std::string_view source_name);

}  // namespace wxroute
