// The shark verbs. Each takes the arguments after its verb and returns the
// process exit code (0 ok/pass, 1 criteria failed / rules violated, 2 bad input or error).
#pragma once

#include <atomic>
#include <string>
#include <vector>

namespace shark::cli {

int cmd_run(int argc, char** argv);              // cli/cmd_run.cpp
int cmd_compare(int argc, char** argv);          // cli/cmd_compare.cpp
int cmd_track(int argc, char** argv);            // cli/cmd_track.cpp: generate|check|render|convert
int cmd_dataset(int argc, char** argv);          // cli/cmd_dataset.cpp: colour
int cmd_train(int argc, char** argv);            // cli/cmd_train.cpp: colour
int cmd_eval(int argc, char** argv);             // cli/cmd_eval.cpp: colour|lidar
int cmd_render_scenario(int argc, char** argv);  // cli/cmd_render.cpp: `shark render`
// cli/cmd_render.cpp: `shark dataset camera` (the arguments after 'camera')
int cmd_dataset_camera(int argc, char** argv);
// cli/cmd_calibrate.cpp: `shark calibrate camera|eval`
int cmd_calibrate(int argc, char** argv);
int cmd_batch(int argc, char** argv);  // cli/cmd_batch.cpp
// cli/cmd_batch.cpp: `shark run` on these arguments, for batch units run in
// a forked child (scenarios::batch::PoolOptions::in_process).
int run_in_forked_child(std::vector<std::string>& args);
int cmd_merge(int argc, char** argv);  // cli/cmd_batch.cpp
int cmd_tune(int argc, char** argv);   // cli/cmd_tune.cpp

// cli/cmd_batch.cpp: all cores; a SIGINT/SIGTERM handler that sets the returned flag.
int default_jobs();
const std::atomic<bool>* install_sigint();

}  // namespace shark::cli
