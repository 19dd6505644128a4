#pragma once
// Host-side data parallelism for the light-field code (scene rendering, resampling): plain std::thread, one
// worker per hardware thread, work items handed out dynamically so that uneven items (a layer covering part of a
// view) balance.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace holocl::detail {

/// Runs body(k) for every k in [0, n), on up to hardware_concurrency threads. The first exception thrown by a
/// body is rethrown here after all workers stopped.
template <class F>
void parallel_for(std::size_t n, F&& body) {
  const std::size_t threads = std::max<std::size_t>(1, std::min<std::size_t>(n, std::thread::hardware_concurrency()));
  if (threads <= 1) {
    for (std::size_t k = 0; k < n; ++k) body(k);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex m;
  auto work = [&] {
    for (std::size_t k; (k = next.fetch_add(1)) < n;) {
      try {
        body(k);
      } catch (...) {
        std::lock_guard<std::mutex> lock(m);
        if (!error) error = std::current_exception();
        next = n;
      }
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace holocl::detail
