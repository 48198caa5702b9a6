// The dialect corpus (tests/data/polars/dialects/, described in its README): every file reads
// to the table written out by hand below, with the stated beat and run angles and the number
// of lint warnings; and one test per defect class added with the dialects shows its line:col.
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/polar/polar.h"
#include "core/polar/polar_io.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;

const std::string kDir = std::string(WXROUTE_TEST_DATA_DIR) + "/polars/dialects/";

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Expected {
  std::vector<double> twa, tws, speeds, beat, run;
};

// The table most files hold: TWA 52, 90, 150 by TWS 6, 10, 16.
const std::vector<double> kTwa = {52, 90, 150};
const std::vector<double> kTws = {6, 10, 16};
const std::vector<double> kSpeeds = {5.3, 6.4, 7.1, 6.1, 7.2, 7.9, 4.9, 6.6, 7.8};
const Expected kR = {kTwa, kTws, kSpeeds, {}, {}};
// The same with a TWA 0 row and a TWS 0 column of zeros.
const Expected kR0 = {{0, 52, 90, 150},
                      {0, 6, 10, 16},
                      {0, 0, 0, 0, 0, 5.3, 6.4, 7.1, 0, 6.1, 7.2, 7.9, 0, 4.9, 6.6, 7.8},
                      {},
                      {}};

struct Case {
  const char* file;
  const char* dialect;
  Expected table;
  size_t warnings;
};

Expected With(Expected e, std::vector<double> beat, std::vector<double> run = {}) {
  e.beat = std::move(beat);
  e.run = std::move(run);
  return e;
}

// Expedition lines 6: (44, 4.1) (90, 6.1) (150, 4.9); 10: (41, 5.5) (90, 7.2) (150, 6.6);
// 16: (39, 6.2) (90, 7.9) (150, 7.8), on the union 39, 41, 44, 90, 150; below a line's first
// angle its first speed holds (the beat angle makes it no-go).
const Expected kExpedition = {{39, 41, 44, 90, 150},
                              {6, 10, 16},
                              {4.1, 5.5, 6.2,                                // 39
                               4.1, 5.5, 6.2 + 1.7 * 2 / 51,                 // 41
                               4.1, 5.5 + 1.7 * 3 / 49, 6.2 + 1.7 * 5 / 51,  // 44
                               6.1, 7.2, 7.9,                                // 90
                               4.9, 6.6, 7.8},                               // 150
                              {44, 41, 39},
                              {}};
const Expected kExpeditionZero = {{0, 60, 150}, {6, 10}, {0, 0, 5.0, 6.2, 4.9, 6.6}, {}, {}};

const std::vector<double> kFormulaTws = {0, 10, 20};
double FormulaSpeed(double twa, double tws) { return twa < 30 ? 0.0 : twa * tws / 200.0; }
Expected Formula(std::vector<double> twa, std::vector<double> tws) {
  Expected e{twa, tws, {}, {}, {}};
  for (double a : twa) {
    for (double t : tws) e.speeds.push_back(FormulaSpeed(a, t));
  }
  return e;
}
std::vector<double> Steps(double step, double last) {
  std::vector<double> v;
  for (int k = 0; k * step <= last + 1e-9; ++k) v.push_back(k * step);
  return v;
}

const Case kCases[] = {
    {"opencpn_tab.pol", "grid tab", kR, 0},
    {"opencpn_semicolon.csv", "grid ';'", kR, 0},
    {"opencpn_comma.csv", "grid ','", kR, 0},
    {"qtvlm_zero_row_and_column.csv", "grid ';'", kR0, 1},
    {"qtvlm_zero_row_and_column.pol", "grid tab", kR0, 1},
    {"tab_header_space_rows.pol", "grid tab", kR, 0},
    {"mixed_tabs_and_spaces.txt", "grid tab", kR, 0},
    {"mixed_delimiters_per_line.csv", "grid ';'", kR, 0},
    {"degree_signs.csv", "grid ';'", kR, 0},
    {"degree_sign_spaced.txt", "grid spaces", kR, 0},
    {"masculine_ordinal.csv", "grid ','", kR, 0},
    {"degrees_word.csv", "grid ';'", kR, 0},
    {"units_kn.csv", "grid ';'", kR, 0},
    {"units_kts_spaced.txt", "grid spaces", kR, 0},
    {"units_knots_header.csv", "grid ';'", kR, 0},
    {"trailing_tabs.pol", "grid tab", kR, 0},
    {"trailing_semicolons.csv", "grid ';'", kR, 0},
    {"crlf_bom.csv", "grid ';'", kR, 0},
    {"cr_only.txt", "grid tab", kR, 0},
    {"comments_hash.csv", "grid ';'", kR, 0},
    {"comments_bang.pol", "grid tab", kR, 0},
    {"title_line.csv", "grid ';'", kR, 0},
    {"title_lines_several.txt", "grid tab", kR, 0},
    {"raymarine_dash_header.csv", "grid ','", kR, 0},
    {"empty_corner.csv", "grid ';'", kR, 0},
    {"cornerless_spaces.txt", "grid spaces", kR, 0},
    {"decimal_comma_semicolon.csv", "grid ';'", kR, 0},
    {"decimal_comma_tab.txt", "grid tab", kR, 0},
    {"plus_and_exponents.csv", "grid ';'", kR, 0},
    {"lowercase_label.csv", "grid ';'", kR, 0},
    {"label_with_units.csv", "grid ','", kR, 0},
    {"blank_and_delimiter_only_lines.csv", "grid ';'", kR, 0},
    {"tws_zero_column.csv",
     "grid ';'",
     {kTwa, {0, 6, 10, 16}, {0, 5.3, 6.4, 7.1, 0, 6.1, 7.2, 7.9, 0, 4.9, 6.6, 7.8}, {}, {}},
     0},
    {"transposed_tws_rows.csv", "grid ';' (TWS rows)", kR, 0},
    {"transposed_tws_rows.pol", "grid tab (TWS rows)", kR, 0},
    {"transposed_degree_header.txt", "grid spaces (TWS rows)", kR, 0},
    {"orc_beat_and_gybe_rows.csv", "grid ';'", With(kR, {44.1, 41.2, 39.8}, {142.5, 151.3, 168}),
     1},
    {"orc_beat_and_run_spaces.txt", "grid spaces",
     With(kR, {44.1, 41.2, 39.8}, {142.5, 151.3, 168}), 1},
    {"wxroute_beat_one_angle.csv", "grid ';'", With(kR0, {40, 40, 40, 40}), 0},
    {"wxroute_beat_and_run_per_tws.pol", "grid tab", With(kR, {45, 42, 40}, {150, 160, 170}), 1},
    {"wxroute_beat_transposed.csv", "grid ';' (TWS rows)", With(kR, {45, 42, 40}), 1},
    {"expedition_tab.txt", "expedition", kExpedition, 0},
    {"expedition_spaces_comments.txt", "expedition", kExpedition, 0},
    {"expedition_zero_pair.txt", "expedition", kExpeditionZero, 1},
    {"expedition_wxroute_beat.txt", "expedition", With(kExpeditionZero, {42, 42}), 0},
    {"one_degree_181_rows.csv", "grid ';'", Formula(Steps(1, 180), kFormulaTws), 0},
    {"half_degree_361_rows.pol", "grid tab", Formula(Steps(0.5, 180), kFormulaTws), 0},
    {"vlm_71_tws_columns.csv", "grid ';'", Formula(Steps(30, 180), Steps(1, 70)), 1},
};

class DialectFile : public ::testing::TestWithParam<Case> {};

void ExpectNear(const std::vector<double>& got, const std::vector<double>& want,
                const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], 1e-9) << what << " " << i;
}

TEST_P(DialectFile, ReadsToTheExpectedTable) {
  const Case& c = GetParam();
  const std::string path = kDir + c.file;
  const std::string text = ReadText(path);
  ASSERT_FALSE(text.empty()) << path;
  const StatusOr<Polar> p = ReadPolarFile(path);
  ASSERT_TRUE(p.ok()) << p.status();
  ExpectNear(p->twa_deg(), c.table.twa, "TWA");
  ExpectNear(p->tws_kn(), c.table.tws, "TWS");
  ExpectNear(p->speed_kn(), c.table.speeds, "speeds");
  ExpectNear(p->angles().beat_deg, c.table.beat, "beat");
  ExpectNear(p->angles().run_deg, c.table.run, "run");
  const PolarLintReport r = LintPolarText(text, path);
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.dialect, c.dialect);
  EXPECT_EQ(r.warnings.size(), c.warnings)
      << (r.warnings.empty() ? "" : FormatPolarDefect(r.warnings[0]));
}

INSTANTIATE_TEST_SUITE_P(Corpus, DialectFile, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<Case>& param_info) {
                           std::string name = param_info.param.file;
                           for (char& ch : name) {
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           }
                           return name;
                         });

TEST(DialectCorpus, HasAtLeastFortyFiles) { EXPECT_GE(std::size(kCases), 40u); }

// ---------------------------------------------------------------------------------------------
// The no-go sector.

TEST(NoGoWarning, NamesTheZeroRowAndTheInventedSpeed) {
  const PolarLintReport r =
      LintPolarText("TWA\\TWS;0;6;10\n0;0;0;0\n60;0;4;5\n90;0;5;6\n", "boat.csv");
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_EQ(r.warnings[0].line, 2);
  EXPECT_EQ(r.warnings[0].column, 1);
  EXPECT_EQ(r.warnings[0].message,
            "warning: the speeds rise from 0 kn at TWA 0 to the TWA 60 row (line 3) at TWS 6, "
            "10; linear interpolation invents speed between them (at 45 deg it gives 75% of the "
            "60 deg speed) that the table does not state. State the beat angle (a \"beat "
            "angle\" row, or a line \"# wxroute beat ANGLE\") or drop the zero row, and the "
            "polar sails nothing closer to the wind than that angle");
  EXPECT_EQ(FormatPolarDefect(r.warnings[0]).substr(0, 20), "boat.csv:2:1: warnin");
  // Stating the beat angle settles it, and the polar then sails nothing closer.
  const std::string stated = "# wxroute beat 42\nTWA\\TWS;0;6;10\n0;0;0;0\n60;0;4;5\n90;0;5;6\n";
  EXPECT_TRUE(LintPolarText(stated, "boat.csv").warnings.empty());
  const StatusOr<Polar> p = ParsePolarText(stated, "boat.csv");
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->SpeedKn(41.9, 6), 0.0);
  EXPECT_NEAR(p->SpeedKn(42, 6), 4.0 * 42 / 60, 1e-12);
  // A 1 degree table ramping over 1 degree is not reported.
  EXPECT_TRUE(LintPolarText("TWA;6\n29;0\n30;4\n", "b.csv").warnings.empty());
}

TEST(NoGoWarning, BeatAngleBelowTheFirstRow) {
  const PolarLintReport r =
      LintPolarText("TWA\\TWS;6;10\nbeat angle;44;41\n52;5;6\n90;6;7\n", "orc.csv");
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_EQ(r.warnings[0].line, 2);
  EXPECT_EQ(r.warnings[0].column, 12);
  EXPECT_THAT(r.warnings[0].message,
              HasSubstr("the beat angle 44 at TWS 6 kn is below the first TWA row (52 deg)"));
}

// ---------------------------------------------------------------------------------------------
// Defect classes of the dialects: each at its line:col.

struct DefectCase {
  const char* label;
  std::string text;
  int line;
  int column;
  const char* message_part;
};

class DialectDefect : public ::testing::TestWithParam<DefectCase> {};

TEST_P(DialectDefect, IsReportedAtItsCell) {
  const DefectCase& c = GetParam();
  const PolarLintReport r = LintPolarText(c.text, "boat.csv");
  ASSERT_FALSE(r.defects.empty());
  EXPECT_EQ(r.defects[0].line, c.line) << r.defects[0].message;
  EXPECT_EQ(r.defects[0].column, c.column) << r.defects[0].message;
  EXPECT_THAT(r.defects[0].message, HasSubstr(c.message_part));
  EXPECT_FALSE(ParsePolarText(c.text, "boat.csv").ok());
}

std::string ManyColumns(int n) {
  std::string text = "TWA";
  for (int i = 0; i < n; ++i) absl::StrAppend(&text, ";", i);
  absl::StrAppend(&text, "\n90");
  for (int i = 0; i < n; ++i) absl::StrAppend(&text, ";1");
  return text + "\n";
}

INSTANTIATE_TEST_SUITE_P(
    Defects, DialectDefect,
    ::testing::Values(
        DefectCase{"wrong_speed_unit", "TWA;6;8\n40;1kn;2 km/h\n", 2, 8,
                   "boat speed \"2 km/h\" has the unit \"km/h\"; boat speeds must be in knots"},
        DefectCase{"wrong_tws_unit", "TWA;6m/s;8\n40;1;2\n", 1, 5,
                   "TWS \"6m/s\" has the unit \"m/s\"; TWS must be in knots"},
        DefectCase{"wrong_twa_unit", "TWA;6\n40kts;1\n", 2, 1,
                   "TWA \"40kts\" has the unit \"kts\""},
        DefectCase{"beat_row_count", "TWA;6;8\nbeat angle;40\n52;1;2\n", 2, 14,
                   "\"beat angle\" row has 1 angles; expected one for each of the 2 TWS"},
        DefectCase{"beat_row_out_of_range", "TWA;6;8\nbeat;40;200\n52;1;2\n", 2, 9,
                   "angle \"200\" is outside 0-180"},
        DefectCase{"second_beat_row", "TWA;6\nbeat;40\nbeat angle;41\n52;1\n", 3, 1,
                   "a second beat angle row; the first is on line 2"},
        DefectCase{"unknown_row_label", "TWA;6\nreach angle;80\n52;1\n", 2, 1,
                   "row label \"reach angle\" is not known"},
        DefectCase{"beat_row_in_tws_rows", "TWS\\TWA;52;90\nbeat;40;41\n6;1;2\n", 2, 1,
                   "is read in tables with TWA rows only"},
        DefectCase{"directive_unknown_key", "# wxroute reach 80\nTWA;6\n52;1\n", 1, 11,
                   "unknown \"# wxroute\" key \"reach\"; the keys are beat and run"},
        DefectCase{"directive_no_key", "# wxroute\nTWA;6\n52;1\n", 1, 10,
                   "a \"# wxroute\" line needs a key"},
        DefectCase{"directive_count", "# wxroute beat 40 41\nTWA;6;8;10\n52;1;2;3\n", 1, 16,
                   "gives 2 beat angles; give one for all TWS or one for each of the 3 TWS"},
        DefectCase{"directive_twice", "TWA;6\nbeat;40\n52;1\n# wxroute beat 41\n", 4, 11,
                   "beat angles are stated twice: by the \"beat\" row on line 2 and here"},
        DefectCase{"directive_not_a_number", "# wxroute beat close\nTWA;6\n52;1\n", 1, 16,
                   "angle \"close\" is not a number"},
        DefectCase{"run_not_above_beat", "# wxroute beat 45\n# wxroute run 40\nTWA;6\n52;1\n", 2,
                   15, "at TWS 6 kn the run angle 40 is not above the beat angle 45"},
        DefectCase{"too_many_tws_columns", ManyColumns(129), 1, 5 + 2 * 10 + 3 * 90 + 4 * 28,
                   "the header has 129 TWS values; at most 128 are allowed"},
        DefectCase{"tws_rows_too_many",
                   "TWS\\TWA;90\n" +
                       [] {
                         std::string rows;
                         for (int i = 0; i < 130; ++i) absl::StrAppend(&rows, i, ";1\n");
                         return rows;
                       }(),
                   130, 1, "the table has 130 TWS rows; at most 128 are allowed (this is row 129)"},
        DefectCase{"transposed_bad_twa", "TWS\\TWA;52;190\n6;1;2\n", 1, 12,
                   "TWA \"190\" is outside 0-180"},
        DefectCase{"decimal_comma_ambiguous", "TWA;6;8\n40;1,5,2\n", 2, 9, "row has"}),
    [](const ::testing::TestParamInfo<DefectCase>& param_info) { return param_info.param.label; });

TEST(DialectLimits, TooManyLinesIsRefusedWithTheBound) {
  // 100 000 lines with something on them are allowed; the next one is refused, where it is.
  std::string text = "TWA;6\n\n";
  for (int i = 0; i < 100000; ++i) text += "# a comment\n";
  const PolarLintReport r = LintPolarText(text, "long.csv");
  ASSERT_EQ(r.defects.size(), 1u);
  EXPECT_EQ(r.defects[0].line, 100002);
  EXPECT_THAT(r.defects[0].message, HasSubstr("more than 100000 lines that are not blank"));
  // Blank lines count only towards the bound of 1 000 000 lines in all.
  const std::string blank = "TWA;6\n52;1\n" + std::string(200000, '\n');
  EXPECT_TRUE(LintPolarText(blank, "blank.csv").defects.empty());
  const std::string too_blank = "TWA;6\n52;1\n" + std::string(1000000, '\n');
  const PolarLintReport rb = LintPolarText(too_blank, "blank.csv");
  ASSERT_EQ(rb.defects.size(), 1u);
  EXPECT_EQ(rb.defects[0].line, 1000001);
}

TEST(DialectLimits, AVeryLongLineIsBounded) {
  std::string text = "TWA";
  for (int i = 0; i < 5000; ++i) absl::StrAppend(&text, ";", i);
  const PolarLintReport r = LintPolarText(text + "\n90;1\n", "wide.csv");
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.defects[0].message, HasSubstr("the header has more than 1024 TWS values"));
}

}  // namespace
}  // namespace wxroute
