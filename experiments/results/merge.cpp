#include "experiments/results/merge.hpp"

#include <filesystem>
#include <fmt/format.h>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <toml++/toml.h>
#include <utility>

#include "experiments/config/config.hpp"
#include "experiments/results/output_guard.hpp"
#include "experiments/results/run_dir.hpp"
#include "experiments/results/shard.hpp"
#include "experiments/results/tables.hpp"
#include "experiments/results/results_db.hpp"
#include "model/io/atomic_file.hpp"
#include "model/common.hpp"

namespace gradcomp {

namespace fs = std::filesystem;

namespace {

using TrialKey = std::pair<long long, long long>;

struct Shard {
  std::string dir;
  std::unique_ptr<DirLock> lock;
  std::unique_ptr<ResultsDb> db;
  ShardSpec spec;
  std::string experiment, version, git_commit, backends, start_time, host, file;
  std::set<TrialKey> assigned, done;
};

std::string TrialsText(const std::set<TrialKey>& trials, std::size_t at_most = 4) {
  std::vector<std::string> parts;
  for (const auto& [p, r] : trials) {
    if (parts.size() == at_most) {
      parts.push_back(fmt::format("... ({} in all)", trials.size()));
      break;
    }
    parts.push_back(fmt::format("point {} repetition {}", p, r));
  }
  return fmt::format("{}", fmt::join(parts, ", "));
}

// Removes SQLite's side files of the database at path, and the database itself when
// `database` is set.
void RemoveDatabaseFiles(const std::string& path, bool database = true) {
  std::error_code ec;
  for (const char* suffix : {"-wal", "-shm", "-journal"}) fs::remove(path + suffix, ec);
  if (database) fs::remove(path, ec);
}

}  // namespace

MergeReport MergeShards(const std::vector<std::string>& dirs, const std::string& out_dir) {
  if (dirs.empty()) throw InputError("gradcomp merge: no shard directories given");
  std::vector<std::string> problems;
  std::vector<Shard> shards;
  std::error_code ec;
  std::map<std::string, std::string> seen;  // canonical path -> as given
  for (const auto& dir : dirs) {
    const std::string canonical = fs::weakly_canonical(dir, ec).string();
    if (auto it = seen.find(canonical); it != seen.end()) {
      problems.push_back(fmt::format("{}: given twice ({} is the same directory)", dir, it->second));
      continue;
    }
    seen.emplace(canonical, dir);
    const std::string path = dir + "/results.sqlite";
    if (!fs::is_regular_file(path, ec)) {
      problems.push_back(fmt::format("{}: no run database (results.sqlite) here; not a shard directory", dir));
      continue;
    }
    if (fs::exists(out_dir, ec) && fs::equivalent(dir, out_dir, ec)) {
      problems.push_back(fmt::format("{}: is also the --out directory; merge into another directory", dir));
      continue;
    }
    try {  // no output file may be one of this shard's files, by any path or link
      std::vector<NamedPath> inputs;
      for (const auto& f : RunDirectoryFiles(dir)) inputs.push_back({"a file of shard", f});
      for (const auto& f : RunDirectoryFiles(out_dir)) RefuseOverwrite({"--out", f}, inputs);
    } catch (const InputError& e) {
      problems.push_back(e.what());
      continue;
    }
    Shard s;
    s.dir = dir;
    try {
      s.lock = std::make_unique<DirLock>(dir);  // a shard still running holds it
    } catch (const InputError&) {
      problems.push_back(fmt::format("{}: a gradcomp process is still using it (is the shard still running?)", dir));
      continue;
    }
    s.db = std::make_unique<ResultsDb>(path);
    const auto experiment = s.db->Meta(meta::kExperiment);
    if (!experiment) {
      problems.push_back(fmt::format("{}: the run database holds no run (the shard never started)", dir));
      continue;
    }
    const auto shard_text = s.db->Meta(meta::kShard);
    if (!shard_text) {
      problems.push_back(fmt::format("{}: {}; only the shards of `gradcomp run --shard I/N` can be merged", dir,
                                     s.db->Meta(meta::kMergedFrom) ? "holds a merge" : "holds a run without --shard"));
      continue;
    }
    s.spec = ParseShard(*shard_text, dir + ": shard");
    s.experiment = *experiment;
    s.version = s.db->Meta(meta::kVersion).value_or("?");
    s.git_commit = s.db->Meta(meta::kGitCommit).value_or("?");
    s.backends = s.db->Meta(meta::kBackends).value_or("?");
    s.start_time = s.db->Meta(meta::kStartTime).value_or("");
    s.host = s.db->Meta(meta::kHost).value_or("");
    s.file = s.db->Meta(meta::kExperimentFile).value_or("EXPERIMENT.toml");
    s.assigned = s.db->Assigned();
    s.done = s.db->DoneTrials();
    shards.push_back(std::move(s));
  }

  // One experiment, one version, one N.
  if (!shards.empty()) {
    const Shard& first = shards.front();
    for (std::size_t i = 1; i < shards.size(); ++i) {
      const Shard& s = shards[i];
      if (s.experiment != first.experiment)
        problems.push_back(fmt::format("{}: a shard of a different experiment than {} ('{}' vs '{}', or the "
                                       "same name with other settings)",
                                       s.dir, first.dir, s.db->Meta(meta::kName).value_or("?"),
                                       first.db->Meta(meta::kName).value_or("?")));
      else if (s.version != first.version || s.git_commit != first.git_commit)
        problems.push_back(fmt::format("{}: made by gradcomp {} (commit {}), but {} by gradcomp {} (commit {}); "
                                       "every shard must come from one version",
                                       s.dir, s.version, s.git_commit.empty() ? "unknown" : s.git_commit, first.dir,
                                       first.version, first.git_commit.empty() ? "unknown" : first.git_commit));
      else if (s.backends != first.backends)
        problems.push_back(fmt::format("{}: made with other back-end library versions than {} ({} vs {})", s.dir,
                                       first.dir, s.backends, first.backends));
      if (s.spec.count != first.spec.count)
        problems.push_back(fmt::format("{}: shard {} of a split into {}, but {} is shard {} of {}", s.dir,
                                       s.spec.Text(), s.spec.count, first.dir, first.spec.Text(), first.spec.count));
    }
  }
  if (!problems.empty())
    throw InputError(fmt::format("gradcomp merge: refused:\n  {}", fmt::join(problems, "\n  ")));

  // Every shard once, each complete; together every trial once.
  const Shard& first = shards.front();
  const int n = first.spec.count;
  std::map<int, std::vector<const Shard*>> by_index;
  for (const auto& s : shards) by_index[s.spec.index].push_back(&s);
  std::vector<std::string> missing;
  for (int i = 1; i <= n; ++i) {
    auto it = by_index.find(i);
    if (it == by_index.end()) {
      missing.push_back(fmt::format("{}/{}", i, n));
    } else if (it->second.size() > 1) {
      std::vector<std::string> where;
      for (const Shard* s : it->second) where.push_back(s->dir);
      problems.push_back(fmt::format("shard {}/{} given {} times: {}", i, n, it->second.size(), fmt::join(where, ", ")));
    }
  }
  if (!missing.empty())
    problems.push_back(fmt::format("shard(s) missing: {} (run `gradcomp run {} --shard I/{} --out DIR` for each)",
                                   fmt::join(missing, ", "), first.file, n));
  for (const auto& s : shards) {
    std::set<TrialKey> left;
    for (const auto& t : s.assigned)
      if (!s.done.count(t)) left.insert(t);
    if (!left.empty())
      problems.push_back(fmt::format("{} (shard {}): {} of {} trials not done ({}); finish it with `gradcomp run {} "
                                     "--shard {} --out {} --resume`",
                                     s.dir, s.spec.Text(), left.size(), s.assigned.size(), TrialsText(left), s.file,
                                     s.spec.Text(), s.dir));
  }
  if (!problems.empty())
    throw InputError(fmt::format("gradcomp merge: refused:\n  {}", fmt::join(problems, "\n  ")));

  // The plan must cover the experiment exactly (it does when the shards are one split).
  ExperimentConfig cfg;
  try {
    cfg = ParseExperiment(toml::parse(first.experiment), first.dir + "/results.sqlite (experiment)");
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}/results.sqlite: the recorded experiment does not parse: {}", first.dir,
                                 e.description()));
  }
  const std::vector<PointRow> points = first.db->Points();
  std::set<TrialKey> expected;
  for (const auto& p : points)
    for (long long r = 0; r < cfg.repetitions; ++r) expected.emplace(p.point, r);
  std::map<TrialKey, const Shard*> owner;
  for (const auto& s : shards)
    for (const auto& t : s.assigned) {
      auto [it, fresh] = owner.emplace(t, &s);
      if (!fresh)
        problems.push_back(fmt::format("point {} repetition {} is in both {} and {}", t.first, t.second,
                                       it->second->dir, s.dir));
    }
  std::set<TrialKey> uncovered;
  for (const auto& t : expected)
    if (!owner.count(t)) uncovered.insert(t);
  if (!uncovered.empty())
    problems.push_back(fmt::format("no shard holds {}", TrialsText(uncovered)));
  if (!problems.empty())
    throw InputError(fmt::format("gradcomp merge: refused:\n  {}", fmt::join(problems, "\n  ")));

  // The output: refuse to replace anything but an earlier merge.
  PrepareOutputDirectory(out_dir);
  DirLock lock(out_dir);
  const std::string db_path = out_dir + "/results.sqlite";
  if (fs::exists(db_path, ec)) {
    bool is_merge = false;
    {
      ResultsDb old(db_path);
      is_merge = !old.Meta(meta::kExperiment) || old.Meta(meta::kMergedFrom).has_value();
    }
    if (!is_merge)
      throw InputError(fmt::format("{}: holds a run that is not a merge; choose another --out", out_dir));
  }

  const std::string tmp_path = out_dir + "/.results.sqlite.merging";
  RemoveDatabaseFiles(tmp_path);
  long long merged = 0;
  try {
    ResultsDb out(tmp_path);
    nlohmann::json from = nlohmann::json::array();
    std::string start = first.start_time;
    for (int i = 1; i <= n; ++i) {
      const Shard& s = *by_index.at(i).front();
      from.push_back({{"shard", s.spec.Text()},
                      {"dir", s.dir},
                      {"host", s.host},
                      {"start_time", s.start_time},
                      {"trials", s.assigned.size()}});
      if (!s.start_time.empty() && (start.empty() || s.start_time < start)) start = s.start_time;
    }
    out.SetMeta(meta::kVersion, first.version);
    out.SetMeta(meta::kGitCommit, first.git_commit);
    out.SetMeta(meta::kBackends, first.backends);
    out.SetMeta(meta::kStartTime, start);
    out.SetMeta(meta::kTrialsTotal, std::to_string(expected.size()));
    out.SetMeta(meta::kName, cfg.name);
    out.SetMeta(meta::kExperimentFile, first.file);
    out.SetMeta(meta::kHost, HostName());
    out.SetMeta(meta::kMergedFrom, from.dump());
    out.SetPoints(points);
    for (int i = 1; i <= n; ++i) {
      const Shard& s = *by_index.at(i).front();
      std::map<TrialKey, std::vector<TrialRow>> rows;
      for (auto& r : s.db->Trials()) rows[{r.point, r.repetition}].push_back(std::move(r));
      const std::vector<PerSampleRow> per_sample = s.db->PerSample();
      for (const auto& t : s.assigned) {
        // The per-sample table belongs to the first trial (point 0, repetition 0).
        const bool first_trial = t.first == 0 && t.second == 0;
        out.CommitTrial(t.first, t.second, rows[t], first_trial ? per_sample : std::vector<PerSampleRow>{});
        ++merged;
      }
    }
    out.SetMeta(meta::kExperiment, first.experiment);  // last: the mark of a complete database
  } catch (...) {
    RemoveDatabaseFiles(tmp_path);
    throw;
  }
  RemoveDatabaseFiles(db_path, /*database=*/false);  // an earlier merge's, closed cleanly above
  fs::rename(tmp_path, db_path, ec);
  if (ec) {
    RemoveDatabaseFiles(tmp_path);
    throw InputError(fmt::format("{}: cannot move the merged database into place: {}", db_path, ec.message()));
  }
  WriteRunOutputs(out_dir);
  {
    ResultsDb out(db_path);
    WriteManifest(out_dir, out, nullptr, NowIso(),
                  {{"merged_from", out.MetaJson(meta::kMergedFrom, "[]")}});
  }
  return {n, merged, cfg.name};
}

}  // namespace gradcomp
