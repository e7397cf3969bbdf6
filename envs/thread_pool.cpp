#include "envs/thread_pool.h"

namespace mvrl {

ThreadPool::ThreadPool(int threads) {
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this, i] { work(i); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(m_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : workers_) t.join();
}

namespace {
void chunk(int n, int parts, int id, int& begin, int& end) {
  begin = static_cast<int>(static_cast<long>(n) * id / parts);
  end = static_cast<int>(static_cast<long>(n) * (id + 1) / parts);
}
}  // namespace

void ThreadPool::work(int id) {
  int seen = 0;
  while (true) {
    Trampoline call;
    void* fn;
    int n;
    {
      std::unique_lock<std::mutex> lock(m_);
      cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      call = call_;
      fn = fn_;
      n = n_;
    }
    int b, e;
    chunk(n, size(), id, b, e);
    try {
      for (int i = b; i < e; ++i) call(fn, i);
    } catch (...) {
      std::lock_guard<std::mutex> lock(m_);
      if (!error_) error_ = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(m_);
      if (--pending_ == 0) done_cv_.notify_one();
    }
  }
}

void ThreadPool::run(int n, Trampoline call, void* fn) {
  {
    std::lock_guard<std::mutex> lock(m_);
    call_ = call;
    fn_ = fn;
    n_ = n;
    pending_ = static_cast<int>(workers_.size());
    error_ = nullptr;
    ++generation_;
  }
  cv_.notify_all();
  int b, e;
  chunk(n, size(), 0, b, e);
  std::exception_ptr mine;
  try {
    for (int i = b; i < e; ++i) call(fn, i);
  } catch (...) {
    mine = std::current_exception();
  }
  std::unique_lock<std::mutex> lock(m_);
  done_cv_.wait(lock, [&] { return pending_ == 0; });
  if (mine) std::rethrow_exception(mine);
  if (error_) std::rethrow_exception(error_);
}

}  // namespace mvrl
