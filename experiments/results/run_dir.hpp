// A run directory (SPEC "Run directory"): its lock, the keys of its database's meta
// table, and its manifest.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "experiments/results/results_db.hpp"
#include "experiments/results/shard.hpp"

namespace gradcomp {

// Keys of the meta table of results.sqlite, shared by run, merge and the tables.
namespace meta {
inline constexpr const char* kExperiment = "experiment";  // resolved TOML; written last: a started run
inline constexpr const char* kExperimentFile = "experiment_file";
inline constexpr const char* kName = "name";
inline constexpr const char* kVersion = "version";
inline constexpr const char* kGitCommit = "git_commit";
inline constexpr const char* kBackends = "backends";  // JSON object of library versions
inline constexpr const char* kStartTime = "start_time";
inline constexpr const char* kTrialsTotal = "trials_total";
inline constexpr const char* kHost = "host";
inline constexpr const char* kShard = "shard";            // "I/N", only in a shard's database
inline constexpr const char* kMergedFrom = "merged_from";  // JSON array, only in a merge's database
}  // namespace meta

// The version and git commit this program was built from.
const char* ProgramVersion();
const char* ProgramGitCommit();

// The default output directory of a run: results/<name>, results/<name>-shard-I-of-N.
std::string DefaultRunDir(const std::string& name, const ShardSpec& shard);

// An exclusive advisory lock (flock) on DIR/.lock, held for the object's life.
// Throws InputError when another process holds it.
class DirLock {
 public:
  explicit DirLock(const std::string& dir);
  ~DirLock();
  DirLock(const DirLock&) = delete;
  DirLock& operator=(const DirLock&) = delete;

 private:
  int fd_ = -1;
};

// Run metadata shared by a run and a merge: what the run database records.
std::string NowIso();
std::string HostName();
std::string BackendVersionsJson();  // the estimator back-ends' and libraries' versions

// DIR/manifest.json of a run directory from its database (SPEC "Run directory"): the
// resolved experiment, version, git commit, compiler, library versions, host,
// start/end time, thread count (null for a merge), and `extra` merged in.
void WriteManifest(const std::string& dir, const ResultsDb& db, const nlohmann::json& threads,
                   const std::string& end_time, const nlohmann::json& extra);

}  // namespace gradcomp
