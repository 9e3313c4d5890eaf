// Placeholder until the eval verb lands in this session's issue-4 work.
#include <cstdio>

#include "cli/commands.h"

int shark::cli::cmd_eval(int, char**) {
  std::fprintf(stderr, "shark eval: not available yet\n");
  return 2;
}
