// Per-track work spread over forked worker processes, for the dataset
// generators: each track's result depends on its index only, so the results,
// handed back in index order, are the same bytes whatever the number of
// workers. Processes rather than threads: the simulator, the detector and
// the libraries under them (Box2D's statistics counters, say) were not
// written to share a process between threads, and nothing has to be.
#pragma once

#include <functional>
#include <string>

namespace shark::scenarios {

// Runs work(i) for i = 0 .. n-1 and calls deliver(i, result) in this
// process for i = 0, 1, ... in order, each as soon as it and all before it
// are done. jobs <= 1 (or n == 1): here, one after another. jobs > 1: in
// min(jobs, n) forked children, child c taking i = c, c + jobs, ...; their
// results come back through pipes. A work item that throws ends the run: the
// other children are stopped and this throws std::runtime_error with the
// item's index and message (work that throws in-process throws through).
void run_track_workers(int n, int jobs, const std::function<std::string(int)>& work,
                       const std::function<void(int, std::string&&)>& deliver);

}  // namespace shark::scenarios
