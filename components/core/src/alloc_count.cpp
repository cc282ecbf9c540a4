#include "manyeyes/alloc_count.hpp"

#include <cstdlib>
#include <new>

namespace manyeyes::alloc {

namespace {
thread_local Scope* t_scope = nullptr;
thread_local std::uint64_t* t_count = nullptr;
}  // namespace

Scope::Scope() noexcept : outer_(t_scope) {
  t_scope = this;
  t_count = &count_;
}

Scope::~Scope() {
  t_scope = outer_;
  t_count = outer_ ? &outer_->count_ : nullptr;
}

bool counting() noexcept {
  // an allocation in a scope counts only with the operator new below in this executable
  Scope s;
  delete new char;  // NOLINT: the probe allocation itself
  return s.allocations() == 1;
}

}  // namespace manyeyes::alloc

namespace {
void* allocate(std::size_t n) {
  if (manyeyes::alloc::t_count) ++*manyeyes::alloc::t_count;
  for (;;) {
    if (void* p = std::malloc(n ? n : 1)) return p;
    const std::new_handler h = std::get_new_handler();
    if (!h) throw std::bad_alloc();
    h();
  }
}
void* allocate_aligned(std::size_t n, std::align_val_t al) {
  if (manyeyes::alloc::t_count) ++*manyeyes::alloc::t_count;
  const std::size_t a = static_cast<std::size_t>(al);
  for (;;) {
    void* p = nullptr;
    if (posix_memalign(&p, a < sizeof(void*) ? sizeof(void*) : a, n ? n : 1) == 0) return p;
    const std::new_handler h = std::get_new_handler();
    if (!h) throw std::bad_alloc();
    h();
  }
}
}  // namespace

// The replaceable global allocation functions ([new.delete]): malloc's, counted.
void* operator new(std::size_t n) { return allocate(n); }
void* operator new[](std::size_t n) { return allocate(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t n, std::align_val_t a) { return allocate_aligned(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return allocate_aligned(n, a); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return allocate_aligned(n, a);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return allocate_aligned(n, a);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
