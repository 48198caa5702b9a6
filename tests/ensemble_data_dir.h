// The data directory of the server's ensemble tests (server_ensemble_test,
// server_study_ensemble_test), written once: the repository's polars, the real GFS forecast over
// the Caribbean and its three-member ensemble (tests/data/weather/ensemble/README.md), and three
// datasets on them.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "nlohmann/json.hpp"
#include "tests/temp_dir.h"

namespace wxroute::testing_support {

inline constexpr char kCaribbeanGfsFile[] = "gfs_1p00_2017090618_f000-f144_caribbean.grib2";
inline constexpr char kCaribbeanEnsFile[] = "gfs_ens3_caribbean.grib2";

// <data>/polars (the repository's), <data>/weather with the two GRIB files and the manifests of
//   ens3:  the ensemble file: every member its messages carry (0, 1, 2: the forecast, its wind
//          x 1.1 and x 0.9);
//   same3: three members given one by one (0, 1, 2), each the same real forecast file; member 0
//          labelled `control_label` unless that is empty;
//   det:   the forecast file as a deterministic dataset.
// Check HasFatalFailure() after it.
inline void WriteCaribbeanEnsembleData(const std::filesystem::path& data,
                                       const std::string& control_label = "") {
  namespace fs = std::filesystem;
  fs::create_directories(data / "weather");
  fs::copy(fs::path(WXROUTE_DATA_DIR) / "polars", data / "polars");
  fs::copy_file(fs::path(WXROUTE_DATA_DIR) / "weather" / kCaribbeanGfsFile,
                data / "weather" / kCaribbeanGfsFile);
  fs::copy_file(fs::path(WXROUTE_TEST_DATA_DIR) / "weather" / "ensemble" / kCaribbeanEnsFile,
                data / "weather" / kCaribbeanEnsFile);
  const auto manifest = [](const std::string& id) {
    return nlohmann::json{{"id", id},
                          {"description", "test"},
                          {"licence", "public domain, NOAA/NCEP"},
                          {"attribution", "NOAA"}};
  };
  const nlohmann::json gfs_files = nlohmann::json::array({{{"path", kCaribbeanGfsFile}}});
  nlohmann::json ens3 = manifest("ens3");
  ens3["files"] = nlohmann::json::array({{{"path", kCaribbeanEnsFile}}});
  WriteTextFile((data / "weather" / "ens3.json").string(), ens3.dump(2));
  nlohmann::json same3 = manifest("same3");
  same3["members"] = nlohmann::json::array();
  for (int m = 0; m < 3; ++m) {
    nlohmann::json member{{"number", m}, {"files", gfs_files}};
    if (m == 0 && !control_label.empty()) member["label"] = control_label;
    same3["members"].push_back(member);
  }
  WriteTextFile((data / "weather" / "same3.json").string(), same3.dump(2));
  nlohmann::json det = manifest("det");
  det["files"] = gfs_files;
  WriteTextFile((data / "weather" / "det.json").string(), det.dump(2));
}

}  // namespace wxroute::testing_support
