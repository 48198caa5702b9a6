// The fetch's plan: URL templates (checked against the real file names of the inventories in
// tests/data/download), runs, steps, boxes, and the per-message GRIB checks on real messages.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "client/fetch/fetcher.h"

namespace wxroute::fetch {
namespace {

std::string Url(const std::string& model, const std::string& run, int step,
                std::optional<int> member = std::nullopt) {
  auto m = FindModel(model);
  EXPECT_TRUE(m.ok()) << m.status();
  auto r = ParseRun(run);
  EXPECT_TRUE(r.ok()) << r.status();
  return ExpandTemplate(m->sources.data, *r, step, member, model);
}

TEST(FetchPlan, DefaultTemplatesGiveTheRealFileNames) {
  EXPECT_EQ(Url("gfs-0p25", "2025-08-01T00Z", 7),
            "https://noaa-gfs-bdp-pds.s3.amazonaws.com/gfs.20250801/00/atmos/"
            "gfs.t00z.pgrb2.0p25.f007");
  EXPECT_EQ(Url("gefs-0p25", "2025-08-01T00Z", 15, 1),
            "https://noaa-gefs-pds.s3.amazonaws.com/gefs.20250801/00/atmos/pgrb2sp25/"
            "gep01.t00z.pgrb2s.0p25.f015");
  EXPECT_EQ(Url("gefs-0p50", "2025-08-01T00Z", 432, 0),
            "https://noaa-gefs-pds.s3.amazonaws.com/gefs.20250801/00/atmos/pgrb2ap5/"
            "gec00.t00z.pgrb2a.0p50.f432");
  EXPECT_EQ(Url("ecmwf-aifs", "2025-03-01T00Z", 6),
            "https://data.ecmwf.int/forecasts/20250301/00z/aifs-single/0p25/oper/"
            "20250301000000-6h-oper-fc.grib2");
  // IFS 06/18 UTC runs are the "scda" stream.
  EXPECT_EQ(Url("ecmwf-ifs", "2025-03-01T18Z", 90),
            "https://data.ecmwf.int/forecasts/20250301/18z/ifs/0p25/scda/"
            "20250301180000-90h-scda-fc.grib2");
  auto ifs = FindModel("ecmwf-ifs");
  ASSERT_TRUE(ifs.ok());
  EXPECT_TRUE(ifs->sources.inventory.ends_with("-fc.index"));
  SetDataUrl(&*ifs, "http://127.0.0.1:1/x/{step}h.grib2");
  EXPECT_EQ(ifs->sources.inventory, "http://127.0.0.1:1/x/{step}h.index");
}

TEST(FetchPlan, RunsStepsAndBoxes) {
  for (const char* text :
       {"2017-09-06T18Z", "2017-09-06T18", "20170906T18", "20170906/18", "2017-09-06T18:00Z"}) {
    auto r = ParseRun(text);
    ASSERT_TRUE(r.ok()) << text << ": " << r.status();
    EXPECT_EQ(r->date, "20170906");
    EXPECT_EQ(r->cycle, 18);
    EXPECT_EQ(r->Text(), "2017-09-06 18Z");
  }
  EXPECT_FALSE(ParseRun("2017-09-06T03Z").ok());
  EXPECT_FALSE(ParseRun("yesterday").ok());
  EXPECT_FALSE(ParseRun("2017-13-06T00Z").ok());

  auto s = ParseSteps("0-12/3,24,18-30/6");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(*s, (std::vector<int>{0, 3, 6, 9, 12, 18, 24, 30}));
  for (const char* bad : {"", "12-0", "0-1001", "a", "0-10/0", "3/3", "0-2000/1", "-3"}) {
    EXPECT_FALSE(ParseSteps(bad).ok()) << bad;
  }
  EXPECT_FALSE(ParseSteps("0-999/1").ok());  // more than 500 steps

  auto b = ParseBoundingBox("10,-80,40,-40");
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->west, -80);
  EXPECT_FALSE(ParseBoundingBox("40,-80,10,-40").ok());
  EXPECT_FALSE(ParseBoundingBox("10,-80,40").ok());
  EXPECT_FALSE(ParseBoundingBox("10,-80,95,-40").ok());
  EXPECT_FALSE(ParseBoundingBox("10,nan,40,-40").ok());
}

TEST(FetchPlan, GribChecksOnRealMessages) {
  std::ifstream in(std::string(WXROUTE_TEST_DATA_DIR) +
                   "/download/served/noaa/gfs.20170906/18/atmos/gfs.t18z.pgrb2.1p00.f003");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string bytes = ss.str();
  ASSERT_EQ(bytes.size(), 2724u);  // 10u 890, 10v 890, prmsl 944 (the .idx beside it)
  EXPECT_TRUE(CheckGribMessages(bytes, {890, 890, 944}, "f003").ok());
  EXPECT_TRUE(CheckGribMessages(bytes, {}, "f003").ok());
  const Status wrong = CheckGribMessages(bytes, {890, 890, 900}, "f003");
  EXPECT_NE(wrong.message().find("GRIB message 3 is 944 bytes long but the inventory says 900"),
            std::string::npos)
      << wrong;
  const Status cut = CheckGribMessages(bytes.substr(0, 1700), {}, "f003");
  EXPECT_NE(cut.message().find("says it is 890 bytes long but 810 bytes remain"), std::string::npos)
      << cut;
  const Status shifted = CheckGribMessages(bytes.substr(4), {}, "f003");
  EXPECT_NE(shifted.message().find("byte 0 does not start a GRIB message"), std::string::npos)
      << shifted;
  std::string no_end = bytes.substr(0, 890);
  no_end[889] = 'X';
  EXPECT_NE(CheckGribMessages(no_end, {}, "f003").message().find("does not end with \"7777\""),
            std::string::npos);
  EXPECT_FALSE(CheckGribMessages("<html>404</html>", {}, "f003").ok());
}

}  // namespace
}  // namespace wxroute::fetch
