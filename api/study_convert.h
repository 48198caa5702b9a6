// wxroute.v1 study messages <-> the core's study types, shared by the server and the CLI.
#pragma once

#include <string>
#include <vector>

#include "api/json.h"  // ProtoToJson, JsonToProto (the study adapters use them)
#include "core/common/status.h"
#include "core/study/study.h"
#include "core/study/study_ensemble.h"
#include "core/study/study_stats.h"
#include "wxroute/v1/routing.pb.h"

namespace wxroute::api {

// The core spec of a request's spec, normalised; InvalidArgument naming the field (then
// ValidateStudySpec's checks with `limits`).
StatusOr<StudySpec> StudySpecFromProto(const v1::StudySpec& in, const StudyLimits& limits);
void StudySpecToProto(const StudySpec& spec, v1::StudySpec* out);
// A spec as the study stores keep it (StudyRow::spec_json), converted but not checked: a
// store may hold what an older version accepted. Check it before running it.
StatusOr<StudySpec> StudySpecFromStoredJson(const std::string& json);
// ValidateStudySpec without the solve limit (checked when the study was created), as
// FailedPrecondition saying the stored study is not run.
Status CheckStoredStudySpec(const StudySpec& spec);

void StudySampleToProto(const StudySpec& spec, const StudySample& sample, v1::StudySample* out);
StudySample StudySampleFromProto(const v1::StudySample& in);

// `full`: also the per-departure table.
void StudyStatisticsToProto(const StudyStatistics& stats, bool full, v1::StudyStatistics* out);

// An ensemble study's statistics; `full`: every departure's row, else the first 20 of each
// ranking and their rows.
void EnsembleStatisticsToProto(const EnsembleStudyStatistics& stats, bool full,
                               v1::EnsembleStudyStatistics* out);

}  // namespace wxroute::api
