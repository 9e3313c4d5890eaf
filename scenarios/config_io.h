// Strict YAML loading, writing and `--set` overrides of a Scenario, all from
// one field table per config struct (key, member, range, unit/help), so the
// three can never disagree. Every error is a std::runtime_error whose message
// names the file, the line (1-based) and the dotted key:
//   "scen.yaml:12:3: vehicle.mas_kg: unknown key (did you mean 'mass_kg'?)"
#pragma once

#include <string>

#include "scenarios/scenario.h"

namespace shark::scenarios {

// Loads a scenario file; relative track files are resolved against its folder.
Scenario load_scenario(const std::string& path);
// The same from text; origin_name names it in errors, base_dir resolves track files.
Scenario parse_scenario(const std::string& yaml_text, const std::string& origin_name,
                        const std::string& base_dir);
// Applies one "a.b.c=value" override (value parsed as YAML, the same checks as
// loading). Relative track files are resolved against the current directory.
void apply_override(Scenario& scenario, const std::string& assignment);
// The fully resolved scenario as YAML (every field, units in comments); loading
// it gives the same scenario back.
std::string write_scenario(const Scenario& scenario);
// Cross-field checks (e.g. cg inside the wheelbase); throws naming the keys.
void validate(const Scenario& scenario);

// Mission names as in scenario files and reports: fsac, autocross, trackdrive,
// acceleration, skidpad.
const char* mission_name(autonomy::MissionKind m);

}  // namespace shark::scenarios
