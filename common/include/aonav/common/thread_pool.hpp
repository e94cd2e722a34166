// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace aonav {

/// A small persistent pool for data-parallel loops: `parallelFor(n, f)` calls f(i) for every
/// i in [0, n) on the workers plus the calling thread and returns when all are done. Workers are
/// started once, so a loop costs microseconds, not a thread start per call.
///
/// `parallelFor` must not be called concurrently on one pool, nor from inside f. f must not throw.
class ThreadPool {
 public:
  /// `threads` counts the calling thread: 1 runs everything inline.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }
  void parallelFor(size_t n, const std::function<void(size_t)>& f);

 private:
  void workerLoop();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable done_;
  const std::function<void(size_t)>* job_ = nullptr;
  size_t job_size_ = 0;
  size_t next_ = 0;
  size_t finished_ = 0;
  unsigned generation_ = 0;
  int busy_ = 0;
  bool stop_ = false;
};

}  // namespace aonav
