// The harbour pairs of tests/data/harbours/pairs.csv (its README says where the coordinates come
// from), read by tests/harbour_pairs_test.cc and bench/harbour_bench.cc.
#pragma once

#include <fstream>
#include <ostream>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "core/geodesy/great_circle.h"

namespace wxroute::testing_coast {

struct HarbourPair {
  std::string id, region, from_name, to_name;
  LatLon from, to;
  LatLon sea;  // open water near the passage, where the on-land parity check starts
};

// GoogleTest prints a parameter by its id.
inline void PrintTo(const HarbourPair& p, std::ostream* os) { *os << p.id; }

inline std::string HarbourPairsFile(const std::string& test_data_dir) {
  return test_data_dir + "/harbours/pairs.csv";
}

// The pairs of the file, in order; a malformed line gives a pair with an empty region (and its
// first field, or "bad", as id), which the caller must refuse. No file: no pairs.
inline std::vector<HarbourPair> LoadHarbourPairs(const std::string& path) {
  std::vector<HarbourPair> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f = absl::StrSplit(line, ',');
    HarbourPair p;
    p.id = f.empty() || f[0].empty() ? "bad" : f[0];
    double v[6];
    if (f.size() == 10 && absl::SimpleAtod(f[3], &v[0]) && absl::SimpleAtod(f[4], &v[1]) &&
        absl::SimpleAtod(f[6], &v[2]) && absl::SimpleAtod(f[7], &v[3]) &&
        absl::SimpleAtod(f[8], &v[4]) && absl::SimpleAtod(f[9], &v[5])) {
      p.region = f[1];
      p.from_name = f[2];
      p.to_name = f[5];
      p.from = {v[0], v[1]};
      p.to = {v[2], v[3]};
      p.sea = {v[4], v[5]};
    }
    out.push_back(p);
  }
  return out;
}

}  // namespace wxroute::testing_coast
