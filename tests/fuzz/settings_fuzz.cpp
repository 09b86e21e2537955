// The settings / --config parser, with a field of every kind a config sets.
#include "fuzz.hpp"

#include <vector>

#include <wmloco/train/settings.hpp>

WMLOCO_FUZZ_TARGET

void fuzz_one(const std::string& input) {
  int iterations = 1;
  double rate = 1e-3;
  bool flag = false;
  std::string name = "x";
  std::vector<int> hidden = {256, 128};
  std::string choice = "stairs";
  std::vector<std::string> forwarded;
  wmloco::train::Settings s;
  s.add("train.iterations", iterations, "an int");
  s.add("ppo.learning_rate", rate, "a double");
  s.add("env.blind", flag, "a bool");
  s.add("model", name, "a string");
  s.add("actor.expert_hidden", hidden, "a list");
  s.add_choice(
      "terrain", {"stairs", "gap", "flat"}, [&](const std::string& v) { choice = v; },
      [&] { return choice; }, "a choice");
  s.add_prefix("rewards.", [&](const std::string& kv) { forwarded.push_back(kv); }, "forwarded");
  s.load_text(input, "fuzz.cfg");
  (void)s.dump();
}
