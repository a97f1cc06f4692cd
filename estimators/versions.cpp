// Versions of the numerical back-ends, for run manifests.
#include <Eigen/Core>
#include <ceres/version.h>
#include <coin/IpoptConfig.h>
#include <fmt/format.h>
#include <nlopt.hpp>
#include <pagmo/config.hpp>

#include "estimators/registry.hpp"

namespace gradcomp {

std::vector<std::pair<std::string, std::string>> BackendVersions() {
  int major = 0, minor = 0, bugfix = 0;
  nlopt::version(major, minor, bugfix);
  return {
      {"eigen", fmt::format("{}.{}.{}", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION)},
      {"ceres", CERES_VERSION_STRING},
      {"nlopt", fmt::format("{}.{}.{}", major, minor, bugfix)},
      {"ipopt", IPOPT_VERSION},
      {"pagmo", PAGMO_VERSION},
  };
}

}  // namespace gradcomp
