#include "experiments/results/tables.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <map>
#include <numeric>
#include <set>

#include <toml++/toml.h>

#include "estimators/registry.hpp"
#include "experiments/config/toml_reader.hpp"
#include "experiments/results/columns.hpp"
#include "experiments/results/results_db.hpp"
#include "experiments/results/run_dir.hpp"
#include "model/io/atomic_file.hpp"
#include "model/common.hpp"

namespace gradcomp {

namespace {

// CSV field: quoted when it holds a comma, quote or newline.
std::string Field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) {
    if (c == '"') q += '"';
    q += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return q + "\"";
}

// ",field" appended to a CSV line.
void AddField(std::string& line, std::string_view field) {
  line += ',';
  line += field;
}

struct Stats {
  double mean = NAN, std = NAN, median = NAN;
};

// The median of sorted values (equal middle values, e.g. two +inf, are returned as they are).
double MedianOfSorted(const std::vector<double>& v) {
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : (v[m - 1] == v[m] ? v[m] : 0.5 * (v[m - 1] + v[m]));
}

// Over the finite values only.
Stats Describe(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  Stats s;
  if (v.empty()) return s;
  const double n = static_cast<double>(v.size());
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / n;
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.std = v.size() > 1 ? std::sqrt(ss / (n - 1)) : 0.0;
  std::sort(v.begin(), v.end());
  s.median = MedianOfSorted(v);
  return s;
}

struct Group {
  long long point;
  int mode_order, estimator_order;
  TrialMode mode;
  std::string estimator;
  std::vector<const TrialRow*> rows;
};

// The efficiency of a group of trials: mean CRLB^2 / mean squared error on the
// identifiable subspace over the same (usable) trials, the ratio of means. The mean of
// the per-trial ratios would be biased upwards (E[1/X] > 1/E[X]); NaN without a bound
// (noise-free). with_bias: the same with the model error's squared bias added to the
// bound, mean (CRLB^2 + bias^2) / MSE, about 1 for an estimator at the optimum also
// when the model is not exact (NaN without bias_theta).
struct Efficiency {
  double noise_only = NAN, with_bias = NAN;
};
Efficiency EfficiencyRatioOfMeans(const std::vector<const TrialRow*>& rows) {
  std::vector<double> crlb2, expected2, err2;
  for (const TrialRow* r : rows) {
    if (!r->usable() || !std::isfinite(r->theta_err_identifiable) || !std::isfinite(r->crlb_theta)) continue;
    crlb2.push_back(r->crlb_theta * r->crlb_theta);
    expected2.push_back(r->crlb_theta * r->crlb_theta + r->bias_theta * r->bias_theta);  // NaN without bias
    err2.push_back(r->theta_err_identifiable * r->theta_err_identifiable);
  }
  const double bound = Describe(crlb2).mean, mse = Describe(err2).mean;
  Efficiency e;
  if (!(bound > 0 && mse > 0)) return e;
  e.noise_only = bound / mse;
  if (std::all_of(expected2.begin(), expected2.end(), [](double v) { return std::isfinite(v); }))
    e.with_bias = Describe(expected2).mean / mse;
  return e;
}

// Per (point, mode, estimator), in that order.
std::vector<Group> GroupTrials(const std::vector<TrialRow>& trials) {
  std::map<std::tuple<long long, int, int>, Group> groups;
  for (const auto& t : trials) {
    auto& g = groups[{t.point, t.mode_order, t.estimator_order}];
    g.point = t.point, g.mode_order = t.mode_order, g.estimator_order = t.estimator_order;
    g.mode = t.mode, g.estimator = t.estimator;
    g.rows.push_back(&t);
  }
  std::vector<Group> out;
  for (auto& [k, g] : groups) out.push_back(std::move(g));
  return out;
}

std::string PointLabel(const PointRow* p) {
  if (!p || p->keys.empty()) return "";
  std::vector<std::string> parts;
  for (std::size_t i = 0; i < p->keys.size(); ++i) parts.push_back(p->keys[i] + " = " + p->values[i]);
  return fmt::format("{}", fmt::join(parts, ", "));
}

struct RunData {
  std::string name;
  std::vector<PointRow> points;
  std::vector<TrialRow> trials;
  std::vector<PerSampleRow> per_sample;
  long long total = 0;
  // The estimator settings the experiment gives ([estimators.NAME] keys), each with its
  // default: a row of an estimator stopped early by a small budget says so beside it.
  std::vector<std::string> settings;
};

// "ga: generations = 20 (default: max_iterations, else 5000)" per key of each
// [estimators.NAME] table of the run's experiment.
std::vector<std::string> GivenEstimatorSettings(const std::string& experiment_toml, const std::string& where) {
  toml::table cfg;
  try {
    cfg = toml::parse(experiment_toml);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}: the stored experiment is not TOML ({})", where, e.description()));
  }
  std::vector<std::string> out;
  const toml::table* est = cfg["estimators"].as_table();
  if (!est) return out;
  const EstimatorRegistry& reg = DefaultRegistry();
  for (const auto& [name, node] : *est) {
    const toml::table* options = node.as_table();
    if (!options || !reg.Contains(std::string(name.str()))) continue;
    const EstimatorInfo info = reg.Create(std::string(name.str()))->Info();
    for (const auto& [key, value] : *options) {
      std::string line = fmt::format("{} {} = {}", name.str(), key.str(), ScalarNodeText(value));
      for (const SettingSpec& s : info.settings)
        if (s.name == key.str()) line += fmt::format(" (default: {})", s.default_text);
      out.push_back(std::move(line));
    }
  }
  return out;
}

// The settings line under a table's heading (nothing when the experiment gives none).
std::string SettingsNote(const RunData& d, bool tex) {
  if (d.settings.empty()) return "";
  const std::string text = fmt::format("Estimator settings the experiment gives (every other at its default): {}.",
                                       fmt::join(d.settings, "; "));
  return tex ? "% " + text + "\n" : text + "\n\n";
}

RunData Load(const std::string& dir) {
  const std::string path = dir + "/results.sqlite";
  if (!std::filesystem::exists(path))
    throw InputError(fmt::format("{}: no run here (results.sqlite missing); run `gradcomp run` first", dir));
  ResultsDb db(path);
  RunData d;
  d.name = db.Meta(meta::kName).value_or("");
  if (!db.Meta(meta::kExperiment)) throw InputError(fmt::format("{}: results.sqlite holds no experiment", dir));
  d.points = db.Points();
  d.trials = db.Trials();
  d.per_sample = db.PerSample();
  d.total = std::stoll(db.Meta(meta::kTrialsTotal).value_or("0"));
  d.settings = GivenEstimatorSettings(*db.Meta(meta::kExperiment), path);
  return d;
}

// LaTeX text with its special characters escaped.
std::string TexEscape(const std::string& in) {
  std::string out;
  for (char ch : in) {
    if (ch == '_' || ch == '%' || ch == '&' || ch == '#' || ch == '$' || ch == '{' || ch == '}') out += '\\';
    out += ch;
  }
  return out;
}

std::string Fixed(double v, int digits) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : "–"; }
// A localisation error: +inf is a target not located (a median of failures).
std::string Metres(double v) { return std::isinf(v) ? "not located" : Fixed(v, 3); }

// The median over the values that are not NaN: +inf (not located) counts.
double MedianOfNumbers(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return MedianOfSorted(v);
}

std::string Sci(double v) { return std::isfinite(v) ? fmt::format("{:.2e}", v) : "–"; }

// The localisation before compensation and its bound are the same for every estimator
// of a trial: their medians over the point's repetitions (one row per trial).
struct LocatedBefore {
  double before_m = NAN, crlb_m = NAN;
};
template <class Groups>
LocatedBefore LocatedBeforeOf(const Groups& groups, long long point) {
  std::map<long long, const TrialRow*> per_trial;
  for (const auto& g : groups)
    if (g.point == point)
      for (const TrialRow* r : g.rows) per_trial.emplace(r->repetition, r);
  std::vector<double> before, crlb;
  for (const auto& [rep, r] : per_trial) before.push_back(r->loc_before_m), crlb.push_back(r->loc_crlb_m);
  return {MedianOfNumbers(before), MedianOfNumbers(crlb)};
}

// A run of a model of a scalar magnetometer (tolles-lawson; run/scalar_evaluation.hpp):
// its own columns, in nT.
bool IsScalarRun(const RunData& d) {
  return !d.trials.empty() && std::all_of(d.trials.begin(), d.trials.end(), [](const TrialRow& r) {
    return !r.usable() || std::isfinite(r.f_before_nT);
  }) && std::any_of(d.trials.begin(), d.trials.end(), [](const TrialRow& r) { return std::isfinite(r.f_before_nT); });
}

std::string ScalarTableText(const RunData& d, TableFormat fmt_) {
  const bool tex = fmt_ == TableFormat::kLatex;
  const auto groups = GroupTrials(d.trials);
  std::map<long long, const PointRow*> point_of;
  for (const auto& p : d.points) point_of[p.point] = &p;
  std::set<std::pair<long long, long long>> trials;
  for (const auto& t : d.trials) trials.emplace(t.point, t.repetition);
  const char* pm = tex ? "$\\pm$" : "±";
  const std::vector<std::string> head = {"Estimator", "After (nT)", "In band (nT)", "Comp. (%)",
                                         tex ? "$\\theta$ err.\\ (ident.)" : "θ err (identifiable)",
                                         "Condition", "Time (s)", "OK"};
  std::string out;
  auto it = std::back_inserter(out);
  const auto line = [&](const std::vector<std::string>& cells) {
    fmt::format_to(it, fmt::runtime(tex ? "{} \\\\\n" : "| {} |\n"), fmt::join(cells, tex ? " & " : " | "));
  };
  if (tex) {
    fmt::format_to(it, "% gradcomp run {}: {} of {} trials\n{}\\begin{{tabular}}{{lrrrrrrr}}\n\\toprule\n",
                   d.name, trials.size(), d.total, SettingsNote(d, true));
    line(head);
  } else {
    fmt::format_to(it, "## {} — {} of {} trials\n\n{}", d.name, trials.size(), d.total, SettingsNote(d, false));
  }
  long long current = -1;
  for (const auto& g : groups) {
    std::vector<double> after, band, comp, terr, cond, time, before, before_band;
    std::size_t ok = 0;
    for (const TrialRow* r : g.rows) {
      time.push_back(r->solve_s);
      if (!r->usable()) continue;
      ++ok;
      after.push_back(r->f_after_nT), band.push_back(r->f_after_band_nT), comp.push_back(r->comp_percent);
      terr.push_back(r->theta_err_identifiable), cond.push_back(r->condition_number);
      before.push_back(r->f_before_nT), before_band.push_back(r->f_before_band_nT);
    }
    if (g.point != current) {
      current = g.point;
      const std::string label = PointLabel(point_of.count(g.point) ? point_of[g.point] : nullptr);
      const bool truth = std::isfinite(Describe(comp).mean);
      const std::string what = truth ? "the interference f − fref" : "the scalar magnetometer f (no truth)";
      if (tex) {
        fmt::format_to(it, "\\midrule\n");
        if (!label.empty()) fmt::format_to(it, "\\multicolumn{{8}}{{l}}{{\\emph{{{}}}}} \\\\\n", TexEscape(label));
        fmt::format_to(it, "\\multicolumn{{8}}{{l}}{{Before: {} nT, in band {} nT}} \\\\\n",
                       Fixed(Describe(before).mean, 4), Fixed(Describe(before_band).mean, 4));
      } else {
        if (!label.empty()) fmt::format_to(it, "### {}\n\n", label);
        fmt::format_to(it, "Model of a scalar magnetometer. Standard deviation of {} on the test rows (mean "
                           "removed), before and after compensation, unfiltered and in the model's pass band; "
                           "comp = 100 (1 − after / before); means {} std over {} repetition(s); medians for θ "
                           "error, condition number of the calibration design and time. Before compensation: {} "
                           "nT, in band {} nT.\n\n",
                       what, pm, g.rows.size(), Fixed(Describe(before).mean, 4), Fixed(Describe(before_band).mean, 4));
        line(head);
        fmt::format_to(it, "|---|---:|---:|---:|---:|---:|---:|---:|\n");
      }
    }
    const Stats a = Describe(after), b = Describe(band), c = Describe(comp);
    line({tex ? "\\texttt{" + TexEscape(g.estimator) + "}" : g.estimator,
          fmt::format("{} {} {}", Fixed(a.mean, 4), pm, Fixed(a.std, 4)), Fixed(b.mean, 4),
          fmt::format("{} {} {}", Fixed(c.mean, 1), pm, Fixed(c.std, 1)), Sci(Describe(terr).median),
          Sci(Describe(cond).median), Sci(Describe(time).median), fmt::format("{}/{}", ok, g.rows.size())});
    const bool last = &g == &groups.back() || (&g + 1)->point != g.point;
    if (last && !tex) fmt::format_to(it, "\n");
  }
  if (tex) fmt::format_to(it, "\\bottomrule\n\\end{{tabular}}\n");
  return out;
}

std::string TableText(const RunData& d, TableFormat fmt_) {
  if (IsScalarRun(d)) return ScalarTableText(d, fmt_);
  const bool tex = fmt_ == TableFormat::kLatex;
  const auto groups = GroupTrials(d.trials);
  std::map<long long, const PointRow*> point_of;
  for (const auto& p : d.points) point_of[p.point] = &p;
  std::string out;
  auto it = std::back_inserter(out);
  const std::size_t done_trials = [&] {
    std::set<std::pair<long long, long long>> s;
    for (const auto& t : d.trials) s.emplace(t.point, t.repetition);
    return s.size();
  }();
  const char* pm = tex ? "$\\pm$" : "±";
  // The localisation metric, when the run has it (a target, [localisation] enabled).
  const bool locates = std::any_of(d.trials.begin(), d.trials.end(),
                                   [](const TrialRow& r) { return std::isfinite(r.loc_before_m); });
  if (tex) {
    fmt::format_to(it, "% gradcomp run {}: {} of {} trials\n{}", d.name, done_trials, d.total, SettingsNote(d, true));
    fmt::format_to(it, "\\begin{{tabular}}{{llrrrrrrrrr{}r}}\n\\toprule\n", locates ? "r" : "");
    fmt::format_to(it, "Mode & Estimator & Comp.\\ (\\%) & Comp.\\ Frobenius (\\%) & Achievable (\\%) & After (nT/m) & "
                       "After vs true (nT/m) & $\\theta$ err.\\ (ident.) & Efficiency & Eff.\\ with bias & "
                       "{}Time (s) & OK \\\\\n",
                   locates ? "Located (m) & " : "");
  } else {
    fmt::format_to(it, "## {} — {} of {} trials\n\n{}", d.name, done_trials, d.total, SettingsNote(d, false));
  }
  long long current = -1;
  for (const auto& g : groups) {
    if (g.point != current) {
      current = g.point;
      const std::string label = PointLabel(point_of.count(g.point) ? point_of[g.point] : nullptr);
      const std::size_t reps = g.rows.size();
      if (tex) {
        fmt::format_to(it, "\\midrule\n");
        if (!label.empty()) fmt::format_to(it, "\\multicolumn{{12}}{{l}}{{\\emph{{{}}}}} \\\\\n", TexEscape(label));
      } else {
        if (!label.empty()) fmt::format_to(it, "### {}\n\n", label);
        fmt::format_to(it,
                       "comp = 100 (1 − Σ‖Ĝ − G_ref‖ / Σ‖G_m − G_ref‖) over the test samples, ‖·‖ the spectral "
                       "norm per sample (comp F: the Frobenius norm). Mean {} std over {} repetition(s) for comp; "
                       "means for comp F and achievable; efficiency = mean CRLB² / mean squared θ error on the "
                       "identifiable subspace (ratio of means), eff. with bias = mean (CRLB² + model-error bias²) / "
                       "the same; medians for θ error and time.\n\n",
                       pm, reps);
        if (locates) {
          const LocatedBefore lb = LocatedBeforeOf(groups, g.point);
          fmt::format_to(it, "Target located from the test samples (median position error over the repetitions): "
                             "{} m before compensation, CRLB {} m; \"located\" after each calibration.\n\n",
                         Metres(lb.before_m), Fixed(lb.crlb_m, 3));
        }
        fmt::format_to(it,
                       "| mode | estimator | comp (%) | comp F (%) | achievable (%) | after (nT/m) | "
                       "after vs true (nT/m) | θ err (identifiable) | efficiency | eff. with bias | {}time (s) | ok |\n",
                       locates ? "located (m) | " : "");
        fmt::format_to(it, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|{}---:|\n", locates ? "---:|" : "");
      }
    }
    // Estimates over the usable trials (IsUsable), the bound and the time over all.
    std::vector<double> comp, comp_f, after, after_true, terr, time, ach, located;
    std::size_t ok = 0;
    for (const TrialRow* r : g.rows) {
      time.push_back(r->solve_s), ach.push_back(r->achievable_comp_percent);
      if (!r->usable()) continue;
      ++ok;
      comp.push_back(r->comp_percent), comp_f.push_back(r->comp_frobenius_percent);
      after.push_back(r->after_nT_m), after_true.push_back(r->after_true_nT_m);
      terr.push_back(r->theta_err_identifiable);
      located.push_back(r->loc_after_m);
    }
    const Stats c = Describe(comp), cf = Describe(comp_f), a = Describe(after), at = Describe(after_true),
                te = Describe(terr), tm = Describe(time), ac = Describe(ach);
    const Efficiency efficiency = EfficiencyRatioOfMeans(g.rows);
    std::string name = g.estimator;
    if (tex) {
      const std::string esc = TexEscape(name);
      fmt::format_to(it, "{} & \\texttt{{{}}} & {} {} {} & {} & {} & {} & {} & {} & {} & {} & {}{} & {}/{} \\\\\n",
                     ToString(g.mode), esc, Fixed(c.mean, 1), pm, Fixed(c.std, 1), Fixed(cf.mean, 1), Fixed(ac.mean, 1),
                     Fixed(a.mean, 3), Fixed(at.mean, 3),
                     Sci(te.median), Fixed(efficiency.noise_only, 2), Fixed(efficiency.with_bias, 2),
                     locates ? Metres(MedianOfNumbers(located)) + " & " : "",
                     Sci(tm.median), ok, g.rows.size());
    } else {
      fmt::format_to(it, "| {} | {} | {} {} {} | {} | {} | {} | {} | {} | {} | {} | {}{} | {}/{} |\n", ToString(g.mode),
                     name, Fixed(c.mean, 1), pm, Fixed(c.std, 1), Fixed(cf.mean, 1), Fixed(ac.mean, 1), Fixed(a.mean, 3),
                     Fixed(at.mean, 3),
                     Sci(te.median), Fixed(efficiency.noise_only, 2), Fixed(efficiency.with_bias, 2),
                     locates ? Metres(MedianOfNumbers(located)) + " | " : "",
                     Sci(tm.median), ok, g.rows.size());
    }
    const bool last = &g == &groups.back() || (&g + 1)->point != g.point;
    if (last && !tex) fmt::format_to(it, "\n");
  }
  if (tex) fmt::format_to(it, "\\bottomrule\n\\end{{tabular}}\n");

  // Seed Table 1 style: the first eight test samples of the first trial.
  if (!d.per_sample.empty()) {
    std::vector<std::pair<TrialMode, std::string>> cols;  // (mode, estimator)
    std::map<std::pair<TrialMode, std::string>, std::map<int, double>> after;
    std::map<int, double> before;
    for (const auto& r : d.per_sample) {
      const auto key = std::make_pair(r.mode, r.estimator);
      if (!after.count(key)) cols.push_back(key);
      after[key][r.sample] = r.after_nT_m;
      before[r.sample] = r.before_nT_m;
    }
    if (tex) {
      fmt::format_to(it, "\n% Per-sample compensation, first trial (seed Table 1 style), nT/m\n");
      fmt::format_to(it, "\\begin{{tabular}}{{ll{}}}\n\\toprule\nEstimator & Mode", std::string(before.size(), 'r'));
      for (const auto& [smp, b] : before) fmt::format_to(it, " & {}", smp + 1);
      fmt::format_to(it, " \\\\\n\\midrule\nBefore & ");
      for (const auto& [smp, b] : before) fmt::format_to(it, " & {}", Fixed(b, 3));
      fmt::format_to(it, " \\\\\n");
      for (const auto& k : cols) {
        fmt::format_to(it, "\\texttt{{{}}} & {}", TexEscape(k.second), ToString(k.first));
        for (const auto& [smp, b] : before) {
          (void)b;
          fmt::format_to(it, " & {}", Fixed(after[k].count(smp) ? after[k][smp] : NAN, 3));
        }
        fmt::format_to(it, " \\\\\n");
      }
      fmt::format_to(it, "\\bottomrule\n\\end{{tabular}}\n");
    } else {
      fmt::format_to(it, "### Per-sample compensation, first trial (seed Table 1 style)\n\n");
      fmt::format_to(it, "‖G_m − G_ref‖₂ before and ‖Ĝ − G_ref‖₂ after compensation (nT/m) for the first {} test "
                         "samples of the first trial.\n\n",
                     before.size());
      fmt::format_to(it, "| | mode |");
      for (const auto& [smp, b] : before) fmt::format_to(it, " {} |", smp + 1);
      fmt::format_to(it, "\n|---|---|{}\n", [&] {
        std::string sep;
        for (std::size_t i = 0; i < before.size(); ++i) sep += "---:|";
        return sep;
      }());
      fmt::format_to(it, "| before | |");
      for (const auto& [smp, b] : before) fmt::format_to(it, " {} |", Fixed(b, 3));
      fmt::format_to(it, "\n");
      for (const auto& k : cols) {
        fmt::format_to(it, "| {} | {} |", k.second, ToString(k.first));
        for (const auto& [smp, b] : before) {
          (void)b;
          fmt::format_to(it, " {} |", Fixed(after[k].count(smp) ? after[k][smp] : NAN, 3));
        }
        fmt::format_to(it, "\n");
      }
    }
  }
  return out;
}

}  // namespace

std::string RunTable(const std::string& dir, TableFormat format) { return TableText(Load(dir), format); }

void WriteRunOutputs(const std::string& dir) {
  const RunData d = Load(dir);
  std::map<long long, const PointRow*> point_of;
  for (const auto& p : d.points) point_of[p.point] = &p;
  const std::vector<std::string> keys = d.points.empty() ? std::vector<std::string>{} : d.points.front().keys;

  // trials.csv: the columns of the column table, the sweep keys after `point`.
  const auto sweep_values = [&](std::string& out, long long point) {
    const PointRow* p = point_of.count(point) ? point_of[point] : nullptr;
    for (std::size_t k = 0; k < keys.size(); ++k) AddField(out, Field(p ? p->values[k] : ""));
  };
  std::string t = "point";
  for (const auto& k : keys) AddField(t, Field(k));
  for (const auto& c : TrialColumns())
    if (c.in_csv && std::string_view(c.name) != "point") AddField(t, c.name);
  t += "\n";
  for (const auto& r : d.trials) {
    t += fmt::format("{}", r.point);
    sweep_values(t, r.point);
    for (const auto& c : TrialColumns())
      if (c.in_csv && std::string_view(c.name) != "point") AddField(t, Field(ColumnText(c, r)));
    t += "\n";
  }
  WriteFileAtomically(dir + "/trials.csv", t);

  // summary.csv: per (point, mode, estimator), each summarized column's statistics.
  std::string s = "point";
  for (const auto& k : keys) AddField(s, Field(k));
  s += ",estimator,mode,trials,usable";
  for (const auto& c : TrialColumns())
    if (c.summarized != Summarized::kNo) s += fmt::format(",{0}_mean,{0}_std,{0}_median", c.name);
  s += ",efficiency_ratio_of_means,efficiency_with_bias_ratio_of_means\n";
  for (const auto& g : GroupTrials(d.trials)) {
    s += fmt::format("{}", g.point);
    sweep_values(s, g.point);
    std::size_t usable = 0;
    for (const TrialRow* r : g.rows) usable += r->usable();
    s += fmt::format(",{},{},{},{}", Field(g.estimator), ToString(g.mode), g.rows.size(), usable);
    for (const auto& c : TrialColumns()) {
      if (c.summarized == Summarized::kNo) continue;
      std::vector<double> v;
      for (const TrialRow* r : g.rows)
        if (c.summarized == Summarized::kAllTrials || r->usable()) v.push_back(ColumnNumber(c, *r));
      const Stats st = Describe(v);
      s += fmt::format(",{},{},{}", NumberText(st.mean), NumberText(st.std), NumberText(st.median));
    }
    const Efficiency eff = EfficiencyRatioOfMeans(g.rows);
    AddField(s, NumberText(eff.noise_only));
    AddField(s, NumberText(eff.with_bias));
    s += "\n";
  }
  WriteFileAtomically(dir + "/summary.csv", s);
  WriteFileAtomically(dir + "/table.md", TableText(d, TableFormat::kMarkdown));
  WriteFileAtomically(dir + "/table.tex", TableText(d, TableFormat::kLatex));
}

}  // namespace gradcomp
