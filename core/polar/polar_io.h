// Reading polar tables from text files, and a linter that reports every defect of such a file.
// The accepted dialects, the bounds and the beat/run angles are documented in docs/polars.md;
// in short, the format is sniffed from the content, never from the file name:
//
//  1. Grid, TWA rows: [title lines] a header (TWA\TWS, TWA/TWS, TWA, twa_deg\tws_kn, TWA - TWS,
//     an empty corner, or no corner at all) with the TWS values, then one row per TWA.
//  2. Grid, TWS rows: the header label starts with "TWS" (TWS\TWA); the table is transposed.
//  3. Expedition: a first line "!Expedition polar", then "TWS twa1 spd1 twa2 spd2 ..." lines,
//     resampled onto the union of their TWAs (a 5 degree grid beyond Polar::kMaxTwaRows); each
//     line's first TWA is its beat angle.
//
// Cells are separated by ';', ',' and runs of blanks, mixed as a line likes; a ',' between
// digits on a ';' line (or where the cell count needs it) is a decimal comma; cells may carry
// units (52°, 6.5kn, 10 kts). Lines starting with '#' or '!' are comments, except the first
// "!Expedition polar" and the "# wxroute beat|run ANGLE..." lines that state beat and run
// angles (as "Beat angle" / "Run angle" rows of a grid do). At most Polar::kMaxTwaRows TWA rows,
// Polar::kMaxTwsColumns TWS columns, 100000 lines that are not blank (1000000 in all) and 1024
// cells a line.
//
// The Polar's name is the stem of `source_name` (the file name without directories and without
// its last extension: "data/polars/boeck-v2.csv" gives "boeck-v2"), or "polar" if that is empty.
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
  // The sniffed dialect: "grid ';'", "grid ','", "grid tab", "grid spaces" (named by the
  // header line's delimiter; " (TWS rows)" appended for a transposed table), "expedition", or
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
