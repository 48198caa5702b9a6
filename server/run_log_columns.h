// Internal to the run log (server/run_log*.cc): the one list of columns both backends bind and
// read, and the backends' factories. Adding a column is a row in Columns() (run_log.cc), a
// RunRecord member and a migration step in each backend (run_log_sqlite.cc, run_log_pg.cc).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "server/run_log.h"

namespace wxroute::server::run_log_internal {

// A column value: NULL, an integer (booleans as 0 / 1), a double or text.
using Value = std::variant<std::monostate, int64_t, double, std::string>;

enum class ColumnType { kText, kInteger, kReal, kBool };

struct Column {
  const char* name;
  ColumnType type;
  Value (*get)(const RunRecord&);
  void (*set)(RunRecord&, Value);  // a value of `type`, or std::monostate for NULL
};

// Every column, in the order of INSERT parameters and SELECT results.
const std::vector<Column>& Columns();
// Their names joined with ", ".
const std::string& ColumnList();

constexpr size_t kMaxIdBytes = 128;

// The backends. `location` is what RunLog::path() shows.
StatusOr<std::unique_ptr<RunLog>> OpenSqlite(const std::string& path);
StatusOr<std::unique_ptr<RunLog>> OpenPostgres(const std::string& url, const std::string& redacted,
                                               const std::string& password);

}  // namespace wxroute::server::run_log_internal
