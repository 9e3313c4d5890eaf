// Placeholder until the train verb lands in this session's issue-4 work.
#include <cstdio>

#include "cli/commands.h"

int shark::cli::cmd_train(int, char**) {
  std::fprintf(stderr, "shark train: not available yet\n");
  return 2;
}
