// Inventories of forecast files, which say where each GRIB message lies, so that a download can
// fetch only the messages a request needs with HTTP Range requests (docs/forecast-download.md).
//
// NOAA (.idx, as wgrib2 writes it, one line per message):
//   585:418245137:d=2025080100:UGRD:10 m above ground:anl:
//   588:422898981:d=2025080100:UGRD:10 m above ground:7 hour fcst:ENS=+1
// record number (a sub-message of a multi-field message is "N.M" and shares its offset), byte
// offset, reference time, variable, level, forecast ("anl", "N hour fcst", "A-B hour acc fcst",
// ...), and for ensembles the member ("ENS=low-res ctl", "ENS=+1", "ens mean"). A message ends
// where the next offset starts; the last one at the end of the file (length unknown: -1).
//
// ECMWF open data (.index, JSON lines):
//   {"date": "20250301", "time": "0000", "step": "6", "levtype": "sfc", "param": "10u",
//    "number": "3", "_offset": 23748566, "_length": 746311, ...}
// (an ENS control forecast, "type": "cf", has no "number": it is member 0).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/string_view.h"
#include "core/common/status.h"

namespace wxroute::fetch {

enum class InventoryFormat { kNoaaIdx, kEcmwfIndex };

struct InventoryMessage {
  std::string record;    // NOAA record number ("585", "12.2"); ECMWF: the line number
  int64_t offset = 0;    // first byte in the file
  int64_t length = -1;   // bytes; -1 for NOAA's last message (up to the end of the file)
  std::string date;      // reference time: NOAA "2025080100"; ECMWF "20250301" + time "0000"
  std::string variable;  // NOAA "UGRD"; ECMWF "10u"
  std::string level;     // NOAA "10 m above ground"; ECMWF levtype "sfc" (+ "/levelist")
  std::string forecast;  // NOAA "7 hour fcst"; ECMWF step "6" or "0-6"
  std::optional<int> step_hours;     // the forecast's end in hours, when it names one (anl: 0)
  std::string member;                // NOAA "ENS=+1" text or ""; ECMWF "number" or ""
  std::optional<int> member_number;  // 0 for a control, N for "+N" / number N; none for a mean
  int line = 0;                      // 1-based line in the inventory
};

StatusOr<std::vector<InventoryMessage>> ParseNoaaIdx(absl::string_view text,
                                                     absl::string_view source);
StatusOr<std::vector<InventoryMessage>> ParseEcmwfIndex(absl::string_view text,
                                                        absl::string_view source);
StatusOr<std::vector<InventoryMessage>> ParseInventory(InventoryFormat format,
                                                       absl::string_view text,
                                                       absl::string_view source);

// One wanted variable: NOAA "UGRD" at "10 m above ground"; ECMWF "10u" at "sfc". An empty level
// matches any level.
struct VariableWanted {
  std::string variable;
  std::string level;
};

struct Selection {
  std::vector<VariableWanted> variables;
  std::optional<int> step_hours;  // only messages of this step (none: any)
  std::vector<int> members;       // only these ensemble members (empty: any)
};

// The messages matching `selection`, in file order. NotFound names each wanted variable that
// has no message, with the variables the inventory does hold.
StatusOr<std::vector<InventoryMessage>> SelectMessages(
    const std::vector<InventoryMessage>& messages, const Selection& selection,
    absl::string_view source);

// A byte range of a file: [offset, offset + length), or to the end of the file when length is -1.
struct ByteRange {
  int64_t offset = 0;
  int64_t length = -1;
  std::vector<InventoryMessage> messages;  // in order, back to back
  std::string HeaderValue() const;         // "bytes=A-B" or "bytes=A-"
};

// Joins messages that are back to back in the file into one range each (fewer requests).
std::vector<ByteRange> MergeRanges(std::vector<InventoryMessage> messages);

}  // namespace wxroute::fetch
