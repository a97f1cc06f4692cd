#include "experiments/results_db.hpp"

#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <nlohmann/json.hpp>
#include <sqlite3.h>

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
    Exec("CREATE TABLE IF NOT EXISTS trials(point INTEGER, repetition INTEGER, mode_order INTEGER, "
         "estimator_order INTEGER, mode TEXT, estimator TEXT, seed TEXT, samples INTEGER, status TEXT, "
         "message TEXT, iterations INTEGER, evaluations INTEGER, rank INTEGER, solve_s REAL, objective REAL, "
         "comp_percent REAL, before_nT_m REAL, after_nT_m REAL, after_true_nT_m REAL, theta_err REAL, "
         "theta_err_identifiable REAL, crlb_theta REAL, efficiency REAL, achievable_comp_percent REAL, "
         "PRIMARY KEY(point, repetition, mode, estimator))");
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

void ResultsDb::SetMeta(const std::string& key, const std::string& value) {
  Stmt s(db_, "INSERT OR REPLACE INTO meta(key, value) VALUES(?, ?)");
  s.Bind(1, key).Bind(2, value);
  s.Step();
}

void ResultsDb::SetPoints(const std::vector<PointRow>& points) {
  Exec("BEGIN");
  try {
    Stmt s(db_, "INSERT OR REPLACE INTO points(point, keys, vals) VALUES(?, ?, ?)");
    for (const auto& p : points) {
      s.Reset();
      s.Bind(1, p.point).Bind(2, nlohmann::json(p.keys).dump()).Bind(3, nlohmann::json(p.values).dump());
      s.Step();
    }
    Exec("COMMIT");
  } catch (...) {
    Exec("ROLLBACK");
    throw;
  }
}

std::vector<PointRow> ResultsDb::Points() const {
  std::vector<PointRow> out;
  Stmt s(db_, "SELECT point, keys, vals FROM points ORDER BY point");
  while (s.Step()) {
    PointRow p;
    p.point = s.Int(0);
    p.keys = nlohmann::json::parse(s.Text(1)).get<std::vector<std::string>>();
    p.values = nlohmann::json::parse(s.Text(2)).get<std::vector<std::string>>();
    out.push_back(std::move(p));
  }
  return out;
}

void ResultsDb::CommitTrial(long long point, long long repetition, const std::vector<TrialRow>& rows,
                            const std::vector<PerSampleRow>& per_sample) {
  Exec("BEGIN IMMEDIATE");
  try {
    Stmt s(db_,
           "INSERT OR REPLACE INTO trials(point, repetition, mode_order, estimator_order, mode, estimator, seed, "
           "samples, status, message, iterations, evaluations, rank, solve_s, objective, comp_percent, "
           "before_nT_m, after_nT_m, after_true_nT_m, theta_err, theta_err_identifiable, crlb_theta, efficiency, "
           "achievable_comp_percent) VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
    for (const auto& r : rows) {
      s.Reset();
      s.Bind(1, r.point).Bind(2, r.repetition).Bind(3, r.mode_order).Bind(4, r.estimator_order);
      s.Bind(5, r.mode).Bind(6, r.estimator).Bind(7, r.seed).Bind(8, r.samples).Bind(9, r.status);
      s.Bind(10, r.message).Bind(11, r.iterations).Bind(12, r.evaluations).Bind(13, r.rank);
      s.BindReal(14, r.solve_s).BindReal(15, r.objective).BindReal(16, r.comp_percent);
      s.BindReal(17, r.before_nT_m).BindReal(18, r.after_nT_m).BindReal(19, r.after_true_nT_m);
      s.BindReal(20, r.theta_err).BindReal(21, r.theta_err_identifiable).BindReal(22, r.crlb_theta);
      s.BindReal(23, r.efficiency).BindReal(24, r.achievable_comp_percent);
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
    Exec("COMMIT");
  } catch (...) {
    Exec("ROLLBACK");
    throw;
  }
}

std::set<std::pair<long long, long long>> ResultsDb::DoneTrials() const {
  std::set<std::pair<long long, long long>> out;
  Stmt s(db_, "SELECT point, repetition FROM done");
  while (s.Step()) out.emplace(s.Int(0), s.Int(1));
  return out;
}

void ResultsDb::SetAssigned(const std::vector<std::pair<long long, long long>>& trials) {
  Exec("BEGIN");
  try {
    Exec("DELETE FROM assigned");
    Stmt s(db_, "INSERT INTO assigned(point, repetition) VALUES(?, ?)");
    for (const auto& [p, r] : trials) {
      s.Reset();
      s.Bind(1, p).Bind(2, r);
      s.Step();
    }
    Exec("COMMIT");
  } catch (...) {
    Exec("ROLLBACK");
    throw;
  }
}

std::set<std::pair<long long, long long>> ResultsDb::Assigned() const {
  std::set<std::pair<long long, long long>> out;
  Stmt s(db_, "SELECT point, repetition FROM assigned");
  while (s.Step()) out.emplace(s.Int(0), s.Int(1));
  return out;
}

std::vector<TrialRow> ResultsDb::Trials() const {
  std::vector<TrialRow> out;
  Stmt s(db_,
         "SELECT t.point, t.repetition, t.mode_order, t.estimator_order, t.mode, t.estimator, t.seed, t.samples, "
         "t.status, t.message, t.iterations, t.evaluations, t.rank, t.solve_s, t.objective, t.comp_percent, "
         "t.before_nT_m, t.after_nT_m, t.after_true_nT_m, t.theta_err, t.theta_err_identifiable, t.crlb_theta, "
         "t.efficiency, t.achievable_comp_percent FROM trials t "
         "JOIN done d ON d.point = t.point AND d.repetition = t.repetition "
         "ORDER BY t.point, t.repetition, t.mode_order, t.estimator_order");
  while (s.Step()) {
    TrialRow r;
    r.point = s.Int(0), r.repetition = s.Int(1);
    r.mode_order = static_cast<int>(s.Int(2)), r.estimator_order = static_cast<int>(s.Int(3));
    r.mode = s.Text(4), r.estimator = s.Text(5), r.seed = s.Text(6);
    r.samples = s.Int(7), r.status = s.Text(8), r.message = s.Text(9);
    r.iterations = s.Int(10), r.evaluations = s.Int(11), r.rank = static_cast<int>(s.Int(12));
    r.solve_s = s.Real(13), r.objective = s.Real(14), r.comp_percent = s.Real(15);
    r.before_nT_m = s.Real(16), r.after_nT_m = s.Real(17), r.after_true_nT_m = s.Real(18);
    r.theta_err = s.Real(19), r.theta_err_identifiable = s.Real(20);
    r.crlb_theta = s.Real(21), r.efficiency = s.Real(22), r.achievable_comp_percent = s.Real(23);
    out.push_back(std::move(r));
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
    r.mode = s.Text(2), r.estimator = s.Text(3), r.sample = static_cast<int>(s.Int(4));
    r.before_nT_m = s.Real(5), r.after_nT_m = s.Real(6);
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace gradcomp
