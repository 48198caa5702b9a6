// Polar file readers and linter. Expected numbers are read by eye from the files (or the inline
// texts) and interpolated by hand; they are never computed by the code under test.
#include "core/polar/polar_io.h"

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace wxroute {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::StartsWith;

const std::string kTestPolars = std::string(WXROUTE_TEST_DATA_DIR) + "/polars/";
constexpr double kTol = 1e-9;

Polar ParseOk(std::string_view text, std::string_view name = "inline.csv") {
  StatusOr<Polar> p = ParsePolarText(text, name);
  EXPECT_TRUE(p.ok()) << p.status();
  if (!p.ok()) return *Polar::Create("dummy", {0}, {0}, {0});
  return *std::move(p);
}

Polar ReadOk(const std::string& path) {
  StatusOr<Polar> p = ReadPolarFile(path);
  EXPECT_TRUE(p.ok()) << p.status();
  if (!p.ok()) return *Polar::Create("dummy", {0}, {0}, {0});
  return *std::move(p);
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// A defect as "LINE:COL" for compact comparisons.
std::vector<std::string> Positions(const PolarLintReport& r) {
  std::vector<std::string> out;
  for (const PolarDefect& d : r.defects) out.push_back(absl::StrCat(d.line, ":", d.column));
  return out;
}

// ---------------------------------------------------------------------------------------------
// Reference polars.

TEST(ReferencePolars, BoeckV2Annotated) {
  const std::string path = kTestPolars + "boeck_v2_annotated.csv";
  const Polar p = ReadOk(path);
  EXPECT_EQ(p.name(), "boeck_v2_annotated");
  EXPECT_THAT(p.twa_deg(), ElementsAre(0, 60, 75, 90, 110, 120, 150, 170));
  EXPECT_THAT(p.tws_kn(),
              ElementsAre(0.0, 5.832037, 7.77605, 9.720062, 11.66407, 13.60809, 15.5521, 17.49611));
  EXPECT_EQ(p.At(0, 5), 0.0);
  EXPECT_EQ(p.At(1, 1), 2.527216);  // TWA 60, TWS 5.832037
  EXPECT_EQ(p.At(2, 3), 4.860031);  // TWA 75, TWS 9.720062
  EXPECT_EQ(p.At(7, 7), 6.998445);  // TWA 170, TWS 17.49611
  EXPECT_EQ(p.At(4, 6), 9.720062);  // TWA 110, TWS 15.5521
  // Midway between TWA 75/90 and TWS 7.77605/9.720062: (3.888025 + 4.860031 + 4.860031 +
  // 5.832037) / 4.
  EXPECT_NEAR(p.SpeedKn(82.5, (7.77605 + 9.720062) / 2), 4.860031, kTol);
  // TWA 100 between 90 and 110 at TWS 9.720062: (5.832037 + 6.22084) / 2.
  EXPECT_NEAR(p.SpeedKn(100, 9.720062), 6.0264385, kTol);
  EXPECT_EQ(LintPolarText(ReadText(path), path).dialect, "grid ','");
}

TEST(ReferencePolars, TongiakiVppAnnotated) {
  const Polar p = ReadOk(kTestPolars + "tongiaki_vpp_annotated.csv");
  EXPECT_EQ(p.name(), "tongiaki_vpp_annotated");
  EXPECT_THAT(p.twa_deg(), ElementsAre(0, 60, 70, 80, 90, 100, 110, 120));
  EXPECT_THAT(p.tws_kn(), ElementsAre(0, 4, 5, 6, 7, 8, 9, 10, 12, 14, 16, 20));
  EXPECT_EQ(p.At(4, 7), 5.98);   // TWA 90, TWS 10
  EXPECT_EQ(p.At(7, 11), 9.65);  // TWA 120, TWS 20
  EXPECT_EQ(p.At(1, 1), 1.72);   // TWA 60, TWS 4
  EXPECT_EQ(p.At(3, 11), 11.1);  // TWA 80, TWS 20
  // TWA 65 (60..70), TWS 13 (12..14): (5.49 + 6.27 + 6.45 + 7.32) / 4.
  EXPECT_NEAR(p.SpeedKn(65, 13), 6.3825, kTol);
}

TEST(ReferencePolars, First40Orgi) {
  const std::string path = kTestPolars + "first40_orgi.csv";
  const Polar p = ReadOk(path);
  EXPECT_EQ(p.name(), "first40_orgi");
  EXPECT_THAT(p.twa_deg(), ElementsAre(52, 60, 75, 90, 110, 120, 135, 150));
  EXPECT_THAT(p.tws_kn(), ElementsAre(6, 8, 10, 12, 14, 16, 20));
  EXPECT_EQ(p.At(0, 0), 5.31);
  EXPECT_EQ(p.At(3, 2), 7.91);   // TWA 90, TWS 10
  EXPECT_EQ(p.At(7, 6), 9.39);   // TWA 150, TWS 20
  EXPECT_EQ(p.At(5, 6), 10.06);  // TWA 120, TWS 20
  // TWA 127.5 (120..135), TWS 15 (14..16): (8.9 + 9.42 + 8.5 + 9.02) / 4.
  EXPECT_NEAR(p.SpeedKn(127.5, 15), 8.96, kTol);
  EXPECT_EQ(LintPolarText(ReadText(path), path).dialect, "grid ';'");
}

TEST(ReferencePolars, First40Farr) {
  const Polar p = ReadOk(kTestPolars + "first_40_farr.csv");
  EXPECT_EQ(p.name(), "first_40_farr");
  EXPECT_THAT(p.twa_deg(), ElementsAre(30, 36, 42, 50, 70, 90, 120, 130, 150, 160, 180));
  EXPECT_THAT(p.tws_kn(), ElementsAre(4, 6, 8, 10, 12, 14, 16, 20, 25, 30, 35));
  EXPECT_EQ(p.At(0, 0), 2.16);
  EXPECT_EQ(p.At(10, 10), 12.87);  // TWA 180, TWS 35
  EXPECT_EQ(p.At(5, 7), 9.60);     // TWA 90, TWS 20
  EXPECT_EQ(p.At(8, 10), 17.13);   // TWA 150, TWS 35
  // TWA 140 (130..150), TWS 22.5 (20..25): (10.48 + 11.62 + 9.63 + 11.30) / 4.
  EXPECT_NEAR(p.SpeedKn(140, 22.5), 10.7575, kTol);
  // TWA 135 = 1/4 of 130..150, TWS 21 = 1/5 of 20..25:
  // row 130: 10.48 + 0.2 * 1.14 = 10.708; row 150: 9.63 + 0.2 * 1.67 = 9.964;
  // 10.708 + 0.25 * (9.964 - 10.708) = 10.522.
  EXPECT_NEAR(p.SpeedKn(135, 21), 10.522, kTol);
}

TEST(ReferencePolars, ShippedBoeckV2) {
  const Polar p = ReadOk(std::string(WXROUTE_DATA_DIR) + "/polars/boeck-v2.csv");
  EXPECT_EQ(p.name(), "boeck-v2");
  EXPECT_EQ(p.twa_deg().size(), 8u);
  EXPECT_EQ(p.tws_kn().size(), 8u);
  EXPECT_EQ(p.At(3, 7), 10.10886);  // TWA 90, TWS 17.49611
}

TEST(ReferencePolars, ReferenceFilesLintClean) {
  for (const char* name : {"boeck_v2_annotated.csv", "tongiaki_vpp_annotated.csv",
                           "first40_orgi.csv", "first_40_farr.csv", "expedition_small.csv"}) {
    const StatusOr<Polar> p = ReadPolarFile(kTestPolars + name);
    EXPECT_TRUE(p.ok()) << name << ": " << p.status();
  }
}

// ---------------------------------------------------------------------------------------------
// Grid dialects.

// The same 2 x 2 table in every dialect: TWA 40, 90; TWS 6, 10.
void ExpectSmallTable(const Polar& p) {
  EXPECT_THAT(p.twa_deg(), ElementsAre(40, 90));
  EXPECT_THAT(p.tws_kn(), ElementsAre(6, 10));
  EXPECT_THAT(p.speed_kn(), ElementsAre(4, 5, 6, 7.5));
}

struct DialectCase {
  const char* label;
  const char* text;
  const char* dialect;
};

class GridDialect : public ::testing::TestWithParam<DialectCase> {};

TEST_P(GridDialect, ReadsTheSmallTable) {
  const DialectCase& c = GetParam();
  ExpectSmallTable(ParseOk(c.text));
  const PolarLintReport r = LintPolarText(c.text, "inline.csv");
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.dialect, c.dialect);
}

INSTANTIATE_TEST_SUITE_P(
    Delimiters, GridDialect,
    ::testing::Values(
        DialectCase{"semicolon", "TWA\\TWS;6;10\n40;4;5\n90;6;7.5\n", "grid ';'"},
        DialectCase{"tab", "TWA\\TWS\t6\t10\n40\t4\t5\n90\t6\t7.5\n", "grid tab"},
        DialectCase{"comma", "TWA\\TWS,6,10\n40,4,5\n90,6,7.5\n", "grid ','"},
        DialectCase{"spaces", "TWA\\TWS   6   10\n  40  4  5\n90 6    7.5\n", "grid spaces"},
        DialectCase{"spaces_and_tabs", "TWA 6 10\n40\t 4 \t5\n90  6  7.5\n", "grid spaces"},
        DialectCase{"blanks_around_cells", "TWA ; 6 ; 10\n 40 ;4; 5\n90;  6 ;7.5\n", "grid ';'"},
        DialectCase{"crlf", "TWA\\TWS;6;10\r\n40;4;5\r\n90;6;7.5\r\n", "grid ';'"},
        DialectCase{"cr_only", "TWA\\TWS;6;10\r40;4;5\r90;6;7.5", "grid ';'"},
        DialectCase{"no_final_newline", "TWA\\TWS;6;10\n40;4;5\n90;6;7.5", "grid ';'"},
        DialectCase{"bom", "\xEF\xBB\xBFTWA\\TWS;6;10\n40;4;5\n90;6;7.5\n", "grid ';'"},
        DialectCase{"bom_crlf_tab", "\xEF\xBB\xBFTWA\t6\t10\r\n40\t4\t5\r\n90\t6\t7.5\r\n",
                    "grid tab"},
        DialectCase{"trailing_delimiters", "TWA;6;10;\n40;4;5;  \n90;6;7.5;;\t\n", "grid ';'"},
        DialectCase{"trailing_comma_crlf", "TWA,6,10,\r\n40,4,5,\r\n90,6,7.5,\r\n", "grid ','"},
        DialectCase{"blank_and_delimiter_only_lines",
                    "\n\nTWA;6;10\n\n40;4;5\n;;;\n   \n90;6;7.5\n\n", "grid ';'"},
        DialectCase{"comments_everywhere",
                    "# made by hand\n! also a comment\nTWA;6;10\n# row 40\n40;4;5\n  ! indented\n"
                    "90;6;7.5\n# end\n",
                    "grid ';'"},
        DialectCase{"description_line",
                    "First 40 test polar, by hand\nTWA/TWS;6;10\n40;4;5\n90;6;7.5\n", "grid ';'"},
        DialectCase{"comment_then_description",
                    "# comment\nMy boat\n# another\nTWA/TWS;6;10\n40;4;5\n90;6;7.5\n", "grid ';'"},
        DialectCase{"plus_signs_and_exponents", "TWA;+6;1e1\n4.0e1;4;5.0\n90;+6;0.75E1\n",
                    "grid ';'"}),
    [](const ::testing::TestParamInfo<DialectCase>& param_info) { return param_info.param.label; });

class HeaderSpelling : public ::testing::TestWithParam<const char*> {};

TEST_P(HeaderSpelling, IsAccepted) {
  const std::string text = absl::StrCat(GetParam(), ";6;10\n40;4;5\n90;6;7.5\n");
  ExpectSmallTable(ParseOk(text));
}

INSTANTIATE_TEST_SUITE_P(Spellings, HeaderSpelling,
                         ::testing::Values("TWA\\TWS", "TWA/TWS", "twa/tws", "twa\\tws", "TWA",
                                           "twa", "Twa/Tws", "twa_deg\\tws_kn", "TWA_DEG/TWS_KN",
                                           "twa(deg)/tws(kn)", "TWA [deg] / TWS [kn]",
                                           "TWA\xC2\xB0"));

TEST(GridDialect, NameIsTheFileStem) {
  const std::string text = "A description that is not the name\nTWA;6\n40;4\n";
  EXPECT_EQ(ParseOk(text, "/some/dir/my.boat.csv").name(), "my.boat");
  EXPECT_EQ(ParseOk(text, "C:\\polars\\canoe.txt").name(), "canoe");
  EXPECT_EQ(ParseOk(text, "noext").name(), "noext");
  EXPECT_EQ(ParseOk(text, ".hidden").name(), ".hidden");
  EXPECT_EQ(ParseOk(text, "").name(), "polar");
}

TEST(GridDialect, SingleRowAndSingleColumn) {
  const Polar p = ParseOk("TWA;8\n90;5\n");
  EXPECT_THAT(p.twa_deg(), ElementsAre(90));
  EXPECT_THAT(p.tws_kn(), ElementsAre(8));
  EXPECT_EQ(p.At(0, 0), 5);
}

TEST(GridDialect, SixtyFourRowsAreAllowed) {
  std::string text = "TWA;10\n";
  for (int i = 0; i < 64; ++i) absl::StrAppend(&text, i, ";", i, "\n");
  const Polar p = ParseOk(text);
  EXPECT_EQ(p.twa_deg().size(), 64u);
  EXPECT_EQ(p.At(63, 0), 63);
}

// ---------------------------------------------------------------------------------------------
// Expedition.

TEST(Expedition, ResamplesOntoTheUnionOfAngles) {
  // TWS 6: (40, 4.0) (90, 5.0) (150, 4.5); TWS 12: (30, 5.0) (90, 7.0) (150, 8.0).
  const char* text =
      "!Expedition polar\n"
      "6\t40\t4.0\t90\t5.0\t150\t4.5\n"
      "12\t30\t5.0\t90\t7.0\t150\t8.0\n";
  const Polar p = ParseOk(text);
  EXPECT_THAT(p.tws_kn(), ElementsAre(6, 12));
  EXPECT_THAT(p.twa_deg(), ElementsAre(30, 40, 90, 150));
  // TWA 30 is below the TWS 6 line's first angle 40, its beat angle: the line's first speed
  // holds there in the table, and the beat angle makes it no-go.
  EXPECT_EQ(p.At(0, 0), 4.0);
  EXPECT_THAT(p.angles().beat_deg, ElementsAre(40, 30));
  EXPECT_EQ(p.SpeedKn(35, 6), 0.0);
  EXPECT_EQ(p.SpeedKn(40, 6), 4.0);
  EXPECT_EQ(p.At(0, 1), 5.0);
  EXPECT_EQ(p.At(1, 0), 4.0);
  EXPECT_NEAR(p.At(1, 1), 5.0 + 2.0 / 6.0, 1e-12);  // 40 is 1/6 of 30..90 on 5.0..7.0
  EXPECT_EQ(p.At(2, 0), 5.0);
  EXPECT_EQ(p.At(2, 1), 7.0);
  EXPECT_EQ(p.At(3, 0), 4.5);
  EXPECT_EQ(p.At(3, 1), 8.0);
  EXPECT_EQ(LintPolarText(text, "x").dialect, "expedition");
}

TEST(Expedition, HoldsTheLastSpeedAboveALinesLastAngle) {
  const Polar p = ParseOk(
      "!expedition polar\n"
      "5 45 3.0 120 4.0\n"
      "10 45 5.0 90 6.0 170 5.5\n");
  EXPECT_THAT(p.twa_deg(), ElementsAre(45, 90, 120, 170));
  EXPECT_NEAR(p.At(1, 0), 3.6, 1e-12);     // 90 on 45..120 is 45/75 = 0.6 of 3.0..4.0
  EXPECT_EQ(p.At(3, 0), 4.0);              // 170 above the TWS 5 line's last angle 120: holds 4.0
  EXPECT_NEAR(p.At(2, 1), 5.8125, 1e-12);  // 120 on 90..170: 6.0 - 0.5 * 30/80
}

TEST(Expedition, HeaderCaseTrailingTextDelimitersCrlfBomComments) {
  const char* texts[] = {
      "!EXPEDITION POLAR - exported 2024\n6;40;4;90;5\n12;40;6;90;7.5\n",
      "\xEF\xBB\xBF!Expedition polar\r\n6,40,4,90,5\r\n# note\r\n\r\n12,40,6,90,7.5\r\n",
      "\n  !Expedition Polar\n! comment\n6   40  4\t90 5   \n12\t40\t6\t90\t7.5\t\n",
  };
  for (const char* text : texts) {
    const Polar p = ParseOk(text);
    EXPECT_THAT(p.twa_deg(), ElementsAre(40, 90)) << text;
    EXPECT_THAT(p.tws_kn(), ElementsAre(6, 12)) << text;
    EXPECT_THAT(p.speed_kn(), ElementsAre(4, 6, 5, 7.5)) << text;
  }
}

TEST(Expedition, ManyAnglesGoOntoAFiveDegreeGrid) {
  // One line with 351 angles 30, 30.2, ..., 100 and speed = TWA / 10 (linear, so resampling is
  // exact); a second line with 71 angles 30.1, 31.1, ..., 100.1 so that the union has 422, more
  // than the 361 a table may hold.
  std::string text = "!Expedition polar\n8";
  for (int k = 0; k <= 350; ++k) {
    absl::StrAppend(&text, absl::StrFormat(" %.1f %.2f", 30 + 0.2 * k, (30 + 0.2 * k) / 10));
  }
  absl::StrAppend(&text, "\n16");
  for (int t = 30; t <= 100; ++t) absl::StrAppend(&text, " ", t + 0.1, " ", 2.0);
  absl::StrAppend(&text, "\n");
  const Polar p = ParseOk(text);
  // 30, 35, ..., 180: 31 angles (180 lies on the 5 degree step).
  ASSERT_EQ(p.twa_deg().size(), 31u);
  EXPECT_EQ(p.twa_deg()[0], 30);
  EXPECT_EQ(p.twa_deg()[1], 35);
  EXPECT_EQ(p.twa_deg()[30], 180);
  EXPECT_NEAR(p.At(1, 0), 3.5, 1e-12);    // TWA 35 at TWS 8
  EXPECT_NEAR(p.At(14, 0), 10.0, 1e-12);  // TWA 100, the line's last angle
  EXPECT_NEAR(p.At(30, 0), 10.0, 1e-12);  // TWA 180 holds the last speed
  EXPECT_EQ(p.At(0, 1), 2.0);             // TWA 30 is below 30.1, the TWS 16 line's beat angle
  EXPECT_EQ(p.SpeedKn(30, 16), 0.0);
  EXPECT_EQ(p.At(1, 1), 2.0);
}

TEST(Expedition, FiveDegreeGridEndsAt180) {
  // 321 + 65 angles from 32 to 96.1: the grid is 32, 37, ..., 177 and then 180.
  std::string text = "!Expedition polar\n10";
  for (int k = 0; k <= 320; ++k) absl::StrAppend(&text, absl::StrFormat(" %.1f 5", 32 + 0.2 * k));
  absl::StrAppend(&text, "\n12");
  for (int t = 32; t <= 96; ++t) absl::StrAppend(&text, " ", t + 0.1, " 6");
  const Polar p = ParseOk(text);
  ASSERT_EQ(p.twa_deg().size(), 31u);
  EXPECT_EQ(p.twa_deg()[29], 177);
  EXPECT_EQ(p.twa_deg()[30], 180);
}

TEST(Expedition, SniffedFromContentNotExtension) {
  const Polar p = ReadOk(kTestPolars + "expedition_small.csv");
  EXPECT_EQ(p.name(), "expedition_small");
  EXPECT_THAT(p.twa_deg(), ElementsAre(30, 40, 90, 150));
  EXPECT_THAT(p.tws_kn(), ElementsAre(6, 12));
  EXPECT_EQ(p.At(3, 0), 4.5);
}

TEST(Expedition, OnlyTheFirstLineSelectsIt) {
  // "!Expedition polar" further down is an ordinary comment.
  ExpectSmallTable(ParseOk("TWA;6;10\n!Expedition polar\n40;4;5\n90;6;7.5\n"));
}

// ---------------------------------------------------------------------------------------------
// Lint: every defect with its line and column.

struct LintCase {
  const char* label;
  const char* text;
  int line;
  int column;
  const char* message_part;
};

class LintDefect : public ::testing::TestWithParam<LintCase> {};

TEST_P(LintDefect, IsReportedAtItsCell) {
  const LintCase& c = GetParam();
  const PolarLintReport r = LintPolarText(c.text, "boat.csv");
  ASSERT_EQ(r.defects.size(), 1u) << ::testing::PrintToString(Positions(r)) << "\n"
                                  << (r.defects.empty() ? "" : r.defects[0].message);
  EXPECT_EQ(r.defects[0].file, "boat.csv");
  EXPECT_EQ(r.defects[0].line, c.line);
  EXPECT_EQ(r.defects[0].column, c.column);
  EXPECT_THAT(r.defects[0].message, HasSubstr(c.message_part));
  const StatusOr<Polar> p = ParsePolarText(c.text, "boat.csv");
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(p.status().message(), FormatPolarDefect(r.defects[0]));
}

INSTANTIATE_TEST_SUITE_P(
    Defects, LintDefect,
    ::testing::Values(
        LintCase{"twa_not_increasing", "TWA;6\n40;1\n90;2\n90;3\n", 4, 1,
                 "TWA \"90\" is not greater than the previous TWA \"90\" (line 3); the TWA axis "
                 "must be strictly increasing"},
        LintCase{"twa_decreasing", "TWA;6\n40;1\n\n# c\n30;2\n", 5, 1,
                 "previous TWA \"40\" (line 2)"},
        LintCase{"tws_not_increasing", "TWA;6;10;8\n40;1;2;3\n", 1, 10,
                 "TWS \"8\" is not greater than the previous TWS \"10\" (column 7); the TWS "
                 "axis must be strictly increasing"},
        LintCase{"too_few_cells", "TWA;6;8;10\n40;1;2;3\n60;1;2\n", 3, 7,
                 "row has 3 cells; expected 4: the TWA then one speed for each of the 3 TWS "
                 "values of the header (line 1)"},
        LintCase{"too_many_cells", "TWA;6;8\n40;1;2\n60;1;2;3;4\n", 3, 8,
                 "row has 5 cells; expected 3"},
        LintCase{"too_few_spaces", "TWA 6 8 10\n40   1  2\n", 2, 10, "row has 3 cells"},
        LintCase{"non_numeric_speed", "TWA;6;8\n40;1;fast\n", 2, 6,
                 "boat speed \"fast\" is not a number; speeds must be finite numbers >= 0 kn"},
        LintCase{"speed_in_metres_per_second", "TWA;6;8\n40;1;2.5 m/s\n", 2, 6,
                 "boat speed \"2.5 m/s\" has the unit \"m/s\"; boat speeds must be in knots"},
        LintCase{"twa_in_knots", "TWA;6;8\n40kn;1;2\n", 2, 1,
                 "TWA \"40kn\" has the unit \"kn\"; TWA must be in degrees"},
        LintCase{"empty_speed", "TWA;6;8\n40;;2\n", 2, 4, "empty boat speed cell"},
        LintCase{"non_numeric_twa", "TWA;6\nforty;1\n", 2, 1, "TWA \"forty\" is not a number"},
        LintCase{"non_numeric_tws", "TWA;6;ten\n40;1;2\n", 1, 7, "TWS \"ten\" is not a number"},
        LintCase{"negative_speed", "TWA;6;8\n40;1;-1.2\n", 2, 6,
                 "boat speed \"-1.2\" is negative; speeds must be >= 0 kn"},
        LintCase{"nan_speed", "TWA;6;8\n40;NaN;1\n", 2, 4,
                 "boat speed \"NaN\" is not a finite number"},
        LintCase{"inf_speed", "TWA;6;8\n40;1;inf\n", 2, 6, "boat speed \"inf\" is not a finite"},
        LintCase{"huge_speed", "TWA;6;8\n40;1;1e999\n", 2, 6, "boat speed \"1e999\" is out of "},
        LintCase{"nan_twa", "TWA;6\nnan;1\n", 2, 1, "TWA \"nan\" is not a finite number"},
        LintCase{"inf_tws", "TWA;6;infinity\n40;1;2\n", 1, 7, "TWS \"infinity\" is not a finite"},
        LintCase{"twa_above_180", "TWA;6\n40;1\n180.5;2\n", 3, 1,
                 "TWA \"180.5\" is outside 0-180; TWA must be within 0-180 deg"},
        LintCase{"twa_negative", "TWA;6\n-10;1\n", 2, 1, "TWA \"-10\" is outside 0-180"},
        LintCase{"tws_negative", "TWA;-2;6\n40;1;2\n", 1, 5,
                 "TWS \"-2\" is negative; TWS must be >= 0 kn"},
        LintCase{"double_sign", "TWA;6\n40;+-1\n", 2, 4, "boat speed \"+-1\" is not a number"},
        LintCase{"no_header_number", "40;1;2\n60;2;3\n", 1, 1,
                 "no header found: the line starts with the number \"40\""},
        LintCase{"no_header_empty", "", 1, 1, "no header found: the file is empty"},
        LintCase{"no_header_comments_only", "# a\n! b\n\n", 1, 1, "holds only comments"},
        LintCase{"no_header_after_description", "My boat\n40;1;2\n", 2, 1,
                 "no header found: found \"40\" after the title line(s) starting on line 1"},
        LintCase{"description_only", "My boat\n", 1, 1,
                 "no header found after the title line(s) starting on line 1"},
        LintCase{"label_with_letters_is_not_a_header", "TWAX;6\n40;1\n", 2, 1,
                 "no header found: found \"40\""},
        LintCase{"header_without_tws", "TWA\n40\n", 1, 4, "header has no TWS columns"},
        LintCase{"no_data_rows", "TWA;6;8\n# nothing\n", 1, 1, "no data rows after the header"},
        LintCase{"column_counts_characters_after_bom", "\xEF\xBB\xBFTWA\xC2\xB0;6;x\n40;1;2\n", 1,
                 8, "TWS \"x\" is not a number"},
        LintCase{"column_with_tabs", "TWA\t6\t8\n40\t1\t-3\n", 2, 6, "\"-3\" is negative"},
        LintCase{"crlf_positions", "TWA;6\r\n40;1\r\n50;-1\r\n", 3, 4, "\"-1\" is negative"},
        LintCase{"expedition_odd_fields", "!Expedition polar\n6 40 4 90\n", 2, 8,
                 "odd number of values after the TWS (3); an Expedition line is TWS then "
                 "TWA/speed pairs"},
        LintCase{"expedition_no_pairs", "!Expedition polar\n6 40 4\n10\n", 3, 3,
                 "no TWA/speed pairs after the TWS"},
        LintCase{"expedition_tws_not_increasing", "!Expedition polar\n8 40 4\n6 40 3\n", 3, 1,
                 "TWS \"6\" is not greater than the previous TWS \"8\" (line 2)"},
        LintCase{"expedition_twa_not_increasing", "!Expedition polar\n8 40 4 30 5\n", 2, 8,
                 "TWA \"30\" is not greater than the previous TWA \"40\" (on this line)"},
        LintCase{"expedition_twa_range", "!Expedition polar\n8 40 4 190 5\n", 2, 8,
                 "TWA \"190\" is outside 0-180"},
        LintCase{"expedition_negative_speed", "!Expedition polar\n8\t40\t-4\n", 2, 6,
                 "boat speed \"-4\" is negative"},
        LintCase{"expedition_negative_tws", "!Expedition polar\n-8 40 4\n", 2, 1,
                 "TWS \"-8\" is negative"},
        LintCase{"expedition_nan", "!Expedition polar\n8 40 nan\n", 2, 6,
                 "boat speed \"nan\" is not a finite number"},
        LintCase{"expedition_non_numeric", "!Expedition polar\n8 40 x\n", 2, 6,
                 "boat speed \"x\" is not a number"},
        LintCase{"expedition_no_data", "\n!Expedition polar\n# only comments\n", 2, 1,
                 "no data rows after the \"!Expedition polar\" line"}),
    [](const ::testing::TestParamInfo<LintCase>& param_info) { return param_info.param.label; });

TEST(Lint, TooManyTwaRows) {
  std::string text = "TWA;10\n";
  for (int i = 0; i < 370; ++i) absl::StrAppend(&text, i * 0.25, ";1\n");
  const PolarLintReport r = LintPolarText(text, "big.csv");
  ASSERT_EQ(r.defects.size(), 1u);
  EXPECT_EQ(r.defects[0].line, 363);  // the 362nd row; line 1 is the header
  EXPECT_EQ(r.defects[0].column, 1);
  EXPECT_EQ(r.defects[0].message,
            "the table has 370 TWA rows; at most 361 are allowed (this is row 362) (0.5 degree "
            "steps over 0-180 need 361)");
}

TEST(Lint, SeveralDefectsInOneFileAreAllReported) {
  const std::string path = kTestPolars + "defects_grid.csv";
  const StatusOr<Polar> p = ReadPolarFile(path);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument);
  const std::string message(p.status().message());
  // Positions counted by hand in the file.
  const std::vector<std::string> expected = {
      absl::StrCat(path,
                   ":2:13: TWS \"8\" is not greater than the previous TWS \"8\" (column "
                   "11); the TWS axis must be strictly increasing"),
      absl::StrCat(path, ":2:15: TWS \"-2\" is negative; TWS must be >= 0 kn"),
      absl::StrCat(path,
                   ":5:1: TWA \"30\" is not greater than the previous TWA \"40\" (line "
                   "4); the TWA axis must be strictly increasing"),
      absl::StrCat(path,
                   ":5:8: boat speed \"2ms\" has the unit \"ms\"; boat speeds must be in knots: "
                   "a bare number, or with kn, kt, kts or knots"),
      absl::StrCat(path,
                   ":5:12: boat speed \"abc\" is not a number; speeds must be finite "
                   "numbers >= 0 kn"),
      absl::StrCat(path, ":5:16: boat speed \"-1.2\" is negative; speeds must be >= 0 kn"),
      absl::StrCat(path, ":6:1: TWA \"200\" is outside 0-180; TWA must be within 0-180 deg"),
      absl::StrCat(path,
                   ":6:10: row has 4 cells; expected 5: the TWA then one speed for each "
                   "of the 4 TWS values of the header (line 2)"),
      absl::StrCat(path,
                   ":7:12: row has 6 cells; expected 5: the TWA then one speed for each "
                   "of the 4 TWS values of the header (line 2)"),
      absl::StrCat(path,
                   ":8:5: boat speed \"nan\" is not a finite number; speeds must be "
                   "finite numbers >= 0 kn"),
      absl::StrCat(path,
                   ":8:9: boat speed \"inf\" is not a finite number; speeds must be "
                   "finite numbers >= 0 kn"),
  };
  EXPECT_EQ(message, absl::StrJoin(expected, "\n"));

  const std::string text = R"(Test boat with several defects
TWA\TWS;6;8;8;-2
# comment line
40;1.0;2.0;3.0;4.0
30;1.0;2ms;abc;-1.2
200;1;2;3
90;1;2;3;4;5
100;nan;inf;1;2
)";
  const PolarLintReport r = LintPolarText(text, path);
  EXPECT_EQ(r.dialect, "grid ';'");
  EXPECT_THAT(Positions(r), ElementsAre("2:13", "2:15", "5:1", "5:8", "5:12", "5:16", "6:1", "6:10",
                                        "7:12", "8:5", "8:9"));
}

TEST(Lint, SeveralExpeditionDefectsAreAllReported) {
  const std::string path = kTestPolars + "defects_expedition.txt";
  const StatusOr<Polar> p = ReadPolarFile(path);
  ASSERT_FALSE(p.ok());
  const std::string message(p.status().message());
  EXPECT_THAT(message, StartsWith(absl::StrCat(path, ":2:17: odd number of values")));
  const PolarLintReport r = LintPolarText(
      "!Expedition polar  test\n6\t40\t4.0\t90\t5.0\t150\n4\t40\t3.0\t30\t4.0\n"
      "8\t40\t-1\t200\t6\n10\n",
      path);
  EXPECT_EQ(r.dialect, "expedition");
  EXPECT_THAT(Positions(r), ElementsAre("2:17", "3:1", "3:10", "4:6", "4:9", "5:3"));
  EXPECT_EQ(message, absl::StrJoin(r.defects, "\n", [](std::string* out, const PolarDefect& d) {
              out->append(FormatPolarDefect(d));
            }));
}

TEST(Lint, ErrorMessageListsTwentyThenCounts) {
  std::string text = "TWA;6\n";
  for (int i = 0; i < 25; ++i) absl::StrAppend(&text, i, ";-1\n");
  const PolarLintReport r = LintPolarText(text, "neg.csv");
  EXPECT_EQ(r.defects.size(), 25u);
  const StatusOr<Polar> p = ParsePolarText(text, "neg.csv");
  ASSERT_FALSE(p.ok());
  const std::vector<std::string> lines = absl::StrSplit(p.status().message(), '\n');
  ASSERT_EQ(lines.size(), 21u);
  EXPECT_EQ(lines[0], "neg.csv:2:3: boat speed \"-1\" is negative; speeds must be >= 0 kn");
  EXPECT_EQ(lines[19], "neg.csv:21:4: boat speed \"-1\" is negative; speeds must be >= 0 kn");
  EXPECT_EQ(lines[20], "... and 5 more");
}

TEST(Lint, HeaderlessMatrixFile) {
  const std::string path = kTestPolars + "headerless.csv";
  const StatusOr<Polar> p = ReadPolarFile(path);
  ASSERT_FALSE(p.ok());
  EXPECT_THAT(std::string(p.status().message()),
              StartsWith(absl::StrCat(path,
                                      ":1:1: no header found: the line starts with the "
                                      "number \"0.0\"")));
  EXPECT_EQ(LintPolarText("0.0,0.0\n", path).dialect, "unknown");
}

TEST(Lint, RowWithAnotherDelimiter) {
  // Each line is split on its own delimiters: a ',' row under a ';' header reads.
  const Polar p = ParseOk("TWA;6;8\n40,1,2\n60;2;3\n");
  EXPECT_THAT(p.speed_kn(), ElementsAre(1, 2, 2, 3));
  // A ';' line with decimal commas; a tab line whose commas are decimal (the count decides).
  const Polar q = ParseOk("TWA;6;8\n40;1,5;2\n60\t2,5\t3,25\n");
  EXPECT_THAT(q.speed_kn(), ElementsAre(1.5, 2, 2.5, 3.25));
}

TEST(Lint, CleanFileHasNoDefects) {
  const PolarLintReport r = LintPolarText("TWA;6\n40;1\n", "ok.csv");
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.dialect, "grid ';'");
}

TEST(Lint, FormatPolarDefect) {
  EXPECT_EQ(FormatPolarDefect({"a/b.csv", 3, 14, "bad"}), "a/b.csv:3:14: bad");
}

// ---------------------------------------------------------------------------------------------
// Files.

TEST(ReadPolarFile, MissingFileIsNotFound) {
  const std::string path = kTestPolars + "no_such_polar.csv";
  const StatusOr<Polar> p = ReadPolarFile(path);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(p.status().message(), absl::StrCat("polar file \"", path, "\" does not exist"));
}

TEST(ReadPolarFile, DirectoryIsInvalidArgument) {
  const StatusOr<Polar> p = ReadPolarFile(kTestPolars);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(p.status().message()), HasSubstr("is a directory"));
  EXPECT_THAT(std::string(p.status().message()), HasSubstr(kTestPolars));
}

}  // namespace
}  // namespace wxroute
