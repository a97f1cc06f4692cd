#include "experiments/results/shard.hpp"

#include <fmt/format.h>

#include "model/common.hpp"

namespace gradcomp {

std::string ShardSpec::Text() const { return fmt::format("{}/{}", index, count); }

ShardSpec ParseShard(const std::string& text, const std::string& what) {
  const auto bad = [&]() {
    return InputError(fmt::format("{} '{}': expected I/N with integers 1 <= I <= N (e.g. 2/8)", what, text));
  };
  const auto slash = text.find('/');
  if (slash == std::string::npos) throw bad();
  auto number = [&](const std::string& part) {
    if (part.empty() || part.size() > 9 || part.find_first_not_of("0123456789") != std::string::npos) throw bad();
    return std::stoi(part);
  };
  ShardSpec s;
  s.index = number(text.substr(0, slash));
  s.count = number(text.substr(slash + 1));
  if (s.count < 1 || s.index < 1 || s.index > s.count) throw bad();
  return s;
}

}  // namespace gradcomp
