// Per-track work in forked workers: the results come back whole and in
// index order for any worker count; a failing item, a worker that dies and a
// deliver that throws end the run with a message, and no child is left
// behind.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <stdexcept>
#include <string>
#include <vector>

#include "scenarios/track_workers.h"

namespace shark::scenarios {
namespace {

// Item i: a payload whose size and bytes depend on i, some well above a
// pipe's 64 KiB buffer, so that records arrive in pieces.
std::string payload(int i) {
  std::string s(static_cast<std::size_t>(1 + (i * 37'003) % 200'000), '\0');
  for (std::size_t k = 0; k < s.size(); ++k) s[k] = static_cast<char>((k * 131 + i * 7) & 0xff);
  return s;
}

std::vector<std::string> run(int n, int jobs, std::vector<int>* order = nullptr) {
  std::vector<std::string> got;
  run_track_workers(n, jobs, payload, [&](int i, std::string&& r) {
    if (order) order->push_back(i);
    got.push_back(std::move(r));
  });
  return got;
}

bool no_children_left() {
  errno = 0;
  return ::waitpid(-1, nullptr, WNOHANG) < 0 && errno == ECHILD;
}

TEST(TrackWorkers, SameResultsInIndexOrderForAnyWorkerCount) {
  const int n = 9;
  std::vector<std::string> want;
  for (int i = 0; i < n; ++i) want.push_back(payload(i));
  for (const int jobs : {1, 2, 3, 4, 9, 16}) {
    std::vector<int> order;
    const std::vector<std::string> got = run(n, jobs, &order);
    ASSERT_EQ(got.size(), want.size()) << "jobs " << jobs;
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(order[static_cast<std::size_t>(i)], i) << "jobs " << jobs;
      EXPECT_EQ(got[static_cast<std::size_t>(i)], want[static_cast<std::size_t>(i)])
          << "jobs " << jobs << " item " << i;
    }
    EXPECT_TRUE(no_children_left()) << "jobs " << jobs;
  }
  EXPECT_TRUE(run(0, 3).empty());
}

TEST(TrackWorkers, AFailingItemEndsTheRunWithItsIndexAndMessage) {
  auto work = [](int i) -> std::string {
    if (i == 4) throw std::invalid_argument("no track for seed 5");
    return payload(i);
  };
  int delivered = 0;
  auto deliver = [&delivered](int, std::string&&) { ++delivered; };
  // In-process: the item's own exception.
  EXPECT_THROW(run_track_workers(7, 1, work, deliver), std::invalid_argument);
  delivered = 0;
  try {
    run_track_workers(7, 3, work, deliver);
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("track 4: no track for seed 5"), std::string::npos)
        << e.what();
  }
  EXPECT_LE(delivered, 4);  // nothing at or after the failed item
  EXPECT_TRUE(no_children_left());
}

TEST(TrackWorkers, AWorkerThatDiesIsReported) {
  auto work = [](int i) -> std::string {
    if (i == 3) ::_exit(7);
    return payload(i);
  };
  try {
    run_track_workers(6, 2, work, [](int, std::string&&) {});
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("exited with status 7"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(no_children_left());
}

TEST(TrackWorkers, ADeliverThatThrowsStopsTheWorkers) {
  auto deliver = [](int i, std::string&&) {
    if (i == 2) throw std::runtime_error("disk full");
  };
  try {
    run_track_workers(8, 3, payload, deliver);
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "disk full");
  }
  EXPECT_TRUE(no_children_left());
}

TEST(TrackWorkers, ResultBytesReadBackAndRefuseAWrongLength) {
  struct Plain {
    double a;
    int b;
  };
  ResultWriter w;
  w.pod(Plain{1.5, -3});
  w.str("gen-7");
  w.pods(std::vector<float>{1.0f, 2.5f, -4.0f});
  w.pods(std::vector<float>{});
  const std::string bytes = w.take();
  {
    ResultReader r(bytes, "test");
    const Plain p = r.pod<Plain>();
    EXPECT_EQ(p.a, 1.5);
    EXPECT_EQ(p.b, -3);
    EXPECT_EQ(r.str(), "gen-7");
    std::vector<float> v{9.0f};  // appended to
    r.pods(v);
    EXPECT_EQ(v, (std::vector<float>{9.0f, 1.0f, 2.5f, -4.0f}));
    r.pods(v);
    EXPECT_EQ(v.size(), 4u);
    EXPECT_NO_THROW(r.done());
  }
  {
    const std::string cut = bytes.substr(0, bytes.size() - 9);  // into the floats' sizes
    ResultReader r(cut, "track 3");
    r.pod<Plain>();
    r.str();
    std::vector<float> v;
    try {
      r.pods(v);
      r.pods(v);
      FAIL() << "no throw";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "track 3: a worker's result is cut short");
    }
  }
  {
    ResultReader r(bytes + "x", "track 4");
    r.pod<Plain>();
    r.str();
    std::vector<float> v;
    r.pods(v);
    r.pods(v);
    EXPECT_THROW(r.done(), std::runtime_error);
  }
}

}  // namespace
}  // namespace shark::scenarios
