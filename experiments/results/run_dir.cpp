#include "experiments/results/run_dir.hpp"

#include <ctime>
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <toml++/toml.h>
#include <unistd.h>

#include "estimators/registry.hpp"
#include "model/io/atomic_file.hpp"

#ifndef GRADCOMP_VERSION
#define GRADCOMP_VERSION "unknown"
#endif
#ifndef GRADCOMP_GIT_COMMIT
#define GRADCOMP_GIT_COMMIT ""
#endif

namespace gradcomp {

const char* ProgramVersion() { return GRADCOMP_VERSION; }
const char* ProgramGitCommit() { return GRADCOMP_GIT_COMMIT; }

std::string DefaultRunDir(const std::string& name, const ShardSpec& shard) {
  // Any text may name an experiment (it is escaped wherever it is shown); only a name
  // that is one plain path component can name its default directory.
  if (name.find('/') != std::string::npos || name == "." || name == "..")
    throw InputError(fmt::format("experiment name '{}' cannot be a directory name under results/ (it holds '/' "
                                 "or is . or ..): give the output directory with --out DIR",
                                 name));
  if (!shard.active()) return "results/" + name;
  return fmt::format("results/{}-shard-{}-of-{}", name, shard.index, shard.count);
}

DirLock::DirLock(const std::string& dir) {
  const std::string path = dir + "/.lock";
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(fmt::format("{}: cannot create the lock file", path));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    throw InputError(fmt::format("{}: another gradcomp process is using this output directory; wait for it to "
                                 "finish or choose another --out",
                                 dir));
  }
}

DirLock::~DirLock() {
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
}

std::string NowIso() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string HostName() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

std::string BackendVersionsJson() {
  nlohmann::json libs = nlohmann::json::object();
  for (const auto& [k, v] : BackendVersions()) libs[k] = v;
  libs["fmt"] = fmt::format("{}.{}.{}", FMT_VERSION / 10000, FMT_VERSION / 100 % 100, FMT_VERSION % 100);
  libs["toml++"] = fmt::format("{}.{}.{}", TOML_LIB_MAJOR, TOML_LIB_MINOR, TOML_LIB_PATCH);
  libs["nlohmann_json"] = fmt::format("{}.{}.{}", NLOHMANN_JSON_VERSION_MAJOR, NLOHMANN_JSON_VERSION_MINOR,
                                      NLOHMANN_JSON_VERSION_PATCH);
  return libs.dump();
}

void WriteManifest(const std::string& dir, const ResultsDb& db, const nlohmann::json& threads,
                   const std::string& end_time, const nlohmann::json& extra) {
  nlohmann::json j;
  j["experiment"] = db.Meta(meta::kName).value_or("");
  j["experiment_file"] = db.Meta(meta::kExperimentFile).value_or("");
  j["resolved_experiment"] = db.Meta(meta::kExperiment).value_or("");
  j["version"] = db.Meta(meta::kVersion).value_or(GRADCOMP_VERSION);
  j["git_commit"] = db.Meta(meta::kGitCommit).value_or(GRADCOMP_GIT_COMMIT);
  j["compiler"] = fmt::format("{} {}", "gcc-compatible", __VERSION__);
  j["libraries"] = db.MetaJson(meta::kBackends, BackendVersionsJson());
  j["host"] = HostName();
  j["start_time"] = db.Meta(meta::kStartTime).value_or("");
  j["end_time"] = end_time;
  j["threads"] = threads;
  j["trials_done"] = db.DoneTrials().size();
  j["trials_total"] = std::stoll(db.Meta(meta::kTrialsTotal).value_or("0"));
  for (const auto& [k, v] : extra.items()) j[k] = v;
  WriteFileAtomically(dir + "/manifest.json", j.dump(2) + "\n");
}

}  // namespace gradcomp
