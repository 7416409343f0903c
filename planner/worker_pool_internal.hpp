// A fixed set of worker threads that run batches of independent jobs with the calling thread
// (the sequence model's placements made ahead, planner/sequence_space.hpp). The threads are
// started once and reused: a batch costs a wake-up, not a thread start, which on small batches
// cost more than the jobs. Which thread runs which job is not fixed (each takes the next job
// left), so jobs must not depend on it beyond the worker index they are given (0 is the caller).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace regrasp::planner {

class WorkerPool {
 public:
  // `threads` in all, the caller included (at least 1: then run() calls fn on the caller only).
  explicit WorkerPool(int threads) {
    for (int w = 1; w < threads; ++w) workers_.emplace_back([this, w] { loop(w); });
  }
  ~WorkerPool() {
    {
      std::lock_guard<std::mutex> lock(m_);
      stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : workers_) t.join();
  }
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }
  // Smaller batches run on the caller alone: waking the workers costs more than they save.
  static constexpr std::size_t kMinParallelJobs = 8;

  // fn(job, worker) for every job in [0, count), on the workers and the caller; returns when all
  // have run. The first exception a job throws is rethrown here (the other jobs still run).
  void run(std::size_t count, const std::function<void(std::size_t, int)>& fn) {
    if (count == 0) return;
    error_ = nullptr;
    if (workers_.empty() || count < kMinParallelJobs) {
      for (std::size_t j = 0; j < count; ++j) fn(j, 0);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(m_);
      fn_ = &fn;
      count_ = count;
      next_.store(0);
      busy_ = static_cast<int>(workers_.size());
      ++generation_;
    }
    wake_.notify_all();
    take(0);
    std::unique_lock<std::mutex> lock(m_);
    done_.wait(lock, [this] { return busy_ == 0; });
    fn_ = nullptr;
    if (error_) std::rethrow_exception(error_);
  }

 private:
  void take(int worker) {
    for (std::size_t j; (j = next_.fetch_add(1)) < count_;) {
      try {
        (*fn_)(j, worker);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_m_);
        if (!error_) error_ = std::current_exception();
      }
    }
  }
  void loop(int worker) {
    unsigned seen = 0;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(m_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
      }
      take(worker);
      {
        std::lock_guard<std::mutex> lock(m_);
        --busy_;
      }
      done_.notify_one();
    }
  }

  std::vector<std::thread> workers_;
  std::mutex m_, error_m_;
  std::condition_variable wake_, done_;
  const std::function<void(std::size_t, int)>* fn_ = nullptr;
  std::size_t count_ = 0;
  std::atomic<std::size_t> next_{0};
  int busy_ = 0;
  unsigned generation_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace regrasp::planner
