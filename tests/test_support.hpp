// Small helpers shared by the test executables.
#pragma once

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "model/array_geometry.hpp"
#include "model/common.hpp"
#include "model/rng.hpp"

namespace gradcomp::test {

// A fresh directory under $TMPDIR (or /tmp), removed with everything in it on destruction.
class TempDir {
 public:
  TempDir() {
    const char* base = std::getenv("TMPDIR");
    std::string templ = std::string(base && *base ? base : "/tmp") + "/gradcomp-test-XXXXXX";
    if (!mkdtemp(templ.data())) throw std::runtime_error("mkdtemp failed for " + templ);
    path_ = templ;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string File(const std::string& name) const { return (path_ / name).string(); }
  // Names of the entries in the directory, sorted.
  std::vector<std::string> Entries() const {
    std::vector<std::string> out;
    for (const auto& e : std::filesystem::directory_iterator(path_))
      out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
  }

 private:
  std::filesystem::path path_;
};

// Permission bits of a file, and those a newly created file gets (0666 less the umask).
inline unsigned FileMode(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw std::runtime_error("cannot stat " + path);
  return static_cast<unsigned>(st.st_mode) & 07777u;
}
inline unsigned NewFileMode() {
  const mode_t m = ::umask(0);
  ::umask(m);
  return 0666u & ~static_cast<unsigned>(m);
}

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

inline void WriteFile(const std::string& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary);
  out << content;
  if (!out) throw std::runtime_error("cannot write " + path);
}

// ||a - b|| / ||b|| (Frobenius); ||a - b|| when b is zero.
template <typename A, typename B>
double RelErr(const A& a, const B& b) {
  const double nb = b.norm();
  const double d = (a - b).norm();
  return nb > 0.0 ? d / nb : d;
}

// Uniform in the cube [-half, half]^3.
inline Vec3 RandomVec(Rng& rng, double half) {
  return Vec3(rng.Uniform(-half, half), rng.Uniform(-half, half), rng.Uniform(-half, half));
}

// Uniform on the unit sphere.
inline Vec3 RandomUnit(Rng& rng) {
  Vec3 v(rng.Normal(), rng.Normal(), rng.Normal());
  return v.normalized();
}

inline constexpr double kDeg = 3.14159265358979323846 / 180.0;  // radians per degree

// A layout preset of baseline 1 m (model/array_geometry.hpp).
inline ArrayGeometry PresetArray(ArrayLayout layout, bool centre = false) {
  ArrayOptions o;
  o.layout = layout;
  o.centre = centre;
  return ArrayGeometry::Build(o);
}

inline bool Contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

// Runs f, expects an InputError, and returns its message (empty, with a test failure,
// when nothing or something else was thrown).
template <typename F>
std::string InputErrorMessage(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected InputError, got another exception: " << e.what();
    return {};
  }
  ADD_FAILURE() << "expected InputError, nothing was thrown";
  return {};
}

}  // namespace gradcomp::test
