// The run database: every finished trial is committed to SQLite as soon as it is
// done, so a killed run loses at most the trials in flight; --resume skips what is
// there; every CSV and table of a run directory is regenerated from it.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

struct sqlite3;

namespace gradcomp {

struct TrialRow {
  long long point = 0, repetition = 0;
  int mode_order = 0, estimator_order = 0;
  std::string mode, estimator, seed, status, message;
  long long samples = 0, iterations = 0, evaluations = 0;
  int rank = -1;
  double solve_s = 0, objective = 0, comp_percent = 0, before_nT_m = 0, after_nT_m = 0,
         after_true_nT_m = 0, theta_err = 0, theta_err_identifiable = 0;
  // Cramer-Rao bound of theta_err_identifiable (relative RMS), CRLB / MSE on the
  // identifiable subspace, and the mode's best comp_percent on the test set.
  double crlb_theta = 0, efficiency = 0, achievable_comp_percent = 0;
};

struct PerSampleRow {
  int mode_order = 0, estimator_order = 0;
  std::string mode, estimator;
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
  sqlite3* db_ = nullptr;
  std::string path_;
};

}  // namespace gradcomp
