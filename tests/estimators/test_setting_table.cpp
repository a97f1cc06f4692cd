// The settings tables: ranges as written (boundaries open or closed, types, choices), and
// for every registered estimator that its table is what CheckOptions enforces: each
// row's documented default is accepted, a value beyond a documented bound is refused
// naming the key, and a key outside the table is refused.
#include <gtest/gtest.h>

#include <charconv>
#include <cstdio>
#include <cmath>
#include <stdexcept>

#include "estimators/registry.hpp"
#include "estimators/setting_table.hpp"

namespace gradcomp {
namespace {

SettingSpec Row(SettingType t, std::string range) { return {"x", t, "", std::move(range), ""}; }

TEST(SettingTable, NumericRangesHonourOpenAndClosedEnds) {
  const SettingSpec open_closed = Row(SettingType::kNumber, "(0, 1]");
  EXPECT_NE(CheckSettingValue(open_closed, "0"), "");
  EXPECT_EQ(CheckSettingValue(open_closed, "1e-300"), "");
  EXPECT_EQ(CheckSettingValue(open_closed, "1"), "");
  EXPECT_NE(CheckSettingValue(open_closed, "1.0000001"), "");
  EXPECT_NE(CheckSettingValue(open_closed, "nan"), "");
  EXPECT_NE(CheckSettingValue(open_closed, "inf"), "");
  EXPECT_NE(CheckSettingValue(open_closed, "0.5x"), "");
  const SettingSpec at_least = Row(SettingType::kNumber, ">= 0");
  EXPECT_EQ(CheckSettingValue(at_least, "0"), "");
  EXPECT_NE(CheckSettingValue(at_least, "-1e-12"), "");
  const SettingSpec above = Row(SettingType::kNumber, "> 0");
  EXPECT_NE(CheckSettingValue(above, "0"), "");
  EXPECT_EQ(CheckSettingValue(above, "1e-12"), "");
  EXPECT_EQ(CheckSettingValue(Row(SettingType::kNumber, ""), "-1e300"), "");
  EXPECT_EQ(RangeText(Row(SettingType::kNumber, "")), "any");
}

TEST(SettingTable, IntegersBooleansChoicesAndTheirMessages) {
  const SettingSpec pop = Row(SettingType::kInteger, "[5, 100000]");
  EXPECT_EQ(CheckSettingValue(pop, "5"), "");
  EXPECT_EQ(CheckSettingValue(pop, "100000"), "");
  EXPECT_EQ(CheckSettingValue(pop, "3"), "expected an integer in [5, 100000], got '3'");
  EXPECT_NE(CheckSettingValue(pop, "16.5"), "");
  EXPECT_NE(CheckSettingValue(pop, "100001"), "");
  const SettingSpec flag = Row(SettingType::kBool, "");
  for (const char* v : {"true", "false", "1", "0"}) EXPECT_EQ(CheckSettingValue(flag, v), "") << v;
  EXPECT_EQ(CheckSettingValue(flag, "yes"), "expected true or false, got 'yes'");
  EXPECT_EQ(RangeText(flag), "true | false");
  const SettingSpec coding = Row(SettingType::kChoice, "gray | binary");
  EXPECT_EQ(CheckSettingValue(coding, "binary"), "");
  EXPECT_EQ(CheckSettingValue(coding, "Gray"), "expected gray | binary, got 'Gray'");
  EXPECT_THROW(RangeText(Row(SettingType::kNumber, "[1, ")), std::logic_error);
  EXPECT_THROW(RangeText(Row(SettingType::kNumber, "[2, 1]")), std::logic_error);
}

// A number just beyond a documented bound (a finite end of "[a, b]", "> a", ...).
std::vector<std::string> JustOutside(const SettingSpec& s) {
  std::vector<std::string> out;
  const std::string r = s.range;
  auto num = [](const std::string& t) {
    double v = 0;
    std::from_chars(t.data(), t.data() + t.size(), v);
    return v;
  };
  auto text = [&](double v) {
    if (s.type == SettingType::kInteger) return std::to_string(static_cast<long long>(v));
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return std::string(buf);
  };
  const double step_int = 1.0;
  if (!r.empty() && (r[0] == '[' || r[0] == '(')) {
    const auto comma = r.find(',');
    const double lo = num(r.substr(1, comma - 1));
    const double hi = num(r.substr(comma + 2, r.size() - comma - 3));
    const bool integer = s.type == SettingType::kInteger;
    out.push_back(text(r[0] == '(' ? lo : integer ? lo - step_int : std::nextafter(lo, -1e300)));
    out.push_back(text(r.back() == ')' ? hi : integer ? hi + step_int : std::nextafter(hi, 1e300)));
  } else if (r.rfind(">=", 0) == 0) {
    const double lo = num(r.substr(3));
    out.push_back(text(s.type == SettingType::kInteger ? lo - 1 : std::nextafter(lo, -1e300)));
  } else if (r.rfind(">", 0) == 0) {
    out.push_back(text(num(r.substr(2))));
  }
  return out;
}

bool IsPlainValue(const SettingSpec& s) {
  if (s.default_text.empty()) return false;
  return CheckSettingValue(s, s.default_text).empty();
}

TEST(SettingTable, EveryEstimatorEnforcesExactlyItsDocumentedTable) {
  int rows = 0, refusals = 0;
  for (const EstimatorInfo& info : DefaultRegistry().List()) {
    const auto est = DefaultRegistry().Create(info.name);
    ASSERT_FALSE(info.backend.empty()) << info.name;
    for (const SettingSpec& s : info.settings) {
      ++rows;
      EXPECT_NO_THROW(RangeText(s)) << info.name << " " << s.name;
      EXPECT_FALSE(s.description.empty()) << info.name << " " << s.name;
      EXPECT_FALSE(s.default_text.empty()) << info.name << " " << s.name;
      if (IsPlainValue(s)) {
        EstimatorOptions o;
        o.settings.Set(s.name, s.default_text);
        EXPECT_NO_THROW(est->CheckOptions(o)) << info.name << " " << s.name << "=" << s.default_text;
      }
      for (const std::string& v : JustOutside(s)) {
        EstimatorOptions o;
        o.settings.Set(s.name, v);
        try {
          est->CheckOptions(o);
          ADD_FAILURE() << info.name << ": " << s.name << "=" << v << " accepted, outside " << s.range;
        } catch (const InputError& e) {
          ++refusals;
          EXPECT_NE(std::string(e.what()).find("'" + s.name + "'"), std::string::npos) << e.what();
        }
      }
    }
    EstimatorOptions o;
    o.settings.Set("no_such_setting", "1");
    EXPECT_THROW(est->CheckOptions(o), InputError) << info.name;
  }
  EXPECT_GT(rows, 60);      // lls 2, gls 2, ga 10, ceres 5, ipopt 2, cmaes 3, and every NLopt algorithm
  EXPECT_GT(refusals, 60);  // most rows have a finite bound
}

TEST(SettingTable, AGenericLimitAndTheSettingThatStandsForItAreGivenOnce) {
  for (const char* name : {"ga", "cmaes"}) {
    const auto est = DefaultRegistry().Create(name);
    EstimatorOptions o;
    o.settings.Set("generations", "100");
    EXPECT_NO_THROW(est->CheckOptions(o)) << name;  // the setting alone
    o.max_iterations = 100;
    EXPECT_NO_THROW(est->CheckOptions(o)) << name;  // both, the same limit
    o.max_iterations = 30;
    try {
      est->CheckOptions(o);
      ADD_FAILURE() << name << ": max_iterations 30 beside generations 100 accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("max_iterations = 30 and generations = 100 both set"), std::string::npos)
          << e.what();
    }
    o.settings = Settings{};
    EXPECT_NO_THROW(est->CheckOptions(o)) << name;  // the generic limit alone
  }
  // An estimator without such a setting takes max_iterations with any setting.
  EstimatorOptions o;
  o.max_iterations = 30;
  o.settings.Set("loss", "huber");
  EXPECT_NO_THROW(DefaultRegistry().Create("ceres")->CheckOptions(o));
}

}  // namespace
}  // namespace gradcomp
