// Counts heap allocations, for the tests that a per-frame path does not
// allocate: replaces the global operator new/delete with versions that count
// while counting is on. A replacement of operator new must be defined once
// per program, so include this header in exactly one source file of a test
// executable, and give such tests an executable of their own.
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

// GCC 12 inlines the replaced operator delete into std::allocator and then
// sees free() on memory from "new"; here new is malloc, so they do match.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace ratslam::testing::detail {
inline std::atomic<long> g_allocations{0};
inline std::atomic<bool> g_counting{false};
}  // namespace ratslam::testing::detail

void* operator new(std::size_t size) {
    using namespace ratslam::testing::detail;
    if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
    if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace ratslam::testing {

// Runs `body` with allocations counted; returns how many there were.
template <typename F>
long allocations_in(F&& body) {
    detail::g_allocations = 0;
    detail::g_counting = true;
    body();
    detail::g_counting = false;
    return detail::g_allocations;
}

}  // namespace ratslam::testing
