#include "experiments/results/results_db.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <nlohmann/json.hpp>
#include <sqlite3.h>
#include <type_traits>
#include <variant>

#include "model/common.hpp"

namespace gradcomp {

namespace {

class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK)
      throw std::runtime_error(fmt::format("sqlite prepare: {}", sqlite3_errmsg(db)));
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  Stmt& Bind(int i, long long v) { sqlite3_bind_int64(s_, i, v); return *this; }
  Stmt& Bind(int i, int v) { return Bind(i, static_cast<long long>(v)); }
  Stmt& Bind(int i, TrialMode v) { return Bind(i, ToString(v)); }
  Stmt& Bind(int i, SolveStatus v) { return Bind(i, std::string(ToString(v))); }
  Stmt& Bind(int i, const std::string& v) {
    sqlite3_bind_text(s_, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  // NaN is stored as NULL (SQLite has no NaN) and read back as NaN.
  Stmt& BindReal(int i, double v) {
    if (std::isnan(v)) sqlite3_bind_null(s_, i);
    else sqlite3_bind_double(s_, i, v);
    return *this;
  }
  bool Step() {
    const int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw std::runtime_error(fmt::format("sqlite step: {}", sqlite3_errmsg(db_)));
  }
  void Reset() { sqlite3_reset(s_); sqlite3_clear_bindings(s_); }
  long long Int(int c) { return sqlite3_column_int64(s_, c); }
  double Real(int c) {
    if (sqlite3_column_type(s_, c) == SQLITE_NULL) return std::numeric_limits<double>::quiet_NaN();
    return sqlite3_column_double(s_, c);
  }
  std::string Text(int c) {
    const unsigned char* t = sqlite3_column_text(s_, c);
    return t ? reinterpret_cast<const char*>(t) : "";
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

const char* SqlType(ColumnType t) {
  return t == ColumnType::kInteger ? "INTEGER" : t == ColumnType::kReal ? "REAL" : "TEXT";
}

// The trials table, its insert and its select, from the column table.
std::string TrialsSchema() {
  std::string sql = "CREATE TABLE IF NOT EXISTS trials(";
  for (const auto& c : TrialColumns()) {
    if (!c.stored()) continue;
    sql += fmt::format("{} {}, ", c.name, SqlType(c.type));
  }
  return sql + "PRIMARY KEY(point, repetition, mode, estimator))";
}

std::vector<const ResultColumn*> StoredColumns() {
  std::vector<const ResultColumn*> out;
  for (const auto& c : TrialColumns())
    if (c.stored()) out.push_back(&c);
  return out;
}

std::string TrialsInsert() {
  std::vector<std::string> names, marks;
  for (const ResultColumn* c : StoredColumns()) names.push_back(c->name), marks.push_back("?");
  return fmt::format("INSERT OR REPLACE INTO trials({}) VALUES({})", fmt::join(names, ", "), fmt::join(marks, ","));
}

std::string TrialsSelect() {
  std::vector<std::string> names;
  for (const ResultColumn* c : StoredColumns()) names.push_back(std::string("t.") + c->name);
  return fmt::format("SELECT {} FROM trials t JOIN done d ON d.point = t.point AND d.repetition = t.repetition "
                     "ORDER BY t.point, t.repetition, t.mode_order, t.estimator_order",
                     fmt::join(names, ", "));
}

void BindRow(Stmt& s, const TrialRow& r) {
  int i = 1;
  for (const ResultColumn* c : StoredColumns()) {
    std::visit(
        [&](auto f) {
          if constexpr (std::is_same_v<decltype(f), double TrialRow::*>) s.BindReal(i, r.*f);
          else if constexpr (std::is_same_v<decltype(f), bool (TrialRow::*)() const>) {}  // not stored
          else s.Bind(i, r.*f);
        },
        c->field);
    ++i;
  }
}

void ReadRow(Stmt& s, TrialRow& r) {
  int i = 0;
  for (const ResultColumn* c : StoredColumns()) {
    std::visit(
        [&](auto f) {
          using F = decltype(f);
          if constexpr (std::is_same_v<F, long long TrialRow::*>) r.*f = s.Int(i);
          else if constexpr (std::is_same_v<F, int TrialRow::*>) r.*f = static_cast<int>(s.Int(i));
          else if constexpr (std::is_same_v<F, double TrialRow::*>) r.*f = s.Real(i);
          else if constexpr (std::is_same_v<F, std::string TrialRow::*>) r.*f = s.Text(i);
          else if constexpr (std::is_same_v<F, TrialMode TrialRow::*>) r.*f = TrialModeFromString(s.Text(i));
          else if constexpr (std::is_same_v<F, SolveStatus TrialRow::*>) r.*f = SolveStatusFromString(s.Text(i));
        },
        c->field);
    ++i;
  }
}

}  // namespace

ResultsDb::ResultsDb(const std::string& path) : path_(path) {
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw InputError(fmt::format("{}: cannot open the run database: {}", path, msg));
  }
  sqlite3_busy_timeout(db_, 5000);
  try {
    Exec("PRAGMA journal_mode=WAL");
    Exec("PRAGMA synchronous=NORMAL");
    Exec("CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT)");
    Exec("CREATE TABLE IF NOT EXISTS points(point INTEGER PRIMARY KEY, keys TEXT, vals TEXT)");
    Exec("CREATE TABLE IF NOT EXISTS assigned(point INTEGER, repetition INTEGER, PRIMARY KEY(point, repetition))");
    Exec("CREATE TABLE IF NOT EXISTS done(point INTEGER, repetition INTEGER, PRIMARY KEY(point, repetition))");
    Exec(TrialsSchema().c_str());
    AddMissingColumns();
    Exec("CREATE TABLE IF NOT EXISTS per_sample(mode_order INTEGER, estimator_order INTEGER, mode TEXT, "
         "estimator TEXT, sample INTEGER, before_nT_m REAL, after_nT_m REAL, "
         "PRIMARY KEY(mode, estimator, sample))");
  } catch (const std::exception& e) {
    sqlite3_close(db_);
    db_ = nullptr;
    throw InputError(fmt::format("{}: not a gradcomp run database: {}", path, e.what()));
  }
}

ResultsDb::~ResultsDb() { sqlite3_close(db_); }

// A database written before a column existed gains it, empty (NULL: NaN when read).
void ResultsDb::AddMissingColumns() {
  std::vector<std::string> have;
  {
    Stmt s(db_, "PRAGMA table_info(trials)");
    while (s.Step()) have.push_back(s.Text(1));
  }
  for (const ResultColumn* c : StoredColumns()) {
    if (std::find(have.begin(), have.end(), c->name) != have.end()) continue;
    Exec(fmt::format("ALTER TABLE trials ADD COLUMN {} {}", c->name, SqlType(c->type)).c_str());
  }
}

template <class F>
void ResultsDb::InTransaction(const char* begin, F&& body) {
  Exec(begin);
  try {
    body();
    Exec("COMMIT");
  } catch (...) {
    Exec("ROLLBACK");
    throw;
  }
}

void ResultsDb::Exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    throw std::runtime_error(fmt::format("{}: sqlite: {}", path_, msg));
  }
}

std::optional<std::string> ResultsDb::Meta(const std::string& key) const {
  Stmt s(db_, "SELECT value FROM meta WHERE key = ?");
  s.Bind(1, key);
  if (s.Step()) return s.Text(0);
  return std::nullopt;
}

namespace {
// Stored JSON, parsed: InputError naming the database and what holds it otherwise.
nlohmann::json ParseStored(const std::string& text, const std::string& db, const std::string& where) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    throw InputError(fmt::format("{}: {} is not valid JSON: the database is damaged or was edited; expected a "
                                 "run's results.sqlite as gradcomp writes it",
                                 db, where));
  }
}

// Stored JSON that must be a list of strings (a point's keys and values).
std::vector<std::string> ParseStoredStrings(const std::string& text, const std::string& db, const std::string& where) {
  const nlohmann::json j = ParseStored(text, db, where);
  std::vector<std::string> out;
  if (j.is_array())
    for (const auto& v : j) {
      if (!v.is_string()) break;
      out.push_back(v.get<std::string>());
    }
  if (!j.is_array() || out.size() != j.size())
    throw InputError(fmt::format("{}: {} is not a list of strings: the database is damaged or was edited; expected "
                                 "a run's results.sqlite as gradcomp writes it",
                                 db, where));
  return out;
}
}  // namespace

nlohmann::json ResultsDb::MetaJson(const std::string& key, const std::string& fallback) const {
  return ParseStored(Meta(key).value_or(fallback), path_, fmt::format("meta '{}'", key));
}

void ResultsDb::SetMeta(const std::string& key, const std::string& value) {
  Stmt s(db_, "INSERT OR REPLACE INTO meta(key, value) VALUES(?, ?)");
  s.Bind(1, key).Bind(2, value);
  s.Step();
}

void ResultsDb::SetPoints(const std::vector<PointRow>& points) {
  InTransaction("BEGIN", [&] {
    Stmt s(db_, "INSERT OR REPLACE INTO points(point, keys, vals) VALUES(?, ?, ?)");
    for (const auto& p : points) {
      s.Reset();
      s.Bind(1, p.point).Bind(2, nlohmann::json(p.keys).dump()).Bind(3, nlohmann::json(p.values).dump());
      s.Step();
    }
  });
}

std::vector<PointRow> ResultsDb::Points() const {
  std::vector<PointRow> out;
  Stmt s(db_, "SELECT point, keys, vals FROM points ORDER BY point");
  while (s.Step()) {
    PointRow p;
    p.point = s.Int(0);
    p.keys = ParseStoredStrings(s.Text(1), path_, fmt::format("point {}'s keys", p.point));
    p.values = ParseStoredStrings(s.Text(2), path_, fmt::format("point {}'s values", p.point));
    out.push_back(std::move(p));
  }
  return out;
}

void ResultsDb::CommitTrial(long long point, long long repetition, const std::vector<TrialRow>& rows,
                            const std::vector<PerSampleRow>& per_sample) {
  InTransaction("BEGIN IMMEDIATE", [&] {
    Stmt s(db_, TrialsInsert().c_str());
    for (const auto& r : rows) {
      s.Reset();
      BindRow(s, r);
      s.Step();
    }
    Stmt p(db_,
           "INSERT OR REPLACE INTO per_sample(mode_order, estimator_order, mode, estimator, sample, before_nT_m, "
           "after_nT_m) VALUES(?,?,?,?,?,?,?)");
    for (const auto& r : per_sample) {
      p.Reset();
      p.Bind(1, r.mode_order).Bind(2, r.estimator_order).Bind(3, r.mode).Bind(4, r.estimator).Bind(5, r.sample);
      p.BindReal(6, r.before_nT_m).BindReal(7, r.after_nT_m);
      p.Step();
    }
    Stmt d(db_, "INSERT OR REPLACE INTO done(point, repetition) VALUES(?, ?)");
    d.Bind(1, point).Bind(2, repetition);
    d.Step();
  });
}

namespace {

// The (point, repetition) pairs of a table.
std::set<std::pair<long long, long long>> TrialPairs(sqlite3* db, const char* sql) {
  std::set<std::pair<long long, long long>> out;
  Stmt s(db, sql);
  while (s.Step()) out.emplace(s.Int(0), s.Int(1));
  return out;
}

}  // namespace

std::set<std::pair<long long, long long>> ResultsDb::DoneTrials() const {
  return TrialPairs(db_, "SELECT point, repetition FROM done");
}

void ResultsDb::SetAssigned(const std::vector<std::pair<long long, long long>>& trials) {
  InTransaction("BEGIN", [&] {
    Exec("DELETE FROM assigned");
    Stmt s(db_, "INSERT INTO assigned(point, repetition) VALUES(?, ?)");
    for (const auto& [p, r] : trials) {
      s.Reset();
      s.Bind(1, p).Bind(2, r);
      s.Step();
    }
  });
}

std::set<std::pair<long long, long long>> ResultsDb::Assigned() const {
  return TrialPairs(db_, "SELECT point, repetition FROM assigned");
}

std::vector<TrialRow> ResultsDb::Trials() const {
  std::vector<TrialRow> out;
  Stmt s(db_, TrialsSelect().c_str());
  while (s.Step()) {
    out.emplace_back();
    try {
      ReadRow(s, out.back());
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: table trials: {}", path_, e.what()));
    }
  }
  return out;
}

std::vector<PerSampleRow> ResultsDb::PerSample() const {
  std::vector<PerSampleRow> out;
  Stmt s(db_,
         "SELECT mode_order, estimator_order, mode, estimator, sample, before_nT_m, after_nT_m FROM per_sample "
         "ORDER BY mode_order, estimator_order, sample");
  while (s.Step()) {
    PerSampleRow r;
    r.mode_order = static_cast<int>(s.Int(0)), r.estimator_order = static_cast<int>(s.Int(1));
    r.mode = TrialModeFromString(s.Text(2)), r.estimator = s.Text(3), r.sample = static_cast<int>(s.Int(4));
    r.before_nT_m = s.Real(5), r.after_nT_m = s.Real(6);
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace gradcomp
