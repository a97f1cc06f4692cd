// The settings an estimator accepts (`--set KEY=VALUE`, an experiment's
// [estimators."NAME"] table), one row per setting. The same rows check the values
// (Settings::Check, before anything is solved) and document them (`gradcomp estimators
// NAME`, docs/estimators.md), so the list is written once.
#pragma once

#include <string>
#include <vector>

namespace gradcomp {

enum class SettingType {
  kNumber,   // a finite floating-point number
  kInteger,  // a 64-bit integer
  kBool,     // true | false (also 1 | 0)
  kChoice,   // one of the words of the range ("gray | binary")
  kName,     // free text the estimator checks itself (an NLopt algorithm name)
};
const char* ToString(SettingType t);  // "number", "integer", "boolean", "choice", "name"

struct SettingSpec {
  std::string name;
  SettingType type = SettingType::kNumber;
  // What applies when the setting is not given: a value, or the rule that gives it
  // ("max_iterations, else 5000").
  std::string default_text;
  // The allowed values. Numbers and integers: "" (any), "[a, b]", "(a, b]", "[a, b)",
  // "(a, b)", ">= a", "> a", "<= a", "< a". Choices: "w1 | w2 | ...". Booleans: "".
  std::string range;
  std::string description;
};
using SettingTable = std::vector<SettingSpec>;

// The range as documented ("true | false" for a boolean, "any" when unconstrained).
std::string RangeText(const SettingSpec& spec);

// "" when `value` is a valid value of the setting, else what was expected
// ("expected an integer in [5, 100000], got '3'"). Throws std::logic_error for a
// malformed range (a defect of the table, caught by the tests).
std::string CheckSettingValue(const SettingSpec& spec, const std::string& value);

}  // namespace gradcomp
