// The occupancy builder's worker pool: every index of a run is called exactly once, by that
// run's task, before run() returns, however the workers' wake-ups interleave with the runs.
#include <gtest/gtest.h>

#include <atomic>
#include <deque>
#include <memory>
#include <stdexcept>
#include <vector>

#include "manyeyes/worker_pool.hpp"

namespace {

struct RunRecord {
  explicit RunRecord(std::size_t n) : calls(n) {}
  std::vector<std::atomic<int>> calls;
  std::atomic<bool> returned{false};
  std::atomic<int> calls_after_return{0};
};

}  // namespace

// Many short runs back to back: a worker that woke for one run and was scheduled late must not
// take the next run's indices with the previous run's task (the crash in bench occupancy).
// Every task stays alive to the end, so a stale call is counted rather than undefined.
TEST(WorkerPool, AWorkerThatWakesLateNeverTakesTheNextRunsIndices) {
  for (const int threads : {2, 3, 4, 8}) {
    manyeyes::WorkerPool pool(threads);
    std::deque<RunRecord> records;
    std::deque<std::function<void(std::size_t)>> tasks;
    constexpr int kRuns = 20000;
    for (int r = 0; r < kRuns; ++r) {
      const std::size_t count = 2 + static_cast<std::size_t>(r % 5);
      RunRecord& rec = records.emplace_back(count);
      // a little work per index keeps the workers inside their take loop as the run ends
      tasks.emplace_back([&rec](std::size_t i) {
        if (rec.returned.load()) rec.calls_after_return.fetch_add(1);
        volatile unsigned spin = 0;
        for (unsigned k = 0; k < 200 * (1 + i); ++k) spin = spin + k;
        rec.calls.at(i).fetch_add(1);
      });
      pool.run(count, tasks.back());
      rec.returned.store(true);
    }
    long missing_or_repeated = 0, late = 0;
    for (const auto& rec : records) {
      for (const auto& c : rec.calls) missing_or_repeated += c.load() != 1;
      late += rec.calls_after_return.load();
    }
    EXPECT_EQ(missing_or_repeated, 0) << threads << " threads: indices not called exactly once by their run's task";
    EXPECT_EQ(late, 0) << threads << " threads: tasks called after their run() returned";
  }
}

TEST(WorkerPool, ATaskThatThrowsOnAWorkerIsRethrownByRunAndThePoolGoesOn) {
  manyeyes::WorkerPool pool(2);
  for (int r = 0; r < 200; ++r) {
    std::atomic<int> done{0};
    EXPECT_THROW(pool.run(64,
                          [&](std::size_t i) {
                            if (i == 5) throw std::runtime_error("index 5");
                            done.fetch_add(1);
                          }),
                 std::runtime_error);
    EXPECT_LT(done.load(), 64);
    std::vector<std::atomic<int>> calls(16);
    pool.run(16, [&](std::size_t i) { calls[i].fetch_add(1); });
    for (const auto& c : calls) ASSERT_EQ(c.load(), 1);
  }
}

TEST(WorkerPool, ASinglePoolRunsEverythingInline) {
  manyeyes::WorkerPool pool(1);
  EXPECT_EQ(pool.threads(), 1);
  std::vector<int> calls(10, 0);
  pool.run(10, [&](std::size_t i) { ++calls[i]; });
  for (int c : calls) EXPECT_EQ(c, 1);
  EXPECT_THROW(manyeyes::WorkerPool(0), std::invalid_argument);
}
