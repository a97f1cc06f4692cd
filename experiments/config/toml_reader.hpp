// Strict reading of TOML tables: every key must be known, every value of the expected
// type and range. Errors name the file, the line and the dotted key.
#pragma once

#include <optional>
#include <set>
#include <string>
#include <toml++/toml.h>
#include <vector>

#include "model/common.hpp"

namespace gradcomp {

// The text of a number, string or boolean ("20", "gray", "true"), as a setting's value
// is written on the command line; InputError for any other node.
std::string ScalarNodeText(const toml::node& n);

class TomlReader {
 public:
  TomlReader(const toml::table& table, std::string file, std::string prefix);

  bool Has(const std::string& key) const { return table_.contains(key); }
  std::optional<double> Number(const std::string& key);
  double Number(const std::string& key, double fallback) { return Number(key).value_or(fallback); }
  std::optional<long long> Integer(const std::string& key);
  std::optional<std::string> String(const std::string& key);
  std::optional<bool> Bool(const std::string& key);
  std::optional<Vec3> Vector3(const std::string& key);
  // An array of n numbers or of n arrays of 3 numbers.
  std::optional<std::vector<double>> Numbers(const std::string& key);
  std::optional<std::vector<Vec3>> Vectors3(const std::string& key, std::size_t n);
  std::optional<std::vector<Mat3>> Matrices3(const std::string& key, std::size_t n);
  std::optional<std::vector<std::string>> Strings(const std::string& key);
  // Marks the key used and returns the sub-table (nullptr when absent).
  const toml::table* Table(const std::string& key);
  const toml::array* Array(const std::string& key);
  void MarkUsed(const std::string& key) { used_.insert(key); }

  // Throws InputError for the first key that no getter asked for.
  void RejectUnknown() const;

  // "file:line: prefix.key" for messages.
  std::string Where(const std::string& key) const;
  std::string Path(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }
  const std::string& file() const { return file_; }
  const std::string& prefix() const { return prefix_; }

  [[noreturn]] void Fail(const std::string& key, const std::string& expected) const;

 private:
  const toml::node* Get(const std::string& key);
  // The array at key with n elements (nullptr when absent); Fail(expected) otherwise.
  const toml::array* SizedArray(const std::string& key, std::size_t n, const std::string& expected);
  // An array of 3 numbers; Fail(key, expected) otherwise.
  Vec3 Row3(const toml::node& el, const std::string& key, const std::string& expected) const;
  const toml::table& table_;
  std::string file_, prefix_;
  std::set<std::string> used_;
};

// Parses a TOML file, turning syntax errors into InputError with file and line.
toml::table ParseTomlFile(const std::string& path);

}  // namespace gradcomp
