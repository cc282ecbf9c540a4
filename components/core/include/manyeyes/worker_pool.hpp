#pragma once
// A fixed set of worker threads for data-parallel loops (the occupancy builder's per-camera
// differencing and its voxel sweep). run() blocks until every task is done; the calling
// thread works too, so a pool of 1 runs everything inline.
//
// Each run() is a generation: a worker takes indices only while the generation it woke for
// is the current one, so a worker that wakes late for a run that has already finished can
// never take the next run's indices and call the previous run's (destroyed) task.
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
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
  // Calls task(i) for i in [0, count), spread over the threads. The first exception a task
  // throws (on any thread) is rethrown here once every index taken has finished; indices not
  // yet taken when it was thrown are skipped.
  void run(std::size_t count, const std::function<void(std::size_t)>& task);

 private:
  void work();
  // Takes the next index of generation `generation`; false once it is exhausted or over.
  bool take(std::uint64_t generation, std::size_t& index);
  // Runs task(index) and records its completion (and its exception) for the current run.
  void execute(const std::function<void(std::size_t)>& task, std::size_t index);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_, done_;
  const std::function<void(std::size_t)>* task_ = nullptr;
  std::size_t next_ = 0, count_ = 0, taken_ = 0, finished_ = 0;
  std::uint64_t generation_ = 0;
  std::exception_ptr error_;
  bool stopping_ = false;
};

}  // namespace manyeyes
