#include "estimators/registry.hpp"

#include "model/suggest.hpp"

#include <fmt/format.h>

namespace gradcomp {

void EstimatorRegistry::Add(EstimatorInfo info, Factory factory) {
  entries_.push_back({std::move(info), std::move(factory)});
}

void EstimatorRegistry::AddFamily(std::string prefix, std::string description,
                                  std::function<std::vector<EstimatorInfo>()> list, Factory factory) {
  families_.push_back({std::move(prefix), std::move(description), std::move(list), std::move(factory)});
}

bool EstimatorRegistry::Contains(const std::string& name) const {
  for (const auto& e : entries_)
    if (e.info.name == name) return true;
  for (const auto& f : families_)
    if (name.rfind(f.prefix, 0) == 0) return true;
  return false;
}

std::unique_ptr<Estimator> EstimatorRegistry::Create(const std::string& name) const {
  for (const auto& e : entries_)
    if (e.info.name == name) return e.factory(name);
  for (const auto& f : families_)
    if (name.rfind(f.prefix, 0) == 0) return f.factory(name);  // throws for an unknown member
  std::vector<std::string> names;
  for (const auto& i : List()) names.push_back(i.name);
  throw InputError(fmt::format("unknown estimator '{}'{}; valid names: {}", name, DidYouMean(name, names),
                               ValidNamesText()));
}

std::vector<EstimatorInfo> EstimatorRegistry::List() const {
  std::vector<EstimatorInfo> out;
  for (const auto& e : entries_) out.push_back(e.info);
  for (const auto& f : families_)
    for (auto& i : f.list()) out.push_back(std::move(i));
  return out;
}

std::string EstimatorRegistry::ValidNamesText() const {
  std::vector<std::string> names;
  for (const auto& e : entries_) names.push_back(e.info.name);
  for (const auto& f : families_) names.push_back(f.prefix + "ALGO (" + f.description + ")");
  return fmt::format("{}", fmt::join(names, ", "));
}

const EstimatorRegistry& DefaultRegistry() {
  static const EstimatorRegistry registry = [] {
    EstimatorRegistry r;
    RegisterLls(r);
    RegisterGls(r);
    RegisterGa(r);
    RegisterCeres(r);
    RegisterIpopt(r);
    RegisterCmaes(r);
    RegisterNlopt(r);
    return r;
  }();
  return registry;
}

}  // namespace gradcomp
