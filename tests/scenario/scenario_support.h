// What the scenario tests share: a library scenario by name, one closed-loop
// run of it, and the check of a clean finish.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "scenarios/config_io.h"
#include "scenarios/runner/runner.h"

namespace shark::scenarios::test {

// scenarios/NAME.yaml of the source tree.
inline Scenario library_scenario(const std::string& name) {
  return load_scenario(std::string(SHARK_SOURCE_DIR) + "/scenarios/" + name + ".yaml");
}

inline RunOutcome run_scenario(const Scenario& s) { return simulate(s, make_track(s)); }

// The library scenario with `--set key=value` overrides, run.
inline RunOutcome run_library(const std::string& name,
                              const std::vector<std::string>& overrides = {}) {
  Scenario s = library_scenario(name);
  for (const std::string& o : overrides) apply_override(s, o);
  return run_scenario(s);
}

// All `laps` laps, no cone hit, no off-course, stopped and Finished.
inline void expect_clean_finish(const RunOutcome& o, int laps = 2) {
  EXPECT_EQ(o.result, "pass") << o.reason;
  EXPECT_EQ(static_cast<int>(o.laps.size()), laps);
  EXPECT_EQ(o.metrics.cones_hit, 0);
  EXPECT_EQ(o.metrics.off_course, 0);
  EXPECT_EQ(o.final_as_state, "finished");
}

}  // namespace shark::scenarios::test
