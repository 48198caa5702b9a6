// Weather datasets: one or more files (wind, waves and currents may come from separate files
// with their own grids and steps) described by a small JSON manifest:
//
//   {
//     "id": "tahiti-2000-07",
//     "description": "ERA-Interim wind and waves around Tahiti, July 2000",
//     "licence": "...", "attribution": "...",
//     "files": [ {"path": "erainterim_wind_2000-07_tahiti.nc", "sha256": "9f2c..."}, ... ]
//   }
//
// An ensemble (docs/ensembles.md, "Ensemble datasets") is a GRIB file whose messages carry
// member numbers (`number` / `perturbationNumber`: every member found becomes one), a NetCDF file
// with a member dimension (`number`, `realization`, `ensemble`: core/weather/netcdf_reader.h), or
// a manifest with "members": one entry per member, each with its own files (per-member files),
// or with none to read that member from the top-level files' member-keyed parts:
//
//     "members": [ {"number": 0, "label": "control", "files": [{"path": "gec00.grib2"}]},
//                  {"number": 1, "files": [{"path": "gep01.grib2"}]}, ... ]
//
// The top-level "files" (may then be empty) are shared by every member: a file without member
// keys (waves, currents, a deterministic wind) serves them all, a member-keyed GRIB or NetCDF
// file gives each member its own part.
//
// File paths are relative to the manifest's folder and may not leave it (no absolute paths, no
// "..", no links out). A "sha256" given in the manifest is checked; every file's SHA-256 is kept
// for provenance either way. Formats are sniffed from the first bytes (GRIB, NetCDF classic,
// NetCDF-4/HDF5), never from the file name. Datasets are immutable after loading and safe to
// share between threads.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/common/status.h"
#include "core/weather/gridded_weather.h"
#include "core/weather/weather_fields.h"

namespace wxroute {

struct DatasetFileEntry {
  std::string path;    // as written in the manifest
  std::string sha256;  // lower-case hex, or empty when the manifest gives none
};

// At most this many members in one dataset (GEFS has 31, ECMWF ENS 51).
inline constexpr int kMaxDatasetMembers = 200;

struct DatasetMemberEntry {
  int number = 0;                       // 0 the control; unique, 0..999
  std::string label;                    // default "control" for 0, "member N" otherwise
  std::vector<DatasetFileEntry> files;  // its own files (may be empty: see above)
};

struct DatasetManifest {
  std::string id;
  std::string description;
  std::string licence;
  std::string attribution;
  std::vector<DatasetFileEntry> files;
  // Optional "version": the version an alias names (a refreshed forecast's <alias>-YYYYMMDDHH);
  // empty when the manifest gives none.
  std::string version;
  // Optional "members" (an ensemble given member by member); empty otherwise.
  std::vector<DatasetMemberEntry> members;
};

// Parses and validates a manifest's JSON text (`source` names it in messages): id made of
// letters, digits, '-', '_' (1-64 characters), at least one file, relative paths inside the
// manifest's folder, sha256 of 64 hex digits when present; members (when given) 1 to
// kMaxDatasetMembers, numbers unique in 0..999, each member with files or top-level files to read
// it from. Pure; used by the fuzz target.
StatusOr<DatasetManifest> ParseDatasetManifest(std::string_view json_text, std::string_view source);

// What one loaded file contributed.
struct DatasetFile {
  std::string path;  // resolved
  std::string sha256;
  std::string format;
  std::vector<std::string> fields;  // "wind", "waves", "currents"
  std::vector<std::string> notes;
  std::vector<VariableChoice> choices;  // which variable serves which component, and why
};

// A summary of one field for listings.
struct FieldSummary {
  std::string kind;  // "wind", "waves", "currents"
  LatLonGrid grid;
  size_t steps = 0;
  double begin_hours = 0, end_hours = 0;
  double step_hours = 0;  // 0 when there is one step or the steps are irregular
};

// One member of an ensemble dataset.
struct DatasetMember {
  int number = 0;
  std::string label;
  std::shared_ptr<const GriddedWeather> weather;
};

class Dataset {
 public:
  // Loads the manifest at `manifest_path` and every file it lists.
  static StatusOr<std::shared_ptr<const Dataset>> FromManifest(const std::string& manifest_path);
  // A dataset of files given directly (id "files:<first file name>").
  static StatusOr<std::shared_ptr<const Dataset>> FromFiles(const std::vector<std::string>& paths);

  const DatasetManifest& manifest() const { return manifest_; }
  const std::vector<DatasetFile>& files() const { return files_; }
  std::vector<FieldSummary> Summaries() const;
  // The weather; for an ensemble, the control's (the lowest member number).
  std::shared_ptr<const GriddedWeather> weather() const { return weather_; }
  // An ensemble's members by number (control first); empty for a deterministic dataset.
  const std::vector<DatasetMember>& members() const { return members_; }
  // Approximate bytes held by the fields.
  size_t MemoryBytes() const { return bytes_; }

 private:
  // Every file hashed, sniffed and its members listed once; a deterministic dataset is read as
  // one member without a number.
  static StatusOr<std::shared_ptr<const Dataset>> Load(
      DatasetManifest manifest, std::vector<std::string> shared_paths,
      std::vector<std::vector<std::string>> member_paths);
  DatasetManifest manifest_;
  std::vector<DatasetFile> files_;
  std::vector<FieldSummary> summaries_;
  std::shared_ptr<const GriddedWeather> weather_;
  std::vector<DatasetMember> members_;
  size_t bytes_ = 0;
};

// The paths of the manifests in <data_dir>/weather: its regular files named *.json, sorted by
// path; empty when the folder cannot be read. The one scan of the folder, used by
// ListDatasetManifests and by the server's dataset cache.
std::vector<std::string> DatasetManifestPaths(const std::string& data_dir);

// The manifests in <data_dir>/weather/*.json (DatasetManifestPaths), by id (not loaded).
StatusOr<std::vector<std::pair<DatasetManifest, std::string>>> ListDatasetManifests(
    const std::string& data_dir);

// An id names <data_dir>/weather/<id>.json (unknown ids are NotFound listing the known ones); a
// path ending in .json is a manifest; anything else is one or more weather files separated by
// commas.
StatusOr<std::shared_ptr<const Dataset>> LoadDataset(const std::string& id_or_path,
                                                     const std::string& data_dir);

// For WarmGribLibrary at a server's start-up: the first GRIB file (sniffed) of each manifest in
// <data_dir>/weather, in manifest order, at most 64; manifests that do not parse and files that
// cannot be read are left out (loading them reports why).
std::vector<std::string> GribFilesToWarm(const std::string& data_dir);

// Reads one weather file of any supported format (sniffed from its first bytes).
StatusOr<WeatherFileContents> ReadWeatherFile(const std::string& path);

// SHA-256 of a file, lower-case hex.
StatusOr<std::string> Sha256OfFile(const std::string& path);

// Joins two fields of the same kind, grid and components along time (steps must not repeat).
StatusOr<GriddedField> MergeAlongTime(const GriddedField& a, const GriddedField& b);

}  // namespace wxroute
