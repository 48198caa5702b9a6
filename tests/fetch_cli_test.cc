// `wxroute weather fetch` end to end without the internet: the real CLI against
// tests/fetch_server.py on 127.0.0.1 (port 0), which serves real GRIB messages in the real NOAA
// and ECMWF layouts (tests/data/download/served, see its README) and misbehaves on purpose per
// URL. Each failure must give its own clear error and leave no visible dataset; a fetch killed
// with -9 and restarted must finish with the same files as a clean one.
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <thread>

#include "absl/strings/str_format.h"
#include "nlohmann/json.hpp"
#include "tests/fetch_test_support.h"

namespace wxroute {
namespace {
namespace fs = std::filesystem;
using testing_support::CliProcess;
using testing_support::CliRun;
using testing_support::FetchServer;
using testing_support::ReadFile;
using testing_support::ScopedTempDir;
using testing_support::WaitForFile;

class FetchCli : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_GT(server_.port(), 0) << "the test HTTP server did not start"; }

  std::vector<std::string> NoaaArgs(const std::string& mode, const std::string& out,
                                    const std::string& steps = "0-48/3") const {
    return {"weather",   "fetch", "--model",   "gfs-1p00", "--run",           "2017-09-06T18Z",
            "--steps",   steps,   "--out",     out,        "--url",           server_.NoaaUrl(mode),
            "--retries", "1",     "--backoff", "0.01",     "--stall-timeout", "1"};
  }
  static CliRun Run(const std::vector<std::string>& args) {
    return CliProcess(args).Wait(std::chrono::seconds(240));
  }
  // No manifest and no dataset folder: only the hidden staging folder may remain.
  static void ExpectNothingVisible(const std::string& out) {
    if (!fs::exists(out)) return;
    for (const auto& e : fs::directory_iterator(out)) {
      const std::string name = e.path().filename().string();
      EXPECT_EQ(name[0], '.') << "visible after a failed fetch: " << e.path();
    }
  }
  static nlohmann::json Manifest(const std::string& path) {
    return nlohmann::json::parse(ReadFile(path), nullptr, false);
  }

  ScopedTempDir tmp_;
  FetchServer server_;
};

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

TEST_F(FetchCli, NoaaFetchThenRoute) {
  const std::string out = tmp_.File("weather");
  const CliRun f = Run(NoaaArgs("ok", out));
  ASSERT_EQ(f.exit_code, 0) << f.out << f.err;
  const std::string manifest = out + "/gfs-1p00-2017090618.json";
  ASSERT_TRUE(fs::exists(manifest)) << f.out;
  const nlohmann::json m = Manifest(manifest);
  ASSERT_FALSE(m.is_discarded());
  EXPECT_EQ(m["model"], "gfs-1p00");
  EXPECT_EQ(m["run"], "20170906T18Z");
  EXPECT_EQ(m["files"].size(), 17u);
  EXPECT_EQ(m["sources"].size(), 17u);
  EXPECT_TRUE(m.contains("fetched_at"));
  EXPECT_EQ(m["sources"][0],
            server_.Base("ok") + "/noaa/gfs.20170906/18/atmos/gfs.t18z.pgrb2.1p00.f000");
  for (const auto& file : m["files"]) EXPECT_EQ(file["sha256"].get<std::string>().size(), 64u);
  // Only the wind: UGRD and VGRD are back to back, so one Range request per step, exact bytes.
  const std::string log = server_.Log();
  EXPECT_EQ(Count(log, " 206"), 17) << log;
  EXPECT_NE(log.find("gfs.t18z.pgrb2.1p00.f000 bytes=944-2723 206"), std::string::npos) << log;
  EXPECT_NE(log.find("gfs.t18z.pgrb2.1p00.f003 bytes=0-1779 206"), std::string::npos) << log;
  EXPECT_EQ(Count(log, ".idx - 200"), 17) << log;
  EXPECT_FALSE(fs::exists(out + "/.gfs-1p00-2017090618.partial"));

  const CliRun r = Run({"route", "--local", "--weather", manifest, "--from", "25.0,-70.0", "--to",
                        "27.0,-68.0", "--depart", "2017-09-06T18:00Z", "--dn", "10"});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("ETA"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("gfs-1p00-2017090618"), std::string::npos) << r.out;
  // The same dataset again is refused rather than overwritten.
  const CliRun again = Run(NoaaArgs("ok", out));
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.err.find("already exists"), std::string::npos) << again.err;
}

// `wxroute ARGS` on a real pseudo-terminal (forkpty: its stdin, stdout and stderr are the
// terminal), everything it wrote as the terminal shows it, and its exit code; bounded.
CliRun RunOnTerminal(const std::vector<std::string>& args, std::chrono::seconds bound) {
  std::vector<std::string> all{WXROUTE_CLI_PATH};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  CliRun r;
  int master = -1;
  struct winsize size = {24, 120, 0, 0};
  const pid_t pid = forkpty(&master, nullptr, nullptr, &size);
  if (pid < 0) return r;
  if (pid == 0) {
    execv(all[0].c_str(), argv.data());
    _exit(127);
  }
  const auto end = std::chrono::steady_clock::now() + bound;
  char buf[4096];
  while (std::chrono::steady_clock::now() < end) {
    pollfd p{master, POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    const ssize_t n = read(master, buf, sizeof buf);
    if (n <= 0) break;  // EIO once the child has closed the terminal
    r.out.append(buf, size_t(n));
  }
  close(master);
  int status = 0;
  if (!testing_support::WaitFor(pid, std::chrono::seconds(10), &status)) {
    kill(pid, SIGKILL);
    testing_support::WaitFor(pid, std::chrono::seconds(10), &status);
    r.exit_code = CliRun::kTimedOut;
    return r;
  }
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// On a terminal the fetch draws a progress bar on one line, redrawn after every step; the last
// frame is full and ends the line, and the summary follows. Written to files it prints one
// plain line per step and no bar.
TEST_F(FetchCli, ProgressBarOnATerminalOnly) {
  const std::string out = tmp_.File("weather");
  const CliRun t = RunOnTerminal(NoaaArgs("ok", out), std::chrono::seconds(240));
  ASSERT_EQ(t.exit_code, 0) << t.out;
  // Frames: "\r[" 30 cells of '#' (done * 30 / total) and '.', "] DONE/TOTAL " and the step's
  // line padded to 40 characters.
  const std::regex frame(R"(\r\[([#.]{30})\] (\d+)/17 (f\d{3}: \d+ bytes fetched *))");
  int frames = 0;
  size_t last_end = 0;
  for (auto it = std::sregex_iterator(t.out.begin(), t.out.end(), frame);
       it != std::sregex_iterator(); ++it) {
    ++frames;
    const int done = std::stoi((*it)[2]);
    EXPECT_EQ(done, frames) << (*it)[0];
    const std::string cells = (*it)[1];
    const int filled = done * 30 / 17;
    EXPECT_EQ(cells, std::string(size_t(filled), '#') + std::string(size_t(30 - filled), '.'));
    const int step = (done - 1) * 3;
    EXPECT_EQ((*it)[3].str().substr(0, 5), absl::StrFormat("f%03d:", step)) << (*it)[0];
    EXPECT_EQ((*it)[3].length(), 40u) << (*it)[0];  // padded: a shorter line leaves no trail
    last_end = size_t(it->position(0) + it->length(0));
  }
  EXPECT_EQ(frames, 17) << t.out;
  // Frames redraw the same line: no line end between them, the last one full and then ended
  // (the terminal shows "\n" as "\r\n"), the summary after it.
  const size_t first = t.out.find("\r[");
  ASSERT_NE(first, std::string::npos);
  EXPECT_EQ(t.out.substr(first, last_end - first).find('\n'), std::string::npos);
  EXPECT_NE(t.out.find("\r[##############################] 17/17 f048: "), std::string::npos);
  EXPECT_EQ(t.out.substr(last_end, 2), "\r\n") << t.out.substr(last_end, 80);
  EXPECT_EQ(t.out.substr(last_end + 2, 28), "dataset gfs-1p00-2017090618:") << t.out;
  EXPECT_EQ(t.out.find("fetch: ["), std::string::npos) << "plain lines on a terminal";

  // Not a terminal: no bar, no carriage return, one plain line per step.
  const std::string out2 = tmp_.File("weather2");
  const CliRun f = Run(NoaaArgs("ok", out2));
  ASSERT_EQ(f.exit_code, 0) << f.out << f.err;
  EXPECT_EQ(f.err.find('\r'), std::string::npos) << f.err;
  EXPECT_EQ(f.err.find("[#"), std::string::npos) << f.err;
  EXPECT_EQ(f.err.find("[."), std::string::npos) << f.err;
  EXPECT_EQ(Count(f.err, "fetch: ["), 17) << f.err;
  EXPECT_NE(f.err.find("fetch: [1/17] f000: "), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("fetch: [17/17] f048: "), std::string::npos) << f.err;
  EXPECT_EQ(f.out.substr(0, 28), "dataset gfs-1p00-2017090618:") << f.out;
}

TEST_F(FetchCli, EcmwfLayoutAndExtraVariable) {
  const std::string out = tmp_.File("weather");
  const CliRun f =
      Run({"weather", "fetch", "--model", "ecmwf-ifs", "--run", "2017-09-06T18Z", "--steps",
           "0-12/3", "--vars", "wind,msl@sfc", "--out", out, "--id", "ifs-test", "--url",
           server_.Base("ok") +
               "/ecmwf/{date}/{hh}z/ifs/0p25/oper/{date}{hh}0000-{step}h-oper-fc.grib2"});
  ASSERT_EQ(f.exit_code, 0) << f.out << f.err;
  ASSERT_TRUE(fs::exists(out + "/ifs-test.json"));
  const std::string log = server_.Log();
  // .index next to the .grib2; 10u, 10v and msl back to back at step 3: one request.
  EXPECT_NE(log.find("20170906180000-3h-oper-fc.index - 200"), std::string::npos) << log;
  EXPECT_NE(log.find("20170906180000-3h-oper-fc.grib2 bytes=0-2723 206"), std::string::npos) << log;
  // Step 0 has msl first, then the wind, then a second msl to the end: 4 messages, one range.
  EXPECT_NE(log.find("20170906180000-0h-oper-fc.grib2 bytes=0-3667 206"), std::string::npos) << log;
  const CliRun d = Run({"datasets", "--local", out + "/ifs-test.json"});
  ASSERT_EQ(d.exit_code, 0) << d.err;
  EXPECT_NE(d.out.find("5 steps"), std::string::npos) << d.out;
}

TEST_F(FetchCli, BoundingBoxCutWithEccodesAfterDownload) {
  const std::string out = tmp_.File("weather");
  const CliRun f =
      Run({"weather", "fetch", "--model", "ecmwf-ifs", "--run", "2017-09-06T18Z", "--steps",
           "0-12/3", "--bbox", "20,-80,30,-70", "--out", out, "--id", "cut", "--url",
           server_.Base("ok") +
               "/ecmwf/{date}/{hh}z/ifs/0p25/oper/{date}{hh}0000-{step}h-oper-fc.grib2"});
  ASSERT_EQ(f.exit_code, 0) << f.out << f.err;
  const nlohmann::json m = Manifest(out + "/cut.json");
  EXPECT_EQ(m["subset"], "ecCodes (after download)");
  const CliRun d = Run({"datasets", "--local", out + "/cut.json"});
  ASSERT_EQ(d.exit_code, 0) << d.err;
  // The served grid is 19 x 23 points, 17..35 N, 275..297 E; the box keeps 11 x 11 of them.
  EXPECT_NE(d.out.find("11 x 11, 1 x 1 deg, lat 20.00..30.00, lon 280.00..290.00"),
            std::string::npos)
      << d.out;
  // Only the wind's bytes were fetched (the cut is local).
  EXPECT_NE(server_.Log().find("20170906180000-3h-oper-fc.grib2 bytes=0-1779 206"),
            std::string::npos);
}

TEST_F(FetchCli, GribFilterUrlCarriesVariablesAndBox) {
  const std::string out = tmp_.File("weather");
  std::vector<std::string> args = NoaaArgs("ok", out, "0-6/3");
  args.insert(args.end(),
              {"--bbox", "20,-80,30,-70", "--grib-filter", "--filter-url",
               server_.NoaaUrl("ok") + "?{vars}&subregion=&toplat={north}&leftlon={west}"
                                       "&rightlon={east}&bottomlat={south}"});
  const CliRun f = Run(args);
  ASSERT_EQ(f.exit_code, 0) << f.out << f.err;
  const std::string log = server_.Log();
  EXPECT_NE(log.find("gfs.t18z.pgrb2.1p00.f003?lev_10_m_above_ground=on&var_UGRD=on&var_VGRD=on&"
                     "subregion=&toplat=30&leftlon=-80&rightlon=-70&bottomlat=20 - 200"),
            std::string::npos)
      << log;
  EXPECT_EQ(Count(log, ".idx"), 0) << log;  // the filter answers whole files: no inventory
  EXPECT_EQ(Manifest(out + "/gfs-1p00-2017090618.json")["subset"], "GRIB filter (server)");
}

TEST_F(FetchCli, UnpublishedRunIsOneClearError) {
  const std::string out = tmp_.File("weather");
  std::vector<std::string> args = NoaaArgs("ok", out);
  args[5] = "2017-09-07T00Z";
  const CliRun f = Run(args);
  EXPECT_NE(f.exit_code, 0);
  EXPECT_NE(f.err.find("run 2017-09-07 00Z of gfs-1p00 is not published (yet): HTTP 404"),
            std::string::npos)
      << f.err;
  ExpectNothingVisible(out);
  // 404 is not retried.
  EXPECT_EQ(Count(server_.Log(), " 404"), 1) << server_.Log();
}

TEST_F(FetchCli, LatestProbesBackAndSaysWhatItTried) {
  const std::string out = tmp_.File("weather");
  std::vector<std::string> args = NoaaArgs("ok", out);
  args[5] = "latest";
  args.insert(args.end(), {"--probe-cycles", "3"});
  const CliRun f = Run(args);
  EXPECT_NE(f.exit_code, 0);
  EXPECT_NE(f.err.find("no run of gfs-1p00 is published among the last 3 cycles"),
            std::string::npos)
      << f.err;
  EXPECT_EQ(Count(server_.Log(), " 404"), 3) << server_.Log();
  ExpectNothingVisible(out);
}

TEST_F(FetchCli, TruncatedBody) {
  const std::string out = tmp_.File("weather");
  const CliRun f = Run(NoaaArgs("truncate", out));
  EXPECT_NE(f.exit_code, 0);
  EXPECT_NE(f.err.find("the body was cut short: 890 of the 1780 bytes announced arrived"),
            std::string::npos)
      << f.err;
  EXPECT_NE(f.err.find("(after 2 attempts)"), std::string::npos) << f.err;
  ExpectNothingVisible(out);
}

TEST_F(FetchCli, StalledServer) {
  const std::string out = tmp_.File("weather");
  std::vector<std::string> args = NoaaArgs("stall", out);
  args[13] = "0";  // --retries 0
  const CliRun f = Run(args);
  EXPECT_NE(f.exit_code, 0);
  EXPECT_NE(f.err.find("the server stopped answering: no data for 1 s"), std::string::npos)
      << f.err;
  ExpectNothingVisible(out);
}

TEST_F(FetchCli, WrongLength) {
  const std::string out = tmp_.File("weather");
  const CliRun f = Run(NoaaArgs("wronglen", out));
  EXPECT_NE(f.exit_code, 0);
  EXPECT_NE(f.err.find("wrong length: asked for bytes 944-2723 (1780 bytes)"), std::string::npos)
      << f.err;
  EXPECT_NE(f.err.find("got 1680 bytes"), std::string::npos) << f.err;
  ExpectNothingVisible(out);
}

TEST_F(FetchCli, TransientFailuresAreRetried) {
  const std::string out = tmp_.File("weather");
  const CliRun f = Run(NoaaArgs("flaky", out, "0-6/3"));
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const std::string log = server_.Log();
  // Each inventory and each range failed once (503) and then came through.
  EXPECT_EQ(Count(log, " 503"), 6) << log;
  EXPECT_EQ(Count(log, " 206"), 3) << log;
  EXPECT_TRUE(fs::exists(out + "/gfs-1p00-2017090618.json"));
}

TEST_F(FetchCli, KilledMidFileThenResumedMatchesACleanFetch) {
  FetchServer gated(/*gate_after=*/6);
  ASSERT_GT(gated.port(), 0);
  const std::string out = tmp_.File("resumed");
  std::vector<std::string> args = NoaaArgs("gate", out);
  args[11] = gated.NoaaUrl("gate");
  {
    CliProcess child(args);
    // The 6th range request (step 15) gets half its bytes, then the server holds it.
    ASSERT_TRUE(WaitForFile(gated.gate_file(), std::chrono::seconds(120))) << child.Stderr();
    ASSERT_TRUE(child.Running());
    // ~CliProcess kills it with SIGKILL mid-message.
  }
  ExpectNothingVisible(out);
  EXPECT_TRUE(fs::exists(out + "/.gfs-1p00-2017090618.partial"));
  std::ofstream(gated.release_file()).put('\n');
  const CliRun resumed = Run(args);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.out << resumed.err;
  // Steps 0-12 (5 steps, 10 messages) were kept; the cut message was fetched again.
  EXPECT_NE(resumed.out.find("10 kept from an earlier attempt"), std::string::npos) << resumed.out;
  EXPECT_NE(resumed.out.find("24 messages fetched"), std::string::npos) << resumed.out;

  const std::string clean = tmp_.File("clean");
  const CliRun c = Run(NoaaArgs("ok", clean));
  ASSERT_EQ(c.exit_code, 0) << c.err;
  const nlohmann::json a = Manifest(out + "/gfs-1p00-2017090618.json");
  const nlohmann::json b = Manifest(clean + "/gfs-1p00-2017090618.json");
  ASSERT_EQ(a["files"].size(), 17u);
  EXPECT_EQ(a["files"], b["files"]);  // paths and SHA-256s
}

TEST_F(FetchCli, BadRequestsNameWhatIsAllowed) {
  const std::string out = tmp_.File("weather");
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"--model", "gfs-2p00"}, "--model 'gfs-2p00' is not known; use one of gfs-0p25"},
      {{"--model", "gfs-1p00", "--steps", "0-2000"}, "use hours 0-1000"},
      {{"--model", "gfs-1p00", "--run", "2017-09-06T17Z"}, "the cycle must be 00, 06, 12 or 18"},
      {{"--model", "gfs-1p00", "--member", "3"}, "gfs-1p00 is not an ensemble"},
      {{"--model", "ecmwf-ifs", "--bbox", "10,-80,30,-60", "--grib-filter"},
       "ecmwf-ifs has none: leave it out"},
      {{"--model", "gfs-1p00", "--grib-filter"}, "--grib-filter needs --bbox"},
      {{"--model", "gfs-1p00", "--run", "2017-09-06T18Z", "--steps", "0", "--bbox",
        "40,-80,50,-60"},
       "holds no grid point of GRIB message 1"},
      {{"--model", "gfs-1p00", "--bbox", "30,-80,10,-60"}, "south < north"},
      {{"--model", "gfs-1p00", "--retries", "99"}, "--retries 99 is not allowed"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args{"weather", "fetch", "--out", out, "--url", server_.NoaaUrl("ok")};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const CliRun f = Run(args);
    EXPECT_EQ(f.exit_code, 2) << c.message << ": " << f.err;
    EXPECT_NE(f.err.find(c.message), std::string::npos) << f.err;
  }
  ExpectNothingVisible(out);
}

}  // namespace
}  // namespace wxroute
