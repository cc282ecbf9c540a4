#include "manyeyes/worker_pool.hpp"

#include <pthread.h>

#include <stdexcept>

namespace manyeyes {

WorkerPool::WorkerPool(int threads) {
  if (threads < 1) throw std::invalid_argument("WorkerPool: at least one thread");
  for (int i = 1; i < threads; ++i)
    workers_.emplace_back([this] {
      pthread_setname_np(pthread_self(), "worker-pool");
      work();
    });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  start_.notify_all();
  for (auto& t : workers_) t.join();
}

bool WorkerPool::take(std::uint64_t generation, std::size_t& index) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (generation != generation_ || task_ == nullptr || next_ >= count_ || error_) return false;
  index = next_++;
  ++taken_;
  return true;
}

void WorkerPool::execute(const std::function<void(std::size_t)>& task, std::size_t index) {
  std::exception_ptr error;
  try {
    task(index);
  } catch (...) {
    error = std::current_exception();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  // The run that handed out `index` cannot have returned: it waits for every index it handed out.
  if (error && !error_) error_ = error;
  ++finished_;
  done_.notify_all();
}

void WorkerPool::run(std::size_t count, const std::function<void(std::size_t)>& task) {
  if (workers_.empty() || count <= 1) {
    for (std::size_t i = 0; i < count; ++i) task(i);
    return;
  }
  std::uint64_t generation;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    task_ = &task;
    next_ = 0;
    count_ = count;
    taken_ = 0;
    finished_ = 0;
    error_ = nullptr;
    generation = ++generation_;
  }
  start_.notify_all();
  std::size_t i;
  while (take(generation, i)) execute(task, i);
  std::exception_ptr error;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    // Every index is taken (or skipped after an error); wait for those in flight.
    done_.wait(lock, [this] { return finished_ == taken_ && (next_ >= count_ || error_); });
    task_ = nullptr;  // a late worker of this generation now finds nothing to take
    error = error_;
    error_ = nullptr;
  }
  if (error) std::rethrow_exception(error);
}

void WorkerPool::work() {
  std::uint64_t seen = 0;
  for (;;) {
    const std::function<void(std::size_t)>* task;
    std::uint64_t generation;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_.wait(lock, [&] { return stopping_ || generation_ != seen; });
      if (stopping_) return;
      seen = generation = generation_;
      task = task_;
    }
    std::size_t i;
    while (task != nullptr && take(generation, i)) execute(*task, i);
  }
}

}  // namespace manyeyes
