// Inventory parsing and message selection on real NOAA .idx and ECMWF .index files
// (tests/data/download/inventories, provenance in tests/data/download/README.md). The expected
// offsets and lengths were read by hand from those files.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "client/fetch/inventory.h"

namespace wxroute::fetch {
namespace {

std::string Inventory(const std::string& name) {
  std::ifstream in(std::string(WXROUTE_TEST_DATA_DIR) + "/download/inventories/" + name);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<InventoryMessage> Parse(const std::string& name) {
  const InventoryFormat format =
      name.ends_with(".idx") ? InventoryFormat::kNoaaIdx : InventoryFormat::kEcmwfIndex;
  auto m = ParseInventory(format, Inventory(name), name);
  EXPECT_TRUE(m.ok()) << m.status();
  return m.ok() ? *m : std::vector<InventoryMessage>{};
}

const VariableWanted kU{"UGRD", "10 m above ground"}, kV{"VGRD", "10 m above ground"};

TEST(NoaaIdx, GfsAnalysisWindMessages) {
  const auto all = Parse("gfs.t00z.pgrb2.0p25.f000.idx");
  ASSERT_EQ(all.size(), 696u);
  auto sel = SelectMessages(all, {{kU, kV}, 0, {}}, "f000");
  ASSERT_TRUE(sel.ok()) << sel.status();
  ASSERT_EQ(sel->size(), 2u);
  const InventoryMessage& u = (*sel)[0];
  EXPECT_EQ(u.record, "585");
  EXPECT_EQ(u.offset, 418245137);
  EXPECT_EQ(u.length, 419231079 - 418245137);  // up to line 586
  EXPECT_EQ(u.date, "2025080100");
  EXPECT_EQ(u.forecast, "anl");
  EXPECT_EQ(u.step_hours, 0);
  EXPECT_FALSE(u.member_number.has_value());
  const InventoryMessage& v = (*sel)[1];
  EXPECT_EQ(v.offset, 419231079);
  EXPECT_EQ(v.length, 420192467 - 419231079);  // up to line 587 (ICEG)
  // Back to back: one Range request.
  const auto ranges = MergeRanges(*sel);
  ASSERT_EQ(ranges.size(), 1u);
  EXPECT_EQ(ranges[0].HeaderValue(), "bytes=418245137-420192466");
  EXPECT_EQ(ranges[0].messages.size(), 2u);
}

TEST(NoaaIdx, LastMessageRunsToTheEndOfTheFile) {
  const auto all = Parse("gfs.t00z.pgrb2.0p25.f000.idx");
  const InventoryMessage& last = all.back();
  EXPECT_EQ(last.record, "696");
  EXPECT_EQ(last.offset, 507107440);
  EXPECT_EQ(last.length, -1);
  EXPECT_EQ(last.variable, "VWSH");
  EXPECT_EQ(last.level, "PV=-2e-06 (Km^2/kg/s) surface");
  const auto ranges = MergeRanges({all[all.size() - 2], last});
  ASSERT_EQ(ranges.size(), 1u);
  EXPECT_EQ(ranges[0].length, -1);
  EXPECT_EQ(ranges[0].HeaderValue(), "bytes=" + std::to_string(all[all.size() - 2].offset) + "-");
}

TEST(NoaaIdx, ForecastStepAndWrongStep) {
  const auto all = Parse("gfs.t00z.pgrb2.0p25.f007.idx");
  auto sel = SelectMessages(all, {{kU, kV}, 7, {}}, "f007");
  ASSERT_TRUE(sel.ok()) << sel.status();
  ASSERT_EQ(sel->size(), 2u);
  EXPECT_EQ((*sel)[0].record, "588");
  EXPECT_EQ((*sel)[0].offset, 422898981);
  EXPECT_EQ((*sel)[1].offset, 423882841);
  EXPECT_EQ((*sel)[1].length, 424844938 - 423882841);
  EXPECT_EQ((*sel)[0].forecast, "7 hour fcst");
  auto wrong = SelectMessages(all, {{kU}, 6, {}}, "f007");
  ASSERT_FALSE(wrong.ok());
  EXPECT_EQ(wrong.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(wrong.status().message().find("UGRD at \"10 m above ground\" at step 6 h"),
            std::string::npos)
      << wrong.status();
}

TEST(NoaaIdx, EnsembleMembers) {
  const auto p01 = Parse("gep01.t00z.pgrb2s.0p25.f015.idx");
  auto sel = SelectMessages(p01, {{kU, kV}, 15, {1}}, "gep01");
  ASSERT_TRUE(sel.ok()) << sel.status();
  ASSERT_EQ(sel->size(), 2u);
  EXPECT_EQ((*sel)[0].offset, 6562241);
  EXPECT_EQ((*sel)[0].length, 7419725 - 6562241);
  EXPECT_EQ((*sel)[1].length, 8260369 - 7419725);
  EXPECT_EQ((*sel)[0].member, "ENS=+1");
  EXPECT_EQ((*sel)[0].member_number, 1);
  EXPECT_FALSE(SelectMessages(p01, {{kU}, 15, {2}}, "gep01").ok());

  const auto c00 = Parse("gec00.t00z.pgrb2a.0p50.f432.idx");
  auto ctl = SelectMessages(c00, {{kU, kV}, 432, {0}}, "gec00");
  ASSERT_TRUE(ctl.ok()) << ctl.status();
  EXPECT_EQ((*ctl)[0].record, "67");
  EXPECT_EQ((*ctl)[0].offset, 12009497);
  EXPECT_EQ((*ctl)[1].offset, 12274046);
  EXPECT_EQ((*ctl)[0].member, "ENS=low-res ctl");

  const auto mean = Parse("geavg.t00z.pgrb2s.0p25.f009.idx");
  auto m = SelectMessages(mean, {{kU, kV}, 9, {}}, "geavg");
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ((*m)[0].offset, 6072926);
  EXPECT_EQ((*m)[0].member, "ens mean");
  EXPECT_FALSE((*m)[0].member_number.has_value());
  // An accumulation "6-9 hour acc fcst" ends at step 9.
  auto apcp = SelectMessages(mean, {{{"APCP", "surface"}}, 9, {}}, "geavg");
  ASSERT_TRUE(apcp.ok()) << apcp.status();
  EXPECT_EQ((*apcp)[0].offset, 8477249);
  EXPECT_EQ((*apcp)[0].forecast, "6-9 hour acc fcst");
}

TEST(EcmwfIndex, AifsWindMessages) {
  const auto six = Parse("aifs_single_20250301_00z_6h.index");
  ASSERT_EQ(six.size(), 102u);
  auto sel = SelectMessages(six, {{{"10u", "sfc"}, {"10v", "sfc"}}, 6, {}}, "6h");
  ASSERT_TRUE(sel.ok()) << sel.status();
  ASSERT_EQ(sel->size(), 2u);
  EXPECT_EQ((*sel)[0].variable, "10u");
  EXPECT_EQ((*sel)[0].offset, 23748566);
  EXPECT_EQ((*sel)[0].length, 746311);
  EXPECT_EQ((*sel)[0].date, "202503010000");
  EXPECT_EQ((*sel)[0].step_hours, 6);
  EXPECT_EQ((*sel)[1].offset, 29157728);
  EXPECT_EQ((*sel)[1].length, 756395);
  // Not back to back: two requests with exact ends.
  const auto ranges = MergeRanges(*sel);
  ASSERT_EQ(ranges.size(), 2u);
  EXPECT_EQ(ranges[0].HeaderValue(), "bytes=23748566-24494876");
  EXPECT_EQ(ranges[1].HeaderValue(), "bytes=29157728-29914122");

  const auto zero = Parse("aifs_single_20250301_00z_0h.index");
  auto z = SelectMessages(zero, {{{"10u", "sfc"}, {"10v", "sfc"}}, 0, {}}, "0h");
  ASSERT_TRUE(z.ok()) << z.status();
  EXPECT_EQ((*z)[0].offset, 39353093);
  EXPECT_EQ((*z)[0].length, 822798);
  EXPECT_EQ((*z)[1].offset, 42803723);
  EXPECT_EQ((*z)[1].length, 820423);
  // Pressure levels carry their levelist.
  auto t = SelectMessages(zero, {{{"t", "pl/500"}}, 0, {}}, "0h");
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->size(), 1u);
}

TEST(EcmwfIndex, EnsembleNumberSelects) {
  const std::string text =
      R"({"date": "20250301", "time": "0000", "step": "6", "levtype": "sfc", "number": "1", "param": "10u", "_offset": 0, "_length": 10})"
      "\n"
      R"({"date": "20250301", "time": "0000", "step": "6", "levtype": "sfc", "number": "2", "param": "10u", "_offset": 10, "_length": 10})"
      "\n"
      R"({"date": "20250301", "time": "0000", "type": "cf", "step": "6", "levtype": "sfc", "param": "10u", "_offset": 20, "_length": 10})"
      "\n";
  auto all = ParseEcmwfIndex(text, "ens");
  ASSERT_TRUE(all.ok()) << all.status();
  auto two = SelectMessages(*all, {{{"10u", "sfc"}}, 6, {2}}, "ens");
  ASSERT_TRUE(two.ok()) << two.status();
  ASSERT_EQ(two->size(), 1u);
  EXPECT_EQ((*two)[0].offset, 10);
  auto control = SelectMessages(*all, {{{"10u", "sfc"}}, 6, {0}}, "ens");
  ASSERT_TRUE(control.ok()) << control.status();
  ASSERT_EQ(control->size(), 1u);
  EXPECT_EQ((*control)[0].offset, 20);
}

TEST(Inventory, BadInputNamesTheLine) {
  auto a = ParseNoaaIdx("1:0:d=2025080100:UGRD:10 m above ground:anl:\n2:abc:d=1:V:l:anl:\n", "x");
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("line 2"), std::string::npos) << a.status();
  auto b = ParseNoaaIdx("1:100:d=1:U:l:anl:\n2:50:d=1:V:l:anl:\n", "x");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("must not decrease"), std::string::npos) << b.status();
  EXPECT_FALSE(ParseNoaaIdx("<html>404</html>\n", "x").ok());
  EXPECT_FALSE(ParseNoaaIdx("", "x").ok());
  auto c = ParseEcmwfIndex("{\"param\": \"10u\", \"_offset\": 0}\n", "y");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("_length"), std::string::npos) << c.status();
  auto d = ParseEcmwfIndex(
      "{\"param\": \"10u\", \"_offset\": 0, \"_length\": 10}\n"
      "{\"param\": \"10v\", \"_offset\": 5, \"_length\": 10}\n",
      "y");
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("overlap"), std::string::npos) << d.status();
}

TEST(Inventory, SubMessagesShareOneRange) {
  auto m = ParseNoaaIdx(
      "1:0:d=2025080100:UGRD:10 m above ground:anl:\n"
      "1.2:0:d=2025080100:VGRD:10 m above ground:anl:\n"
      "2:500:d=2025080100:PRMSL:mean sea level:anl:\n",
      "multi");
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ((*m)[0].length, 500);
  EXPECT_EQ((*m)[1].length, 500);
  auto sel = SelectMessages(*m, {{kU, kV}, 0, {}}, "multi");
  ASSERT_TRUE(sel.ok());
  const auto ranges = MergeRanges(*sel);
  ASSERT_EQ(ranges.size(), 1u);
  EXPECT_EQ(ranges[0].HeaderValue(), "bytes=0-499");
}

}  // namespace
}  // namespace wxroute::fetch
