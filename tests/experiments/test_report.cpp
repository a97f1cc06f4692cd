// gradcomp report: the self-contained HTML page of a run directory.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <string_view>
#include <vector>
#include <string>

#include "cli_support.hpp"
#include "experiments/results/html_report.hpp"
#include "experiments/tiny_experiment.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// Every src= and href= attribute value and url(...) argument of a (lower-cased) page.
std::vector<std::string> References(const std::string& low) {
  std::vector<std::string> refs;
  for (const std::string key : {"src=", "href=", "url("}) {
    for (auto pos = low.find(key); pos != std::string::npos; pos = low.find(key, pos + 1)) {
      std::size_t i = pos + key.size();
      while (i < low.size() && low[i] == ' ') ++i;
      if (i < low.size() && (low[i] == '"' || low[i] == '\'')) ++i;
      std::size_t j = i;
      while (j < low.size() && std::string_view("\"') >").find(low[j]) == std::string_view::npos) ++j;
      refs.push_back(low.substr(i, j - i));
    }
  }
  return refs;
}

TEST(HtmlEscape, EscapesEveryMarkupCharacter) {
  EXPECT_EQ(HtmlEscape("<a href=\"x\">'&'</a>"), "&lt;a href=&quot;x&quot;&gt;&#39;&amp;&#39;&lt;/a&gt;");
  EXPECT_EQ(HtmlEscape("plain ± text"), "plain ± text");
}

TEST(MarkdownToHtml, PipeTableWithAlignmentHeadingsAndEscapedText) {
  const std::string md =
      "## run <b>x</b>\n\nSome text\ncontinued.\n\n| mode | comp (%) |\n|---|---:|\n| a<script> | 1.5 |\n"
      "| b | 2 |\n\nafter\n";
  const std::string html = MarkdownToHtml(md);
  EXPECT_TRUE(Contains(html, "<h3>run &lt;b&gt;x&lt;/b&gt;</h3>")) << html;
  EXPECT_TRUE(Contains(html, "<p>Some text continued.</p>")) << html;
  EXPECT_TRUE(Contains(html, "<th>mode</th><th class=\"num\">comp (%)</th>")) << html;
  EXPECT_TRUE(Contains(html, "<td>a&lt;script&gt;</td><td class=\"num\">1.5</td>")) << html;
  EXPECT_TRUE(Contains(html, "<td>b</td><td class=\"num\">2</td>")) << html;
  EXPECT_TRUE(Contains(html, "<p>after</p>")) << html;
  EXPECT_FALSE(Contains(html, "<script")) << html;
}

TEST(ReadCsvFile, QuotedFieldsWithCommasQuotesAndNewlines) {
  test::TempDir dir;
  test::WriteFile(dir.File("a.csv"), "x,y,z\r\n1,\"a,b\",\"say \"\"hi\"\"\"\n2,\"two\nlines\",\n");
  const auto rows = ReadCsvFile(dir.File("a.csv"));
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"x", "y", "z"}));
  EXPECT_EQ(rows[1], (std::vector<std::string>{"1", "a,b", "say \"hi\""}));
  EXPECT_EQ(rows[2], (std::vector<std::string>{"2", "two\nlines", ""}));
  test::WriteFile(dir.File("b.csv"), "x\n1\n\"open\n");
  const std::string msg = test::InputErrorMessage([&] { ReadCsvFile(dir.File("b.csv")); });
  EXPECT_TRUE(Contains(msg, "b.csv:3: unterminated quoted field")) << msg;
}

// A tiny run whose experiment name and estimator settings carry markup.
class ReportCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    std::string exp = test::kTinyExperiment;
    exp.replace(exp.find("name = \"tiny\""), std::string("name = \"tiny\"").size(),
                "name = \"<script>alert(1)</script>\"");
    exp.replace(exp.find("repetitions = 3"), std::string("repetitions = 3").size(), "repetitions = 2");
    exp += "[estimators]\nnames = [\"lls\", \"ga\"]\n[estimators.ga]\ngenerations = 20\n";
    test::WriteFile(dir_->File("e.toml"), exp);
    run_ = RunCli(dir_->path().string(), "run e.toml --out run --quiet");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static test::TempDir* dir_;
  static test::CliResult run_;
};
test::TempDir* ReportCli::dir_ = nullptr;
test::CliResult ReportCli::run_;

TEST_F(ReportCli, WritesOneSelfContainedPageWithEverySection) {
  ASSERT_EQ(run_.status, 0) << run_.err;
  const auto r = RunCli(dir_->path().string(), "report run --out page.html");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string html = test::ReadFile(dir_->File("page.html"));
  for (const char* id : {"tables", "figures", "status", "identifiability", "manifest", "experiment"})
    EXPECT_TRUE(Contains(html, std::string("<section id=\"") + id + "\">")) << id;
  // Both modes and both estimators in the comparison and status tables.
  EXPECT_TRUE(Contains(html, "<td>constraint</td><td>lls</td>")) << "comparison table";
  EXPECT_TRUE(Contains(html, "<td>ga</td><td>reference</td>")) << "status table";
  // Nothing is loaded from elsewhere: no script, no external reference of any kind.
  const std::string low = Lower(html);
  EXPECT_FALSE(Contains(low, "<script"));
  EXPECT_FALSE(Contains(low, "<link"));
  EXPECT_FALSE(Contains(low, "@import"));
  // Links, sources and CSS/SVG url() only point inside the page (#id).
  const std::vector<std::string> refs = References(low);
  for (const auto& target : refs)
    EXPECT_TRUE(!target.empty() && target[0] == '#') << "reference outside the page: " << target;
  EXPECT_FALSE(refs.empty()) << "the contents' links are references too";
}

TEST_F(ReportCli, MarkupFromTheExperimentIsShownAsTextNeverRun) {
  ASSERT_EQ(run_.status, 0) << run_.err;
  const auto r = RunCli(dir_->path().string(), "report run");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string html = test::ReadFile(dir_->File("run/report.html"));
  EXPECT_TRUE(Contains(html, "&lt;script&gt;alert(1)&lt;/script&gt;"));
  EXPECT_FALSE(Contains(Lower(html), "<script"));
}

TEST_F(ReportCli, FiguresAreInlineSvgWhenMatplotlibIsThere) {
  ASSERT_EQ(run_.status, 0) << run_.err;
  if (std::system("/usr/bin/python3 -c 'import matplotlib, numpy' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "python3-matplotlib is not installed";
  const auto r = RunCli(dir_->path().string(), "report run --out fig.html");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string html = test::ReadFile(dir_->File("fig.html"));
  EXPECT_TRUE(Contains(html, "<figure id=\"figure-comp_by_estimator\">\n<svg")) << "inline SVG figure";
  EXPECT_FALSE(Contains(html, "<?xml")) << "the XML prolog is dropped";
}

TEST(ReportCliErrors, NotARunDirectoryIsBadInputAndWritesNothing) {
  test::TempDir dir;
  std::filesystem::create_directory(dir.path() / "empty");
  auto r = RunCli(dir.path().string(), "report empty --out page.html");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "empty: not a run directory (manifest.json is missing)")) << r.err;
  r = RunCli(dir.path().string(), "report missing");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "missing: not a run directory")) << r.err;
  EXPECT_EQ(dir.Entries(), std::vector<std::string>{"empty"});
}

}  // namespace
}  // namespace gradcomp
