// The shark verbs. Each takes the arguments after its verb and returns the
// process exit code (0 ok/pass, 1 criteria failed / rules violated, 2 bad input or error).
#pragma once

namespace shark::cli {

int cmd_run(int argc, char** argv);      // cli/cmd_run.cpp
int cmd_compare(int argc, char** argv);  // cli/cmd_compare.cpp
int cmd_track(int argc, char** argv);    // cli/cmd_track.cpp: generate|check|render|convert

}  // namespace shark::cli
