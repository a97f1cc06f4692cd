// A statement run on a run directory's database, as a damaged or hand-edited file
// would hold it (tests that check how gradcomp reads such a database).
#pragma once

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <string>

namespace gradcomp::test {

inline void ExecSql(const std::string& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db_path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(db);
}

}  // namespace gradcomp::test
