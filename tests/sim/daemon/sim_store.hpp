// SPDX-License-Identifier: MIT
// Read-only queries of calibd's SQLite database for the daemon sim tests.
#pragma once

#include <sqlite3.h>

#include <string>
#include <vector>

namespace calib::simtest {

// Rows of `sql` on the database at `db_path` (read-only connection, 2 s busy timeout), the
// columns of a row joined by '|' (NULL as "NULL"); no rows when it cannot be opened.
inline std::vector<std::string> query_rows(const std::string& db_path, const std::string& sql) {
  std::vector<std::string> rows;
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    return rows;
  }
  sqlite3_busy_timeout(db, 2000);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr);
  while (st != nullptr && sqlite3_step(st) == SQLITE_ROW) {
    std::string row;
    for (int c = 0; c < sqlite3_column_count(st); ++c) {
      const auto* t = sqlite3_column_text(st, c);
      row += (c > 0 ? "|" : "") + std::string(t != nullptr ? reinterpret_cast<const char*>(t) : "NULL");
    }
    rows.push_back(row);
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return rows;
}

// The rows one a line, for failure messages.
inline std::string joined_rows(const std::vector<std::string>& rows) {
  std::string s;
  for (const auto& r : rows) s += r + "\n";
  return s;
}

}  // namespace calib::simtest
