// Mistyped commands, options, estimators, settings and experiment keys: exit 2 with the
// "gradcomp: error:" prefix and the nearest valid name.
#include <gtest/gtest.h>

#include "cli_support.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::Quote;
using test::RunCli;

TEST(DidYouMean, EveryMistypedNameGetsTheNearestValidOne) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  const std::string lv = Quote(test::kSourceDir + "/experiments/lv2013.toml");
  std::string toml = test::ReadFile(test::kSourceDir + "/experiments/lv2013.toml");
  toml.replace(toml.find("preset = \"lv2013\""), 17, "preset = \"lv2013\"\nk = 1");
  test::WriteFile(dir.File("k.toml"), toml);
  ASSERT_EQ(RunCli(cwd, "simulate " + lv + " --samples 8 --out rec.csv").status, 0);
  struct Case {
    std::string args, expect;
  };
  const std::vector<Case> cases = {
      {"stimulate x", "unknown command 'stimulate' (did you mean 'simulate'?)"},
      {"calibrate rec.csv --estimater lls --out c.json", "unknown option '--estimater' (did you mean '--estimator'?)"},
      {"calibrate rec.csv --array " + lv + " --mode reference --estimator lls --bound none --out c.json",
       "unknown option '--bound' (did you mean '--bounds'?)"},
      {"run " + lv + " --dryrun", "unknown option '--dryrun' (did you mean '--dry-run'?)"},
      {"simulate k.toml --out r.csv", "unknown key 'vehicle.k' (did you mean 'K'?)"},
      {"calibrate rec.csv --array " + lv + " --mode reference --estimator lsl --out c.json",
       "unknown estimator 'lsl' (did you mean 'lls'?)"},
      {"calibrate rec.csv --array " + lv + " --mode reference --estimator ga --set generation=3 --out c.json",
       "unknown setting 'generation' (did you mean 'generations'?)"},
  };
  for (const auto& c : cases) {
    const auto r = RunCli(cwd, c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, "gradcomp: error: ")) << c.args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, c.expect)) << c.args << "\n" << r.err;
  }
}

}  // namespace
}  // namespace gradcomp
