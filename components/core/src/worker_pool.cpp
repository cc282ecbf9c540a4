#include "manyeyes/worker_pool.hpp"

#include <stdexcept>

namespace manyeyes {

WorkerPool::WorkerPool(int threads) {
  if (threads < 1) throw std::invalid_argument("WorkerPool: at least one thread");
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { work(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  start_.notify_all();
  for (auto& t : workers_) t.join();
}

bool WorkerPool::take(std::size_t& index) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (next_ >= count_) return false;
  index = next_++;
  return true;
}

void WorkerPool::run(std::size_t count, const std::function<void(std::size_t)>& task) {
  if (workers_.empty() || count <= 1) {
    for (std::size_t i = 0; i < count; ++i) task(i);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    task_ = &task;
    next_ = 0;
    count_ = count;
    finished_ = 0;
    ++generation_;
  }
  start_.notify_all();
  std::size_t i;
  while (take(i)) {
    task(i);
    std::lock_guard<std::mutex> lock(mutex_);
    ++finished_;
  }
  std::unique_lock<std::mutex> lock(mutex_);
  done_.wait(lock, [this] { return finished_ == count_; });
  task_ = nullptr;
}

void WorkerPool::work() {
  std::uint64_t seen = 0;
  for (;;) {
    const std::function<void(std::size_t)>* task;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_.wait(lock, [&] { return stopping_ || generation_ != seen; });
      if (stopping_) return;
      seen = generation_;
      task = task_;
    }
    std::size_t i;
    while (take(i)) {
      (*task)(i);
      std::lock_guard<std::mutex> lock(mutex_);
      if (++finished_ == count_) done_.notify_all();
    }
  }
}

}  // namespace manyeyes
