#pragma once
// Counts the heap allocations a thread makes while a counting scope is open: the check that the
// Δc path allocates nothing once warm (the run report's control_path allocations, docs/run-report.md).
// Every executable that links manyeyes::core gets the counting global operator new
// (alloc_count.cpp): it counts into the calling thread's open scope, if any, and otherwise is
// malloc's, as the library's own would be.
#include <cstdint>

namespace manyeyes::alloc {

// While alive, the allocations of this thread are counted into it (scopes nest: the innermost).
class Scope {
 public:
  Scope() noexcept;
  ~Scope();
  Scope(const Scope&) = delete;
  Scope& operator=(const Scope&) = delete;
  std::uint64_t allocations() const noexcept { return count_; }

 private:
  std::uint64_t count_ = 0;
  Scope* outer_;
};

// Whether this executable's operator new is the counting one (a scope counts nothing otherwise).
bool counting() noexcept;

}  // namespace manyeyes::alloc
