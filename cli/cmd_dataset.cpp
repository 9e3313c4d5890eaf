// Placeholder until the dataset verb lands in this session's issue-4 work.
#include <cstdio>

#include "cli/commands.h"

int shark::cli::cmd_dataset(int, char**) {
  std::fprintf(stderr, "shark dataset: not available yet\n");
  return 2;
}
