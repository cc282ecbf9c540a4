#pragma once
// A fixed set of worker threads for data-parallel loops (the occupancy builder's per-camera
// differencing and its voxel sweep). run() blocks until every task is done; the calling
// thread works too, so a pool of 1 runs everything inline.
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace manyeyes {

class WorkerPool {
 public:
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }
  // Calls task(i) for i in [0, count), spread over the threads.
  void run(std::size_t count, const std::function<void(std::size_t)>& task);

 private:
  void work();
  bool take(std::size_t& index);
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_, done_;
  const std::function<void(std::size_t)>* task_ = nullptr;
  std::size_t next_ = 0, count_ = 0, finished_ = 0;
  std::uint64_t generation_ = 0;
  bool stopping_ = false;
};

}  // namespace manyeyes
