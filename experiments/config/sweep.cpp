#include "experiments/config/sweep.hpp"

#include <fmt/format.h>

namespace gradcomp {

std::string ScalarText(const toml::node& n) {
  if (auto i = n.as_integer()) return fmt::format("{}", i->get());
  if (auto f = n.as_floating_point()) return fmt::format("{}", f->get());
  if (auto s = n.as_string()) return s->get();
  if (auto b = n.as_boolean()) return b->get() ? "true" : "false";
  return "?";
}

namespace {

std::vector<std::string> SplitDotted(const std::string& key) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = key.find('.', start);
    parts.push_back(key.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return parts;
}

// Sets table[path] = value, creating missing intermediate tables.
void SetDotted(toml::table& root, const std::string& key, const toml::node& value, const std::string& file) {
  const auto parts = SplitDotted(key);
  toml::table* t = &root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    if (parts[i].empty()) throw InputError(fmt::format("{}: [sweep] key \"{}\": empty component", file, key));
    toml::node* n = t->get(parts[i]);
    if (!n) {
      t->insert(parts[i], toml::table{});
      n = t->get(parts[i]);
    }
    t = n->as_table();
    if (!t)
      throw InputError(fmt::format("{}: [sweep] key \"{}\": '{}' is not a table of the experiment file", file,
                                   key, parts[i]));
  }
  const toml::node* old = t->get(parts.back());
  if (old && !(old->is_value()))
    throw InputError(fmt::format("{}: [sweep] key \"{}\": only scalar keys can be swept", file, key));
  t->insert_or_assign(parts.back(), value);
}

}  // namespace

std::vector<SweepPoint> ExpandSweep(const ExperimentConfig& cfg) {
  struct Axis {
    std::string key;
    std::vector<const toml::node*> values;
  };
  std::vector<Axis> axes;
  for (const auto& [k, v] : cfg.sweep) {
    Axis axis{std::string(k.str()), {}};
    const toml::array* a = v.as_array();
    const auto line = v.source().begin.line;
    const std::string where = line ? fmt::format("{}:{}", cfg.file, line) : cfg.file;
    if (!a || a->empty())
      throw InputError(fmt::format("{}: [sweep] \"{}\": expected a non-empty array of values", where, axis.key));
    for (const auto& el : *a) {
      if (!el.is_value())
        throw InputError(fmt::format("{}: [sweep] \"{}\": expected scalar values (numbers, strings, booleans)",
                                     where, axis.key));
      axis.values.push_back(&el);
    }
    axes.push_back(std::move(axis));
  }
  std::size_t total = 1;
  for (const auto& a : axes) total *= a.values.size();
  if (total > 1000000) throw InputError(fmt::format("{}: [sweep] expands to {} points; at most 1e6", cfg.file, total));

  std::vector<SweepPoint> points;
  points.reserve(total);
  for (std::size_t p = 0; p < total; ++p) {
    SweepPoint sp;
    sp.index = p;
    toml::table t = cfg.raw;
    t.erase("sweep");
    std::size_t rest = p;
    std::vector<std::size_t> idx(axes.size());
    for (std::size_t i = axes.size(); i-- > 0;) {
      idx[i] = rest % axes[i].values.size();
      rest /= axes[i].values.size();
    }
    for (std::size_t i = 0; i < axes.size(); ++i) {
      const toml::node& v = *axes[i].values[idx[i]];
      SetDotted(t, axes[i].key, v, cfg.file);
      sp.keys.push_back(axes[i].key);
      sp.values.push_back(ScalarText(v));
    }
    try {
      sp.config = ParseExperiment(t, cfg.file, /*sweep_point=*/true);
    } catch (const InputError& e) {
      if (axes.empty()) throw;
      std::vector<std::string> desc;
      for (std::size_t i = 0; i < axes.size(); ++i) desc.push_back(axes[i].key + " = " + sp.values[i]);
      throw InputError(fmt::format("[sweep] point {} ({}): {}", p, fmt::join(desc, ", "), e.what()));
    }
    sp.config.sweep = cfg.sweep;
    points.push_back(std::move(sp));
  }
  return points;
}

}  // namespace gradcomp
