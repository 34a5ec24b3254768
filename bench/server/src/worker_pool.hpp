#pragma once
// Threads for the station's slow answers (a recipe folder to check and predict, a report to
// render), so that the one I/O thread is never held by them: it hands a job over and answers
// other requests while the job runs. Bounded twice: so many threads, and so many jobs waiting;
// a job beyond that is refused at once rather than queued without end.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace hb::server {

class WorkerPool {
 public:
  WorkerPool(std::size_t threads, std::size_t max_waiting);
  ~WorkerPool();  // lets the running jobs finish, drops the waiting ones
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // False when `max_waiting` jobs wait already: the caller refuses the request.
  bool post(std::function<void()> job);

 private:
  void work();

  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> jobs_;
  std::size_t max_waiting_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace hb::server
