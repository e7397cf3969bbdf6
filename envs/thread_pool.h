// A fixed pool of worker threads for data-parallel loops over envs.
#pragma once

#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <type_traits>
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
  // The first exception thrown by any fn is rethrown here. With one thread
  // (or one item) it is a plain loop on the caller: no locks, no
  // std::function, no allocation, so a pool of one costs nothing.
  template <typename F>
  void parallel_for(int n, F&& fn) {
    if (workers_.empty() || n <= 1) {
      for (int i = 0; i < n; ++i) fn(i);
      return;
    }
    using Fn = std::remove_reference_t<F>;
    run(n, [](void* f, int i) { (*static_cast<Fn*>(f))(i); }, const_cast<void*>(static_cast<const void*>(&fn)));
  }

 private:
  using Trampoline = void (*)(void*, int);
  void run(int n, Trampoline call, void* fn);
  void work(int id);

  std::vector<std::thread> workers_;
  std::mutex m_;
  std::condition_variable cv_, done_cv_;
  Trampoline call_ = nullptr;
  void* fn_ = nullptr;
  int n_ = 0;
  int generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace mvrl
