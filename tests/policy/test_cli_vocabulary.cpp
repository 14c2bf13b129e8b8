// The command line's one vocabulary (docs/command-line.md): every subcommand's --help uses each flag
// with the words of its one meaning, and the synonyms it replaced are gone.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "../support/test_support.hpp"

namespace remapdp {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// Each flag and the words its help starts or holds wherever it appears: a new flag, or a flag
// given a second meaning, fails here until docs/command-line.md and this table say what it means.
const std::map<std::string, std::string>& canonical_help() {
  static const std::map<std::string, std::string> table = {
      {"--help", "Print this help message"},
      {"--version", "Display program version"},
      {"--model", "the policy (.rmap file"},
      {"--episode", "episode JSON file"},
      {"--episode-index", "which episode of --dataset"},
      {"--episodes", "number of episodes"},
      {"--dataset", "zarr ReplayBuffer"},
      {"--views", "folder of views already made"},
      {"--frame", "frame index of --episode"},
      {"--frames", "frame indices of --episode"},
      {"--control-steps", "number of control steps, one"},
      {"--from", "first control step"},
      {"--sampler", "ddpm: the checkpoint's trained scheduler"},
      {"--steps", "denoising steps of --sampler ddim"},
      {"--noise", "recorded noise"},
      {"--seed", "random seed"},
      {"--threads", "worker threads"},
      {"--weights", "weight format the kernels run"},
      {"--dtype", "storage of the matrices in the file"},
      {"--out", "main output"},
      {"--out-horizon", "also write the whole horizon"},
      {"--out-features", "also write the frame features"},
      {"--json", "print one JSON object on stdout"},
      {"--verify", "also verify every tensor's checksum"},
      {"--rig", "rig JSON file"},
      {"--scene", "mesh scene"},
      {"--data", "the bundled data folder"},
      {"--config", "JSON file {\"model\""},
      {"--cloud", "also write the fused, cropped cloud"},
      {"--discard-out-of-view", "drop points outside a view"},
      {"--expert", "run the scripted expert instead of a policy"},
      {"--realtime", "run the policy beside the loop through the real-time controller"},
      {"--video-episodes", "episode indices (from 0) to film into --out"},
      {"--join", "how --realtime joins overlapping chunks"},
      {"--published-size", "instead: a rendered tabletop scene through a policy of the published size"},
  };
  return table;
}

// The synonyms and second meanings the vocabulary replaced.
const std::vector<std::string> kRetiredFlags = {"--ddim-steps", "--count", "--num-steps", "--output", "--ddim"};

std::string help_of(const std::string& subcommand) {
  const test::CliResult result = test::run_cli(subcommand + " --help", /*keep_stderr=*/false);
  EXPECT_EQ(result.status, 0) << subcommand << ": " << result.output;
  return result.output;
}

// The subcommands `remapdp --help` lists: a new one is checked without editing this test.
std::vector<std::string> subcommands() {
  std::istringstream help(help_of(""));
  std::vector<std::string> names;
  bool listing = false;
  for (std::string line; std::getline(help, line);) {
    if (line == "Subcommands:") listing = true;
    std::smatch name;
    if (listing && std::regex_match(line, name, std::regex("  ([a-z][a-z-]*) +.*"))) names.push_back(name[1]);
  }
  return names;
}

// Flag -> its help text (name, type and description, which CLI11 may put on the next line).
std::map<std::string, std::string> flags_of(const std::string& help) {
  std::istringstream lines(help);
  std::map<std::string, std::string> flags;
  std::string current;
  for (std::string line; std::getline(lines, line);) {
    std::smatch flag;
    if (std::regex_search(line, flag, std::regex("^  (?:-[a-z],)?(--[a-z][a-z0-9-]*)"))) {
      current = flag[1];
      flags[current] = line;
    } else if (!current.empty() && line.rfind("        ", 0) == 0) {
      flags[current] += line;
    } else {
      current.clear();
    }
  }
  return flags;
}

TEST(CliVocabulary, EverySubcommandIsListed) {
  EXPECT_THAT(subcommands(), ::testing::IsSupersetOf({"reproject", "render-episode", "inspect", "init-model",
                                                      "predict", "replay", "demo", "record-dataset"}));
}

TEST(CliVocabulary, EachFlagHasItsOneMeaningInEverySubcommand) {
  for (const std::string& subcommand : subcommands()) {
    const std::map<std::string, std::string> flags = flags_of(help_of(subcommand));
    EXPECT_TRUE(flags.count("--help")) << subcommand;
    for (const auto& [flag, text] : flags) {
      const auto canonical = canonical_help().find(flag);
      ASSERT_NE(canonical, canonical_help().end())
          << subcommand << " " << flag << " is not in the vocabulary (docs/command-line.md): " << text;
      EXPECT_THAT(text, HasSubstr(canonical->second)) << subcommand << " " << flag;
    }
  }
}

TEST(CliVocabulary, RetiredSynonymsAndPositionalsAreGone) {
  for (const std::string& subcommand : subcommands()) {
    const std::string help = help_of(subcommand);
    EXPECT_THAT(help, Not(HasSubstr("Positionals:"))) << subcommand;
    for (const std::string& flag : kRetiredFlags) {
      EXPECT_EQ(flags_of(help).count(flag), 0u) << subcommand << " " << flag;
    }
  }
}

TEST(CliVocabulary, TheModelIsAlwaysNamedByModel) {
  for (const std::string subcommand : {"inspect", "predict", "replay", "demo"}) {
    EXPECT_EQ(flags_of(help_of(subcommand)).count("--model"), 1u) << subcommand;
  }
}

TEST(CliVocabulary, InspectRefusesThePositionalModelNamingTheFlag) {
  const test::CliResult result = test::run_cli("inspect model.rmap");
  EXPECT_NE(result.status, 0);
  EXPECT_THAT(result.output, HasSubstr("--model is required"));
}

}  // namespace
}  // namespace remapdp
