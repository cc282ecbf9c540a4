#pragma once
// A first-in, first-out buffer of fixed capacity that allocates once, at construction: for
// state a real-time path appends to and drops from every period (std::deque allocates a block
// every few elements). Pushing onto a full ring is a broken invariant of its user (the capacity
// is a bound it has proved): std::length_error, which the executor takes as a handler failure.
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace manyeyes {

template <class T>
class Ring {
 public:
  explicit Ring(std::size_t capacity, const char* what) : slots_(capacity), what_(what) {}
  bool empty() const { return size_ == 0; }
  std::size_t size() const { return size_; }
  std::size_t capacity() const { return slots_.size(); }
  T& front() { return slots_[head_]; }
  const T& front() const { return slots_[head_]; }
  const T& operator[](std::size_t i) const { return slots_[(head_ + i) % slots_.size()]; }
  T& operator[](std::size_t i) { return slots_[(head_ + i) % slots_.size()]; }
  void push_back(T v) {
    if (size_ == slots_.size())
      throw std::length_error(std::string(what_) + ": more than its bound of " + std::to_string(slots_.size()));
    slots_[(head_ + size_) % slots_.size()] = std::move(v);
    ++size_;
  }
  void pop_front() {
    head_ = (head_ + 1) % slots_.size();
    --size_;
  }

 private:
  std::vector<T> slots_;
  std::size_t head_ = 0, size_ = 0;
  const char* what_;
};

}  // namespace manyeyes
