#include "scenarios/track_workers.h"

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <stdexcept>
#include <vector>

namespace shark::scenarios {

namespace {

// A record on a worker's pipe: int64 index (-1 - i: item i failed, the
// payload is the message), uint64 payload size, the payload.
constexpr std::size_t kHeader = 16;

bool write_all(int fd, const char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

bool write_record(int fd, std::int64_t index, const std::string& payload) {
  char h[kHeader];
  const auto size = static_cast<std::uint64_t>(payload.size());
  std::memcpy(h, &index, 8);
  std::memcpy(h + 8, &size, 8);
  return write_all(fd, h, kHeader) && write_all(fd, payload.data(), payload.size());
}

[[noreturn]] void child_main(int c, int k, int n, int fd,
                             const std::function<std::string(int)>& work) {
  int rc = 0;
  for (int i = c; i < n; i += k) {
    std::string r;
    std::int64_t idx = i;
    try {
      r = work(i);
    } catch (const std::exception& e) {
      r = e.what();
      idx = -1 - static_cast<std::int64_t>(i);
    } catch (...) {
      r = "unknown error";
      idx = -1 - static_cast<std::int64_t>(i);
    }
    if (!write_record(fd, idx, r)) {
      rc = 3;  // the parent is gone
      break;
    }
    if (idx < 0) {
      rc = 2;
      break;
    }
  }
  ::close(fd);
  std::fflush(stdout);
  std::fflush(stderr);
  ::_exit(rc);  // no atexit handlers or static destructors of the parent's libraries
}

struct Worker {
  pid_t pid = -1;
  int fd = -1;
  std::string buf;
  int status = 0;
  bool reaped = false;
};

void stop_and_reap(std::vector<Worker>& ws, bool kill_first) {
  for (Worker& w : ws) {
    if (w.fd >= 0) {
      ::close(w.fd);
      w.fd = -1;
    }
    if (kill_first && !w.reaped && w.pid > 0) ::kill(w.pid, SIGTERM);
  }
  for (Worker& w : ws) {
    if (w.reaped || w.pid <= 0) continue;
    while (::waitpid(w.pid, &w.status, 0) < 0 && errno == EINTR) {
    }
    w.reaped = true;
  }
}

}  // namespace

void run_track_workers(int n, int jobs, const std::function<std::string(int)>& work,
                       const std::function<void(int, std::string&&)>& deliver) {
  if (n <= 0) return;
  if (jobs <= 1 || n == 1) {
    for (int i = 0; i < n; ++i) deliver(i, work(i));
    return;
  }
  const int k = std::min(jobs, n);
  // Buffered output would be written once more by every child.
  std::fflush(stdout);
  std::fflush(stderr);
  std::vector<Worker> ws;
  ws.reserve(static_cast<std::size_t>(k));
  for (int c = 0; c < k; ++c) {
    int p[2];
    if (::pipe(p) != 0) {
      stop_and_reap(ws, true);
      throw std::runtime_error(std::string("workers: pipe: ") + std::strerror(errno));
    }
    const pid_t pid = ::fork();
    if (pid < 0) {
      const int e = errno;
      ::close(p[0]);
      ::close(p[1]);
      stop_and_reap(ws, true);
      throw std::runtime_error(std::string("workers: fork: ") + std::strerror(e));
    }
    if (pid == 0) {
      ::close(p[0]);
      for (const Worker& w : ws) ::close(w.fd);  // the other workers' pipes
      child_main(c, k, n, p[1], work);
    }
    ::close(p[1]);
    Worker w;
    w.pid = pid;
    w.fd = p[0];
    ws.push_back(std::move(w));
  }

  std::map<int, std::string> ready;  // done, waiting for an earlier index
  int next = 0;
  std::string error;
  try {
    std::vector<pollfd> pf;
    std::vector<char> chunk(1 << 16);
    for (;;) {
      pf.clear();
      for (const Worker& w : ws)
        if (w.fd >= 0) pf.push_back({w.fd, POLLIN, 0});
      if (pf.empty() || !error.empty()) break;
      if (::poll(pf.data(), pf.size(), -1) < 0) {
        if (errno == EINTR) continue;
        throw std::runtime_error(std::string("workers: poll: ") + std::strerror(errno));
      }
      for (Worker& w : ws) {
        if (w.fd < 0) continue;
        const auto it =
            std::find_if(pf.begin(), pf.end(), [&w](const pollfd& x) { return x.fd == w.fd; });
        if (it == pf.end() || it->revents == 0) continue;
        const ssize_t r = ::read(w.fd, chunk.data(), chunk.size());
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) {
          ::close(w.fd);
          w.fd = -1;
          if (!w.buf.empty() && error.empty())
            error = "workers: a worker's output ended inside a record";
          continue;
        }
        w.buf.append(chunk.data(), static_cast<std::size_t>(r));
        while (w.buf.size() >= kHeader) {
          std::int64_t idx;
          std::uint64_t size;
          std::memcpy(&idx, w.buf.data(), 8);
          std::memcpy(&size, w.buf.data() + 8, 8);
          if (w.buf.size() - kHeader < size) break;
          std::string payload = w.buf.substr(kHeader, size);
          w.buf.erase(0, kHeader + size);
          if (idx < 0) {
            if (error.empty()) error = "track " + std::to_string(-1 - idx) + ": " + payload;
          } else {
            ready.emplace(static_cast<int>(idx), std::move(payload));
          }
        }
      }
      for (auto it = ready.find(next); it != ready.end(); it = ready.find(next)) {
        std::string r = std::move(it->second);
        ready.erase(it);
        deliver(next, std::move(r));
        ++next;
      }
    }
  } catch (...) {
    stop_and_reap(ws, true);
    throw;
  }
  stop_and_reap(ws, !error.empty());
  if (error.empty())
    for (std::size_t c = 0; c < ws.size(); ++c) {
      const int s = ws[c].status;
      if (WIFEXITED(s) && WEXITSTATUS(s) == 0) continue;
      error = "workers: worker " + std::to_string(c) +
              (WIFSIGNALED(s) ? " killed by signal " + std::to_string(WTERMSIG(s))
                              : " exited with status " + std::to_string(WEXITSTATUS(s)));
      break;
    }
  if (error.empty() && next != n)
    error =
        "workers: results for " + std::to_string(next) + " of " + std::to_string(n) + " items only";
  if (!error.empty()) throw std::runtime_error(error);
}

}  // namespace shark::scenarios
