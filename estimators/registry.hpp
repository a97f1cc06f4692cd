// Estimators by name. Filled explicitly by DefaultRegistry(): static self-registration
// silently disappears from static libraries.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "estimators/estimator.hpp"

namespace gradcomp {

class EstimatorRegistry {
 public:
  using Factory = std::function<std::unique_ptr<Estimator>(const std::string& name)>;
  // An exact name ("lls") or a prefix family ("nlopt:" + algorithm).
  void Add(EstimatorInfo info, Factory factory);
  void AddFamily(std::string prefix, std::string description,
                 std::function<std::vector<EstimatorInfo>()> list, Factory factory);

  // Throws InputError listing the valid names when `name` is unknown.
  std::unique_ptr<Estimator> Create(const std::string& name) const;
  bool Contains(const std::string& name) const;
  // Every concrete name, families expanded with their listed members.
  std::vector<EstimatorInfo> List() const;
  std::string ValidNamesText() const;

 private:
  struct Entry {
    EstimatorInfo info;
    Factory factory;
  };
  struct Family {
    std::string prefix, description;
    std::function<std::vector<EstimatorInfo>()> list;
    Factory factory;
  };
  std::vector<Entry> entries_;
  std::vector<Family> families_;
};

// Versions of the numerical back-ends (Eigen, Ceres, NLopt, Ipopt, pagmo, ...).
std::vector<std::pair<std::string, std::string>> BackendVersions();

// lls, gls, ga, ceres, ipopt, cmaes and the nlopt: family.
const EstimatorRegistry& DefaultRegistry();

// Each back-end adds itself here (called by DefaultRegistry only).
void RegisterLls(EstimatorRegistry& r);
void RegisterGls(EstimatorRegistry& r);
void RegisterGa(EstimatorRegistry& r);
void RegisterCeres(EstimatorRegistry& r);
void RegisterIpopt(EstimatorRegistry& r);
void RegisterNlopt(EstimatorRegistry& r);
void RegisterCmaes(EstimatorRegistry& r);

}  // namespace gradcomp
