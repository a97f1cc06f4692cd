// Running the gradcomp binary from a test, as a user would.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

namespace gradcomp::test {

inline const std::string kExe = GRADCOMP_EXE;
inline const std::string kSourceDir = GRADCOMP_SOURCE_DIR;
// A file of the shipped MagNav.jl test data (tests/data/magnav/).
inline std::string MagNavData(const char* file) { return kSourceDir + "/tests/data/magnav/" + file; }

inline std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The seed's experiment file, plain and quoted for a command line.
inline const std::string kLv2013 = kSourceDir + "/experiments/lv2013.toml";
inline const std::string kLv = Quote(kLv2013);

struct CliResult {
  bool exited = false;  // false: killed by a signal
  int status = -1;
  std::string err;  // stderr
};

// Runs gradcomp with `args` (already quoted) in directory `cwd`; stdout is discarded
// unless out is given.
inline CliResult RunCli(const std::string& cwd, const std::string& args, std::string* out = nullptr) {
  // The redirections before args, so that a redirection in args (RunCliBoth) wins.
  const std::string cmd = "cd " + Quote(cwd) + " && " + Quote(kExe) + (out ? " 2>/dev/null " : " 2>&1 >/dev/null ") +
                          args;
  CliResult r;
  std::FILE* p = popen(cmd.c_str(), "r");
  if (!p) {
    ADD_FAILURE() << "popen failed: " << cmd;
    return r;
  }
  std::string text;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) text.append(buf, n);
  const int st = pclose(p);
  r.exited = WIFEXITED(st);
  r.status = r.exited ? WEXITSTATUS(st) : -1;
  if (out) *out = text;
  else r.err = text;
  return r;
}

// stderr of a run whose stdout is wanted too: both, separately, via a file.
inline CliResult RunCliBoth(const std::string& cwd, const std::string& args, std::string* out) {
  const std::string errfile = cwd + "/.stderr.txt";
  CliResult r = RunCli(cwd, args + " 2>" + Quote(errfile), out);
  std::FILE* f = std::fopen(errfile.c_str(), "rb");
  if (f) {
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) r.err.append(buf, n);
    std::fclose(f);
    std::remove(errfile.c_str());
  }
  return r;
}

// trials.csv without its timing column (solve_s): what must match between runs.
inline std::string WithoutTiming(const std::string& csv) {
  std::istringstream in(csv);
  std::string line, out;
  long timing = -1;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::string cur;
    bool quoted = false;
    for (char c : line) {
      if (c == '"') quoted = !quoted;
      if (c == ',' && !quoted) f.push_back(cur), cur.clear();
      else cur += c;
    }
    f.push_back(cur);
    if (timing < 0) timing = std::find(f.begin(), f.end(), "solve_s") - f.begin();
    for (std::size_t i = 0; i < f.size(); ++i)
      if (static_cast<long>(i) != timing) out += f[i] + ",";
    out += "\n";
  }
  return out;
}

}  // namespace gradcomp::test
