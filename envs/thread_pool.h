// A fixed pool of worker threads for data-parallel loops over envs.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace mvrl {

class ThreadPool {
 public:
  explicit ThreadPool(int threads);  // threads <= 1: run everything on the caller
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }
  // fn(i) for i in [0, n), in contiguous chunks, the caller taking one chunk.
  // The first exception thrown by any fn is rethrown here.
  void parallel_for(int n, const std::function<void(int)>& fn);

 private:
  void work(int id);

  std::vector<std::thread> workers_;
  std::mutex m_;
  std::condition_variable cv_, done_cv_;
  const std::function<void(int)>* fn_ = nullptr;
  int n_ = 0;
  int generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace mvrl
