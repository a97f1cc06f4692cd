// Command-line parse errors in the user's terms: the nearest command or option to a
// mistyped one.
#include <fmt/format.h>

#include <algorithm>
#include <string>
#include <vector>

#include "experiments/cli/commands.hpp"
#include "model/suggest.hpp"

namespace gradcomp::cli {

namespace {
// "-5", "-.5": a negative number, a value and not an option.
bool IsNumber(const std::string& t) {
  return t.size() > 1 && t[0] == '-' && ((t[1] >= '0' && t[1] <= '9') || t[1] == '.');
}
}  // namespace

std::string ExplainParseError(const CLI::App& app, int argc, const char* const* argv, const CLI::ParseError& e) {
  std::vector<std::string> args(argv + 1, argv + argc);
  std::size_t at = 0;
  while (at < args.size() && !args[at].empty() && args[at][0] == '-') ++at;
  if (at == args.size()) return fmt::format("{}; `gradcomp --help` lists the commands", e.what());
  const std::string& name = args[at];
  std::vector<std::string> commands;
  for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; })) commands.push_back(s->get_name());
  const CLI::App* sub = nullptr;
  for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; }))
    if (s->get_name() == name) sub = s;
  if (!sub)
    return fmt::format("unknown command '{}'{}; `gradcomp --help` lists the commands", name,
                       DidYouMean(name, commands));
  std::vector<std::string> options;
  for (const CLI::Option* o : sub->get_options()) {
    for (const auto& l : o->get_lnames()) options.push_back("--" + l);
    for (const auto& s : o->get_snames()) options.push_back("-" + s);
  }
  for (std::size_t i = at + 1; i < args.size(); ++i) {
    const std::string& t = args[i];
    if (t.size() < 2 || t[0] != '-' || IsNumber(t) || t == "--") continue;
    const std::string option = t.substr(0, t.find('='));
    if (std::find(options.begin(), options.end(), option) == options.end())
      return fmt::format("gradcomp {}: unknown option '{}'{}; `gradcomp {} --help` lists its options", name, option,
                         DidYouMean(option, options), name);
  }
  return fmt::format("gradcomp {}: {}; `gradcomp {} --help` lists its options", name, e.what(), name);
}

}  // namespace gradcomp::cli
