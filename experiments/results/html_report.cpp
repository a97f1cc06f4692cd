#include "experiments/results/html_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <tuple>

#include <stdlib.h>

#include "estimators/estimator.hpp"
#include "experiments/results/plot_script.hpp"
#include "experiments/results/tables.hpp"
#include "model/io/atomic_file.hpp"
#include "model/common.hpp"

namespace gradcomp {

namespace fs = std::filesystem;

std::string HtmlEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

namespace {

std::string Trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return std::string(s.substr(b, e - b + 1));
}

// Cells of a pipe-table line "| a | b |" (outer pipes optional).
std::vector<std::string> PipeCells(std::string_view line) {
  std::string s = Trim(line);
  if (!s.empty() && s.front() == '|') s.erase(0, 1);
  if (!s.empty() && s.back() == '|') s.pop_back();
  std::vector<std::string> cells;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= s.size(); ++i)
    if (i == s.size() || s[i] == '|') {
      cells.push_back(Trim(std::string_view(s).substr(start, i - start)));
      start = i + 1;
    }
  return cells;
}

bool IsSeparatorRow(const std::vector<std::string>& cells) {
  if (cells.empty()) return false;
  for (const auto& c : cells) {
    if (c.empty()) return false;
    for (char ch : c)
      if (ch != '-' && ch != ':') return false;
  }
  return true;
}

std::string TableHtml(const std::vector<std::string>& header, const std::vector<std::string>& align,
                      const std::vector<std::vector<std::string>>& body) {
  auto attr = [&](std::size_t j) {
    return j < align.size() && !align[j].empty() ? fmt::format(" class=\"{}\"", align[j]) : std::string();
  };
  std::string h = "<div class=\"table\"><table>\n<thead><tr>";
  for (std::size_t j = 0; j < header.size(); ++j) h += fmt::format("<th{}>{}</th>", attr(j), HtmlEscape(header[j]));
  h += "</tr></thead>\n<tbody>\n";
  for (const auto& row : body) {
    h += "<tr>";
    for (std::size_t j = 0; j < row.size(); ++j) h += fmt::format("<td{}>{}</td>", attr(j), HtmlEscape(row[j]));
    h += "</tr>\n";
  }
  return h + "</tbody></table></div>\n";
}

}  // namespace

std::string MarkdownToHtml(std::string_view markdown) {
  std::vector<std::string> lines;
  {
    std::string cur;
    for (char c : markdown) {
      if (c == '\n') {
        lines.push_back(cur);
        cur.clear();
      } else {
        cur += c;
      }
    }
    if (!cur.empty()) lines.push_back(cur);
  }
  std::string html, para;
  auto flush_para = [&] {
    if (!para.empty()) html += "<p>" + HtmlEscape(para) + "</p>\n";
    para.clear();
  };
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string line = Trim(lines[i]);
    if (line.empty()) {
      flush_para();
      continue;
    }
    if (line.front() == '#') {
      flush_para();
      std::size_t level = 0;
      while (level < line.size() && line[level] == '#') ++level;
      // Page headings are h1 (the report's title) and h2 (its sections): table.md's
      // "##" becomes h3, "###" h4.
      const std::size_t h = std::min<std::size_t>(6, level + 1);
      html += fmt::format("<h{0}>{1}</h{0}>\n", h, HtmlEscape(Trim(std::string_view(line).substr(level))));
      continue;
    }
    if (line.front() == '|' && i + 1 < lines.size() && IsSeparatorRow(PipeCells(lines[i + 1]))) {
      flush_para();
      const auto header = PipeCells(line);
      std::vector<std::string> align;
      for (const auto& c : PipeCells(lines[i + 1]))
        align.push_back(c.back() == ':' ? (c.front() == ':' ? "center" : "num") : "");
      std::vector<std::vector<std::string>> body;
      i += 2;
      for (; i < lines.size() && !Trim(lines[i]).empty() && Trim(lines[i]).front() == '|'; ++i)
        body.push_back(PipeCells(lines[i]));
      --i;
      html += TableHtml(header, align, body);
      continue;
    }
    if (!para.empty()) para += ' ';
    para += line;
  }
  flush_para();
  return html;
}

std::vector<std::vector<std::string>> ReadCsvFile(const std::string& path) {
  const std::string text = ReadWholeFile(path, "a CSV file");
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> row;
  std::string field;
  bool quoted = false, any = false;
  long long line = 1, quote_line = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        if (c == '\n') ++line;
        field += c;
      }
      continue;
    }
    if (c == '"') {
      quoted = true;
      quote_line = line;
      any = true;
    } else if (c == ',') {
      row.push_back(field);
      field.clear();
      any = true;
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      if (any || !field.empty()) {
        row.push_back(field);
        rows.push_back(row);
      }
      row.clear();
      field.clear();
      any = false;
      ++line;
    } else {
      field += c;
      any = true;
    }
  }
  if (quoted) throw InputError(fmt::format("{}:{}: unterminated quoted field", path, quote_line));
  if (any || !field.empty()) {
    row.push_back(field);
    rows.push_back(row);
  }
  return rows;
}

std::vector<ReportFigure> DrawReportFigures(const std::string& run_dir, std::string* note) {
  std::vector<ReportFigure> figures;
  const std::string script = FindPlotScript();
  if (script.empty()) {
    *note = "scripts/plot.py was not found, so the report has no figures.";
    return figures;
  }
  if (!PythonHasMatplotlib()) {
    *note = "python3 with matplotlib and numpy is not available (scripts/install-deps.sh installs them), so the "
            "report has no figures.";
    return figures;
  }
  std::error_code ec;
  std::string pattern = (fs::temp_directory_path(ec) / "gradcomp-report-XXXXXX").string();
  if (ec || ::mkdtemp(pattern.data()) == nullptr) {
    *note = "cannot create a temporary directory for the figures, so the report has no figures.";
    return figures;
  }
  const fs::path tmp(pattern);
  const int rc = RunPlotScript(script, run_dir, tmp.string(), "svg", /*quiet=*/true);
  if (rc != 0) {
    *note = fmt::format("the plot script failed (exit status {}), so the report has no figures.", rc);
  } else {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(tmp, ec))
      if (e.path().extension() == ".svg") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      std::string svg = ReadWholeFile(f.string(), "an SVG figure");
      // Inline SVG: drop the XML prolog and DOCTYPE, keep the <svg> element.
      const auto at = svg.find("<svg");
      if (at == std::string::npos) continue;
      svg.erase(0, at);
      figures.push_back({f.stem().string(), svg});
    }
    if (figures.empty()) *note = "the plot script drew no figure for this run.";
  }
  fs::remove_all(tmp, ec);
  return figures;
}

namespace {

constexpr const char* kStyle = R"(
:root { color-scheme: light; }
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; margin: 0 auto;
       max-width: 72rem; padding: 0.75rem 1rem 3rem; line-height: 1.45; color: #1b1b1b; background: #fff; }
h1 { font-size: 1.5rem; margin: 0.5rem 0; overflow-wrap: anywhere; }
h2 { font-size: 1.25rem; border-bottom: 1px solid #ccc; margin-top: 2rem; }
h3 { font-size: 1.1rem; } h4 { font-size: 1rem; }
nav ul { padding-left: 1.2rem; columns: 2 12rem; }
.table { overflow-x: auto; margin: 0.5rem 0 1rem; }
table { border-collapse: collapse; font-size: 0.85rem; }
th, td { border: 1px solid #ddd; padding: 0.2rem 0.45rem; text-align: left; vertical-align: top; }
th { background: #f3f3f3; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; }
td.center, th.center { text-align: center; }
figure { margin: 1rem 0; }
figure svg { width: 100%; height: auto; display: block; }
figcaption { font-size: 0.85rem; color: #555; }
pre { background: #f7f7f7; padding: 0.5rem; overflow-x: auto; font-size: 0.8rem; white-space: pre-wrap; }
.note { color: #7a4b00; }
dl.facts { display: grid; grid-template-columns: max-content 1fr; gap: 0.1rem 1rem; font-size: 0.9rem; }
dl.facts dt { font-weight: 600; } dl.facts dd { margin: 0; overflow-wrap: anywhere; }
@media print { nav { display: none; } h2 { break-after: avoid; } figure, tr { break-inside: avoid; }
               body { max-width: none; } .table { overflow: visible; } }
)";

std::string JsonText(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

// Index of a column by name, or -1.
int Column(const std::vector<std::string>& header, const std::string& name) {
  const auto it = std::find(header.begin(), header.end(), name);
  return it == header.end() ? -1 : static_cast<int>(it - header.begin());
}


struct Trials {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string Get(const std::vector<std::string>& row, const std::string& col) const {
    const int j = Column(header, col);
    return j >= 0 && j < static_cast<int>(row.size()) ? row[static_cast<std::size_t>(j)] : std::string();
  }
};

std::string StatusSection(const Trials& t) {
  if (Column(t.header, "status") < 0 || Column(t.header, "estimator") < 0)
    return "<p class=\"note\">trials.csv has no status or estimator column.</p>\n";
  const bool has_usable = Column(t.header, "usable") >= 0;
  std::vector<std::string> statuses;  // in order of first appearance
  std::vector<std::pair<std::string, std::string>> keys;
  std::map<std::pair<std::string, std::string>, std::map<std::string, long long>> counts;
  std::map<std::tuple<std::string, std::string, std::string, std::string>, long long> failures;
  for (const auto& row : t.rows) {
    const std::string status = t.Get(row, "status");
    const std::pair<std::string, std::string> key{t.Get(row, "estimator"), t.Get(row, "mode")};
    if (std::find(statuses.begin(), statuses.end(), status) == statuses.end()) statuses.push_back(status);
    if (!counts.count(key)) keys.push_back(key);
    ++counts[key][status];
    const bool failed = has_usable ? t.Get(row, "usable") == "0" || t.Get(row, "usable") == "false"
                                   : !IsUsable(SolveStatusFromString(status));  // older runs: no usable column
    if (failed) ++failures[{key.first, key.second, status, t.Get(row, "message")}];
  }
  std::vector<std::string> header = {"estimator", "mode"};
  std::vector<std::string> align = {"", ""};
  for (const auto& s : statuses) {
    header.push_back(s);
    align.push_back("num");
  }
  std::vector<std::vector<std::string>> body;
  for (const auto& k : keys) {
    std::vector<std::string> r = {k.first, k.second};
    for (const auto& s : statuses) {
      const auto it = counts[k].find(s);
      r.push_back(it == counts[k].end() ? "0" : std::to_string(it->second));
    }
    body.push_back(r);
  }
  std::string h = "<p>Trials per estimator, mode and solver status.</p>\n" + TableHtml(header, align, body);
  if (failures.empty()) {
    h += "<p>No trial failed.</p>\n";
  } else {
    std::vector<std::vector<std::string>> fb;
    for (const auto& [k, n] : failures)
      fb.push_back({std::get<0>(k), std::get<1>(k), std::get<2>(k), std::to_string(n), std::get<3>(k)});
    h += "<h3>Failures and their messages</h3>\n" +
         TableHtml({"estimator", "mode", "status", "trials", "message"}, {"", "", "", "num", ""}, fb);
  }
  return h;
}

std::string IdentifiabilitySection(const Trials& t) {
  const int rank = Column(t.header, "rank"), ach = Column(t.header, "achievable_comp_percent"),
            crlb = Column(t.header, "crlb_theta");
  if (rank < 0 && ach < 0 && crlb < 0)
    return "<p class=\"note\">trials.csv has no identifiability columns (rank, achievable_comp_percent, "
           "crlb_theta).</p>\n";
  struct Acc {
    std::set<std::string> ranks;
    std::vector<double> achievable, crlb, bias;
  };
  std::vector<std::string> modes;
  std::map<std::string, Acc> by_mode;
  for (const auto& row : t.rows) {
    const std::string mode = t.Get(row, "mode");
    if (!by_mode.count(mode)) modes.push_back(mode);
    Acc& a = by_mode[mode];
    const std::string r = t.Get(row, "rank");
    if (!r.empty() && r != "-1") a.ranks.insert(r);
    auto num = [&](const std::string& col, std::vector<double>& out) {
      const std::string v = t.Get(row, col);
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (!v.empty() && end && *end == '\0' && std::isfinite(x)) out.push_back(x);
    };
    num("achievable_comp_percent", a.achievable);
    num("crlb_theta", a.crlb);
    num("bias_theta", a.bias);
  }
  auto range = [](std::vector<double> v, const char* f) -> std::string {
    if (v.empty()) return "–";
    std::sort(v.begin(), v.end());
    const double med = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
    return fmt::format(fmt::runtime(f), med, v.front(), v.back());
  };
  std::vector<std::vector<std::string>> body;
  for (const auto& m : modes) {
    const Acc& a = by_mode[m];
    std::string ranks;
    for (const auto& r : a.ranks) ranks += (ranks.empty() ? "" : ", ") + r;
    body.push_back({m, ranks.empty() ? "–" : ranks, range(a.achievable, "{:.1f} ({:.1f} – {:.1f})"),
                    range(a.crlb, "{:.3g} ({:.3g} – {:.3g})"), range(a.bias, "{:.3g} ({:.3g} – {:.3g})")});
  }
  return "<p>Per mode over every trial: the numerical ranks the estimators reported (of the model's "
         "parameters), the best compensation of the test rows with what the calibration rows identify "
         "(median, range), the Cramér–Rao bound on the identifiable parameters (median, range; 0 for "
         "noise-free data) and the model error's bias of the least-squares optimum beside it (median, range; "
         "0 in reference mode; the expected squared error is CRLB² + bias²).</p>\n" +
         TableHtml({"mode", "rank", "achievable comp (%)", "CRLB θ", "model-error bias θ"},
                   {"", "", "num", "num", "num"}, body);
}

std::string ManifestSection(const nlohmann::json& m) {
  std::string h = "<dl class=\"facts\">\n";
  for (const char* key : {"experiment", "experiment_file", "version", "git_commit", "compiler", "host", "threads",
                          "start_time", "end_time", "trials_done", "trials_total", "shard"}) {
    if (!m.contains(key)) continue;
    h += fmt::format("<dt>{}</dt><dd>{}</dd>\n", HtmlEscape(key), HtmlEscape(JsonText(m[key])));
  }
  if (m.contains("libraries") && m["libraries"].is_object())
    for (const auto& [lib, ver] : m["libraries"].items())
      h += fmt::format("<dt>{}</dt><dd>{}</dd>\n", HtmlEscape(lib), HtmlEscape(JsonText(ver)));
  h += "</dl>\n";
  for (const auto& [key, v] : m.items()) {
    static const std::set<std::string> shown = {"experiment", "experiment_file", "version", "git_commit",
                                                "compiler", "host", "threads", "start_time", "end_time",
                                                "trials_done", "trials_total", "shard", "libraries",
                                                "resolved_experiment"};
    if (shown.count(key)) continue;
    h += fmt::format("<h3>{}</h3>\n<pre>{}</pre>\n", HtmlEscape(key), HtmlEscape(v.dump(2)));
  }
  return h;
}

}  // namespace

std::string BuildRunReport(const std::string& run_dir, const std::vector<ReportFigure>& figures,
                           const std::string& figures_note) {
  const fs::path dir(run_dir);
  const fs::path manifest_path = dir / "manifest.json", trials_path = dir / "trials.csv";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(fmt::format("{}: not a run directory", run_dir));
  for (const auto& p : {manifest_path, trials_path})
    if (!fs::exists(p, ec))
      throw InputError(fmt::format("{}: not a run directory ({} is missing)", run_dir, p.filename().string()));
  nlohmann::json manifest;
  {
    const std::string text = ReadWholeFile(manifest_path.string(), "a run's manifest (JSON)");
    try {
      manifest = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      throw InputError(fmt::format("{}: not valid JSON ({})", manifest_path.string(), e.what()));
    }
  }
  if (!manifest.is_object()) throw InputError(fmt::format("{}: expected a JSON object", manifest_path.string()));
  Trials trials;
  {
    auto rows = ReadCsvFile(trials_path.string());
    if (rows.empty()) throw InputError(fmt::format("{}: empty (expected a header row)", trials_path.string()));
    trials.header = rows.front();
    trials.rows.assign(rows.begin() + 1, rows.end());
  }
  const std::string name = manifest.contains("experiment") ? JsonText(manifest["experiment"]) : run_dir;
  const std::string table = RunTable(run_dir, TableFormat::kMarkdown);

  std::string h;
  h += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
       "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
  h += fmt::format("<title>gradcomp run report: {}</title>\n<style>{}</style>\n</head>\n<body>\n", HtmlEscape(name),
                   kStyle);
  h += fmt::format("<header><h1>gradcomp run report: <span id=\"experiment-name\">{}</span></h1>\n",
                   HtmlEscape(name));
  h += fmt::format("<p>{} of {} trials; gradcomp {}{}; {} – {}.</p></header>\n",
                   HtmlEscape(manifest.contains("trials_done") ? JsonText(manifest["trials_done"]) : "?"),
                   HtmlEscape(manifest.contains("trials_total") ? JsonText(manifest["trials_total"]) : "?"),
                   HtmlEscape(manifest.contains("version") ? JsonText(manifest["version"]) : "?"),
                   manifest.contains("git_commit") && !JsonText(manifest["git_commit"]).empty()
                       ? " (" + HtmlEscape(JsonText(manifest["git_commit"])) + ")"
                       : std::string(),
                   HtmlEscape(manifest.contains("start_time") ? JsonText(manifest["start_time"]) : "?"),
                   HtmlEscape(manifest.contains("end_time") ? JsonText(manifest["end_time"]) : "?"));
  h += "<nav><ul><li><a href=\"#tables\">Tables</a></li><li><a href=\"#figures\">Figures</a></li>"
       "<li><a href=\"#status\">Status per estimator</a></li><li><a href=\"#identifiability\">Identifiability"
       "</a></li><li><a href=\"#manifest\">Manifest</a></li><li><a href=\"#experiment\">Experiment</a></li>"
       "</ul></nav>\n";
  h += "<section id=\"tables\"><h2>Tables</h2>\n" + MarkdownToHtml(table) + "</section>\n";
  h += "<section id=\"figures\"><h2>Figures</h2>\n";
  if (!figures_note.empty()) h += "<p class=\"note\">" + HtmlEscape(figures_note) + "</p>\n";
  for (const auto& f : figures)
    h += fmt::format("<figure id=\"figure-{0}\">\n{1}\n<figcaption>{0}</figcaption></figure>\n", HtmlEscape(f.name),
                     f.svg);
  h += "</section>\n";
  h += "<section id=\"status\"><h2>Status per estimator</h2>\n" + StatusSection(trials) + "</section>\n";
  h += "<section id=\"identifiability\"><h2>Identifiability</h2>\n" + IdentifiabilitySection(trials) +
       "</section>\n";
  h += "<section id=\"manifest\"><h2>Manifest</h2>\n" + ManifestSection(manifest) + "</section>\n";
  h += "<section id=\"experiment\"><h2>Experiment</h2>\n";
  if (manifest.contains("resolved_experiment"))
    h += "<p>The experiment as resolved for the run (TOML).</p>\n<pre>" +
         HtmlEscape(JsonText(manifest["resolved_experiment"])) + "</pre>\n";
  else
    h += "<p class=\"note\">The manifest holds no resolved experiment.</p>\n";
  h += "</section>\n</body>\n</html>\n";
  return h;
}

std::string WriteRunReport(const std::string& run_dir, const std::string& out_path) {
  std::string note;
  BuildRunReport(run_dir, {}, "");  // bad input is reported before anything is drawn
  const auto figures = DrawReportFigures(run_dir, &note);
  WriteFileAtomically(out_path, BuildRunReport(run_dir, figures, note));
  return out_path;
}

}  // namespace gradcomp
