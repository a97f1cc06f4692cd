// The run report: one self-contained HTML page of a run directory (no network, no
// scripts, no external fonts or images): the experiment, the manifest, every table,
// the figures inline as SVG, per-estimator status counts with the failure messages,
// and the identifiability summary. Readable on a phone and printable.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace gradcomp {

// Text for HTML element content and attribute values: & < > " ' escaped.
std::string HtmlEscape(std::string_view text);

// The subset of Markdown that table.md uses, as HTML: "#"-headings, paragraphs and
// pipe tables (with the separator row's alignment). Every piece of text is escaped.
std::string MarkdownToHtml(std::string_view markdown);

// A CSV file as rows of fields (RFC 4180 quoting: "a,b", doubled quotes, newlines
// inside quotes). Throws InputError naming the file and line for an unterminated quote.
std::vector<std::vector<std::string>> ReadCsvFile(const std::string& path);

struct ReportFigure {
  std::string name;  // e.g. "comp_by_estimator"
  std::string svg;   // an <svg> element (no XML prolog)
};

// The figures of a run directory drawn by the plot script as SVG, in a temporary
// directory removed afterwards. Empty, with `note` saying why, when the plot script or
// python3 with matplotlib is not available or the script fails.
std::vector<ReportFigure> DrawReportFigures(const std::string& run_dir, std::string* note);

// The page. Throws InputError when run_dir holds no run (no manifest.json or trials.csv).
std::string BuildRunReport(const std::string& run_dir, const std::vector<ReportFigure>& figures,
                           const std::string& figures_note);

// Draws the figures and writes the page to out_path atomically. Returns out_path.
std::string WriteRunReport(const std::string& run_dir, const std::string& out_path);

}  // namespace gradcomp
