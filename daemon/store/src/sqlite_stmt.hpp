// SPDX-License-Identifier: MIT
// Internal to calib_store: one prepared SQLite statement with positional binds, and JSON
// column parsing. Shared by the store's source files.
#pragma once

#include <sqlite3.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "calib/result.hpp"

namespace calib::store::detail {

// One prepared statement; binds by position (1-based), finalizes on destruction.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) { rc_ = sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr); }
  ~Stmt() { sqlite3_finalize(stmt_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  bool ok() const { return rc_ == SQLITE_OK; }
  Stmt& text(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& real(int i, double v) {
    if (std::isfinite(v)) {
      sqlite3_bind_double(stmt_, i, v);
    } else {
      sqlite3_bind_null(stmt_, i);
    }
    return *this;
  }
  Stmt& integer(int i, std::int64_t v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  template <typename T>
  Stmt& opt_integer(int i, const std::optional<T>& v) {
    if (v) {
      sqlite3_bind_int64(stmt_, i, static_cast<std::int64_t>(*v));
    } else {
      sqlite3_bind_null(stmt_, i);
    }
    return *this;
  }
  Stmt& opt_real(int i, const std::optional<double>& v) { return v ? real(i, *v) : null(i); }
  Stmt& null(int i) {
    sqlite3_bind_null(stmt_, i);
    return *this;
  }
  // SQLITE_ROW, SQLITE_DONE or an error code.
  int step() { return rc_ = sqlite3_step(stmt_); }
  Result<void> run() {
    if (!ok()) return error("prepare");
    if (step() != SQLITE_DONE) return error("step");
    return {};
  }
  std::string col_text(int c) const {
    const auto* p = sqlite3_column_text(stmt_, c);
    return p ? std::string(reinterpret_cast<const char*>(p)) : std::string();
  }
  double col_real(int c) const {
    return sqlite3_column_type(stmt_, c) == SQLITE_NULL ? std::numeric_limits<double>::quiet_NaN()
                                                        : sqlite3_column_double(stmt_, c);
  }
  std::int64_t col_int(int c) const { return sqlite3_column_int64(stmt_, c); }
  bool col_null(int c) const { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
  std::unexpected<Error> error(const char* what) const {
    return std::unexpected(Error{ErrorCode::kIo, std::string("sqlite ") + what + ": " + sqlite3_errmsg(db_)});
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  int rc_ = SQLITE_OK;
};

inline Result<nlohmann::json> parse_json(const std::string& text) {
  auto j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return fail(ErrorCode::kCorrupt, "store: unreadable JSON column");
  return j;
}

}  // namespace calib::store::detail
