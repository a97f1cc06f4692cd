// Work spread over threads with results independent of their number: the caller splits
// the work into pieces whose results it combines in a fixed order.
#pragma once

#include <cstddef>
#include <exception>
#include <functional>
#include <thread>
#include <vector>

namespace gradcomp {

// The threads a command uses: the machine's hardware threads (1 to 64).
inline int DefaultThreads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n < 64u ? n : 64u);
}

// Runs work(i) for every i < n, each on its own thread (i = 0 on the caller's), and
// returns when all have ended; then rethrows the exception of the lowest i that threw.
inline void RunOnThreads(std::size_t n, const std::function<void(std::size_t)>& work) {
  std::vector<std::exception_ptr> errors(n);
  const auto guarded = [&](std::size_t i) {
    try {
      work(i);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  };
  {
    std::vector<std::jthread> workers;
    workers.reserve(n > 0 ? n - 1 : 0);
    for (std::size_t i = 1; i < n; ++i) workers.emplace_back(guarded, i);
    if (n > 0) guarded(0);
  }
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace gradcomp
