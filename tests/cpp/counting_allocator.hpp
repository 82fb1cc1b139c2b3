// A counting allocator for the real-time tests: each test program that includes this (once)
// replaces malloc and friends, and CountAllocations counts every allocation in its scope.
// glibc lets a program replace malloc by defining it; the originals stay reachable as
// __libc_*. operator new (libstdc++) and Eigen's aligned_malloc both end in these, in the
// program and in libpinocchio and libmujoco.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdio>
#include <string>

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void __libc_free(void*);
}

namespace apfc_test {
inline std::atomic<bool> g_counting{false};
inline std::atomic<long> g_allocations{0};
inline void countAllocation() {
  if (g_counting.load(std::memory_order_relaxed))
    g_allocations.fetch_add(1, std::memory_order_relaxed);
}

// Scope in which every allocation is counted.
class CountAllocations {
 public:
  CountAllocations() {
    g_allocations.store(0);
    g_counting.store(true);
  }
  ~CountAllocations() { g_counting.store(false); }
  long count() const { return g_allocations.load(); }
};

inline int g_failures = 0;

inline void check(bool ok, const std::string& what) {
  std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
  if (!ok) ++g_failures;
}
}  // namespace apfc_test

extern "C" {
void* malloc(size_t n) {
  apfc_test::countAllocation();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t size) {
  apfc_test::countAllocation();
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t n) {
  apfc_test::countAllocation();
  return __libc_realloc(p, n);
}
void* memalign(size_t alignment, size_t n) {
  apfc_test::countAllocation();
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(size_t alignment, size_t n) {
  apfc_test::countAllocation();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, size_t alignment, size_t n) {
  apfc_test::countAllocation();
  *out = __libc_memalign(alignment, n);
  return *out ? 0 : 12;  // ENOMEM
}
void free(void* p) { __libc_free(p); }
}
