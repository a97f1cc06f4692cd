// The run database: every finished trial is committed to SQLite as soon as it is
// done, so a killed run loses at most the trials in flight; --resume skips what is
// there; every CSV and table of a run directory is regenerated from it.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "experiments/results/columns.hpp"

struct sqlite3;

namespace gradcomp {

struct PerSampleRow {
  int mode_order = 0, estimator_order = 0;
  TrialMode mode;
  std::string estimator;
  int sample = 0;
  double before_nT_m = 0, after_nT_m = 0;
};

struct PointRow {
  long long point = 0;
  std::vector<std::string> keys, values;
};

class ResultsDb {
 public:
  // Opens (creating when absent) DIR/results.sqlite. Throws InputError on failure.
  explicit ResultsDb(const std::string& path);
  ~ResultsDb();
  ResultsDb(const ResultsDb&) = delete;
  ResultsDb& operator=(const ResultsDb&) = delete;

  std::optional<std::string> Meta(const std::string& key) const;
  // A meta value that holds JSON (fallback when absent), parsed; InputError naming the
  // database and the key when it is not valid JSON (a damaged or edited database).
  nlohmann::json MetaJson(const std::string& key, const std::string& fallback) const;
  void SetMeta(const std::string& key, const std::string& value);
  void SetPoints(const std::vector<PointRow>& points);
  std::vector<PointRow> Points() const;

  // One transaction: the rows of a trial and its done mark.
  void CommitTrial(long long point, long long repetition, const std::vector<TrialRow>& rows,
                   const std::vector<PerSampleRow>& per_sample);
  std::set<std::pair<long long, long long>> DoneTrials() const;
  // A shard's trials (point, repetition), recorded when the shard starts.
  void SetAssigned(const std::vector<std::pair<long long, long long>>& trials);
  std::set<std::pair<long long, long long>> Assigned() const;
  // Ordered by point, repetition, mode, estimator order.
  std::vector<TrialRow> Trials() const;
  std::vector<PerSampleRow> PerSample() const;

 private:
  void Exec(const char* sql);
  void AddMissingColumns();
  // begin ("BEGIN" or "BEGIN IMMEDIATE"), body, COMMIT; ROLLBACK when body throws.
  template <class F>
  void InTransaction(const char* begin, F&& body);
  sqlite3* db_ = nullptr;
  std::string path_;
};

}  // namespace gradcomp
