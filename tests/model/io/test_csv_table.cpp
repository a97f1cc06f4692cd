// CSV tables in the dialects spreadsheets write, and the refusals where reading would
// be a guess.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "model/io/csv_table.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;

TEST(CsvTable, CommaSeparatedWithCommentsAndMissingValues) {
  const ColumnTable t = ParseCsvTable("# note\nt,b1x\n0,1.5\n0.1,\n0.2,nan\n", "a.csv");
  ASSERT_EQ(t.names, (std::vector<std::string>{"t", "b1x"}));
  EXPECT_EQ(t.columns[1][0], 1.5);
  EXPECT_TRUE(std::isnan(t.columns[1][1]));
  EXPECT_TRUE(std::isnan(t.columns[1][2]));
  EXPECT_EQ(t.line_of_row[1], 4u);
}

TEST(CsvTable, SemicolonsWithDecimalCommasQuotesTrailingColumnAndCrlf) {
  const std::string text = "\xEF\xBB\xBF\"t\";\"b1x\";\"b 1;y\";\r\n0;1,5;-2,25;\r\n0,1;3;4e2;\r\n";
  const ColumnTable t = ParseCsvTable(text, "excel.csv");
  ASSERT_EQ(t.names, (std::vector<std::string>{"t", "b1x", "b 1;y"}));
  EXPECT_EQ(t.columns[0][1], 0.1);
  EXPECT_EQ(t.columns[1][0], 1.5);
  EXPECT_EQ(t.columns[2][0], -2.25);
  EXPECT_EQ(t.columns[2][1], 400.0);
}

TEST(CsvTable, TabsAndQuotedQuotes) {
  const ColumnTable t = ParseCsvTable("a\t\"say \"\"b\"\"\"\n1\t2\n", "t.tsv");
  ASSERT_EQ(t.names, (std::vector<std::string>{"a", "say \"b\""}));
  EXPECT_EQ(t.columns[1][0], 2.0);
}

TEST(CsvTable, RefusesGuessesNamingTheOption) {
  std::string m = InputErrorMessage([] { ParseCsvTable("t;b1x,b1y\n1;2,3\n", "mixed.csv"); });
  EXPECT_TRUE(Contains(m, "more than one kind of separator")) << m;
  EXPECT_TRUE(Contains(m, "--separator")) << m;
  m = InputErrorMessage([] { ParseCsvTable("t;b1x\n1;1.234,5\n", "thousands.csv"); });
  EXPECT_TRUE(Contains(m, "--decimal")) << m;
  m = InputErrorMessage([] { ParseCsvTable("t;b1x\n1,5;2.5\n", "both.csv"); });
  EXPECT_TRUE(Contains(m, "--decimal")) << m;
  CsvDialect d;
  d.decimal = ',';
  d.separator = ',';
  m = InputErrorMessage([&] { ParseCsvTable("t,b1x\n1,2\n", "c.csv", d); });
  EXPECT_TRUE(Contains(m, "decimal commas cannot be read")) << m;
}

TEST(CsvTable, ExplicitDialectReadsWhatDetectionRefuses) {
  CsvDialect d;
  d.separator = ';';
  const ColumnTable t = ParseCsvTable("t;b1x,b1y\n1;2\n", "named.csv", d);
  ASSERT_EQ(t.names, (std::vector<std::string>{"t", "b1x,b1y"}));
  d.decimal = '.';
  const ColumnTable u = ParseCsvTable("t;b1x\n1;2.5\n", "dot.csv", d);
  EXPECT_EQ(u.columns[1][0], 2.5);
}

// Text in a column is refused where the column is read, naming its first such field;
// a column no one reads may hold text (a note, a segment label).
TEST(CsvTable, TextIsAnErrorOnlyInAColumnThatIsRead) {
  const ColumnTable t = ParseCsvTable("t,note,b1x\n1,seg1,2\n2,seg1,3\n3,seg2,abc\n", "bad.csv");
  ASSERT_EQ(t.columns.size(), 3u);
  EXPECT_EQ(t.Numeric(0), (std::vector<double>{1, 2, 3}));
  std::string m = InputErrorMessage([&] { t.Numeric(1); });
  EXPECT_TRUE(Contains(m, "bad.csv: line 2, column 2 (note): expected a number, got 'seg1'")) << m;
  m = InputErrorMessage([&] { t.Numeric(2); });
  EXPECT_TRUE(Contains(m, "bad.csv: line 4, column 3 (b1x): expected a number, got 'abc'")) << m;
  EXPECT_TRUE(std::isnan(t.columns[2][2]));
  EXPECT_EQ(t.columns[2][1], 3.0);
}

TEST(CsvTable, BadInputNamesLineAndColumn) {
  std::string m = InputErrorMessage([] { ParseCsvTable("t,b1x\n1,2,3\n", "long.csv"); });
  EXPECT_TRUE(Contains(m, "line 2: 3 fields, expected 2")) << m;
  m = InputErrorMessage([] { ParseCsvTable("t,,b1x\n1,2,3\n", "empty.csv"); });
  EXPECT_TRUE(Contains(m, "empty column name")) << m;
  m = InputErrorMessage([] { ParseCsvTable("t,\"b1x\n", "open.csv"); });
  EXPECT_TRUE(Contains(m, "not closed")) << m;
}

}  // namespace
}  // namespace gradcomp
