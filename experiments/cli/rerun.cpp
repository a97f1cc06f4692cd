// `gradcomp rerun DIR --trial POINT/REPETITION`: one trial of a run directory again,
// from the resolved experiment its manifest records, its rows printed in trials.csv's
// columns and compared with the directory's trials.csv (every column but the time).
#include <fmt/format.h>

#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "experiments/cli/commands.hpp"
#include "experiments/config/config.hpp"
#include "experiments/config/estimator_specs.hpp"
#include "experiments/config/sweep.hpp"
#include "experiments/results/columns.hpp"
#include "experiments/run/trial.hpp"
#include "model/io/atomic_file.hpp"
#include "model/io/csv_table.hpp"

namespace gradcomp::cli {

namespace {
struct RerunArgs {
  std::string dir, trial, out;
};

// A CSV field as trials.csv writes it (line breaks as spaces, quoted when needed).
std::string Field(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  if (s.find_first_of(",\"") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) {
    if (c == '"') q += '"';
    q += c;
  }
  return q + "\"";
}

long long Index(std::string_view s, const std::string& trial) {
  long long v = -1;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || res.ec != std::errc() || res.ptr != s.data() + s.size() || v < 0)
    throw InputError(fmt::format("--trial {}: expected POINT/REPETITION, two non-negative integers (the point and "
                                 "repetition columns of trials.csv), e.g. 0/3",
                                 trial));
  return v;
}

// The columns a rerun must reproduce: every trials.csv column but the solve time.
bool Compared(const ResultColumn& c) { return c.in_csv && std::string_view(c.name) != "solve_s"; }
// The resolved experiment of a run directory's manifest.
ExperimentConfig ManifestExperiment(const std::string& manifest_path) {
  nlohmann::json manifest;
  try {
    manifest = nlohmann::json::parse(ReadWholeFile(manifest_path));
  } catch (const nlohmann::json::exception&) {
    throw InputError(fmt::format("{}: not valid JSON: expected a run directory's manifest", manifest_path));
  }
  if (!manifest.contains("resolved_experiment") || !manifest["resolved_experiment"].is_string() ||
      manifest["resolved_experiment"].get<std::string>().empty())
    throw InputError(fmt::format("{}: key \"resolved_experiment\": expected the experiment's TOML text",
                                 manifest_path));
  toml::table table;
  try {
    table = toml::parse(manifest["resolved_experiment"].get<std::string>());
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}: key \"resolved_experiment\": not valid TOML: {}", manifest_path,
                                 e.description()));
  }
  return ParseExperiment(table, manifest_path + " (resolved_experiment)");
}

// The rows in trials.csv's columns (the sweep keys are the point's; not repeated).
std::string TrialCsv(const TrialOutput& out) {
  std::string csv;
  bool first = true;
  for (const auto& c : TrialColumns())
    if (c.in_csv) csv += fmt::format("{}{}", first ? "" : ",", c.name), first = false;
  csv += "\n";
  for (const auto& r : out.rows) {
    first = true;
    for (const auto& c : TrialColumns())
      if (c.in_csv) csv += fmt::format("{}{}", first ? "" : ",", Field(ColumnText(c, r))), first = false;
    csv += "\n";
  }
  return csv;
}

// The directory's rows of one trial, by (mode, estimator), and its columns by name.
struct StoredRows {
  std::map<std::string, std::size_t> col;
  std::map<std::pair<std::string, std::string>, std::vector<std::string>> rows;
};

StoredRows ReadStoredRows(const std::string& trials_path, long long point, long long rep) {
  const std::string text = ReadWholeFile(trials_path);
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = SplitCsvLine(line, ',', trials_path, 1);
  StoredRows out;
  for (std::size_t i = 0; i < header.size(); ++i) out.col[header[i]] = i;
  for (const char* need : {"point", "repetition", "mode", "estimator"})
    if (!out.col.count(need))
      throw InputError(fmt::format("{}: line 1: no column '{}': expected a run's trials.csv", trials_path, need));
  for (std::size_t no = 2; std::getline(in, line); ++no) {
    if (line.empty()) continue;
    std::vector<std::string> f = SplitCsvLine(line, ',', trials_path, no);
    if (f.size() != header.size())
      throw InputError(fmt::format("{}: line {}: {} fields, the header has {}", trials_path, no, f.size(),
                                   header.size()));
    if (f[out.col["point"]] == std::to_string(point) && f[out.col["repetition"]] == std::to_string(rep))
      out.rows[{f[out.col["mode"]], f[out.col["estimator"]]}] = std::move(f);
  }
  return out;
}

// What differs between the rerun's rows and the stored ones (solve_s aside).
std::vector<std::string> Differences(const TrialOutput& out, StoredRows& stored) {
  std::vector<std::string> differences;
  for (const auto& r : out.rows) {
    const auto it = stored.rows.find({ToString(r.mode), r.estimator});
    if (it == stored.rows.end()) {
      differences.push_back(fmt::format("{} {}: no row in trials.csv", ToString(r.mode), r.estimator));
      continue;
    }
    for (const auto& c : TrialColumns()) {
      if (!Compared(c) || !stored.col.count(c.name)) continue;
      const std::string now = Field(ColumnText(c, r)), then = Field(it->second[stored.col[c.name]]);
      if (now != then)
        differences.push_back(fmt::format("{} {}: {} = {} now, {} in trials.csv", ToString(r.mode), r.estimator,
                                          c.name, now, then));
    }
  }
  return differences;
}

}  // namespace

Runner AddRerun(CLI::App& app) {
  auto a = std::make_shared<RerunArgs>();
  CLI::App* sub = app.add_subcommand(
      "rerun",
      "Run one trial of a run directory again (from its manifest's resolved experiment) and compare its rows with "
      "the directory's trials.csv: the same apart from solve_s");
  sub->add_option("dir", a->dir, "Run directory (holds manifest.json and trials.csv)")->required();
  sub->add_option("--trial", a->trial, "POINT/REPETITION: the point and repetition columns of trials.csv")
      ->required();
  sub->add_option("--out", a->out, "Write the rerun's rows (trials.csv columns) to this CSV instead of stdout");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    const auto slash = a->trial.find('/');
    if (slash == std::string::npos) Index("", a->trial);
    const long long point = Index(std::string_view(a->trial).substr(0, slash), a->trial);
    const long long rep = Index(std::string_view(a->trial).substr(slash + 1), a->trial);
    const std::string manifest_path = (std::filesystem::path(a->dir) / "manifest.json").string();
    const std::string trials_path = (std::filesystem::path(a->dir) / "trials.csv").string();
    const ExperimentConfig cfg = ManifestExperiment(manifest_path);
    const std::vector<SweepPoint> points = ExpandSweep(cfg);
    if (point >= static_cast<long long>(points.size()) || rep >= cfg.repetitions)
      throw InputError(fmt::format("--trial {}: the run has points 0 to {} and repetitions 0 to {}", a->trial,
                                   points.size() - 1, cfg.repetitions - 1));
    const SweepPoint& pt = points[static_cast<std::size_t>(point)];
    const TrialOutput out = RunTrial(pt, rep, BuildEstimatorSpecs(pt.config), 0);
    const std::string csv = TrialCsv(out);
    if (a->out.empty()) fmt::print("{}", csv);
    else WriteFileAtomically(a->out, csv);
    StoredRows stored = ReadStoredRows(trials_path, point, rep);
    if (stored.rows.empty()) {
      fmt::print(stderr, "gradcomp rerun: {} holds no rows of trial {} (not run yet, or another shard's): nothing "
                         "to compare\n",
                 trials_path, a->trial);
      return 0;
    }
    const std::vector<std::string> differences = Differences(out, stored);
    if (!differences.empty()) {
      fmt::print(stderr, "gradcomp rerun: trial {} differs from {}:\n  {}\n", a->trial, trials_path,
                 fmt::join(differences, "\n  "));
      return kExitInternal;
    }
    fmt::print(stderr, "gradcomp rerun: trial {} ({} rows) is identical to {} apart from solve_s\n", a->trial,
               out.rows.size(), trials_path);
    return 0;
  };
}

}  // namespace gradcomp::cli
