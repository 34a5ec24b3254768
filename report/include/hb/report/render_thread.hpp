#pragma once
// One format of a report rendered on a thread of its own. A run's end renders its report in
// every format; the PDF, the largest job, can then be laid out on the second core while the
// first writes the others. Pango's font maps are per thread, so the thread loads its fonts
// as soon as it starts, while the run is still measuring, not when the report is ready.
#include <condition_variable>
#include <future>
#include <mutex>
#include <string>
#include <thread>

#include "hb/report/formats.hpp"
#include "hb/report/report.hpp"

namespace hb::report {

class RenderThread {
 public:
  // Starts the thread; it loads its fonts at once and then waits for render().
  explicit RenderThread(const Format& format);
  // Hands it a report, at most once. `r` must outlive the future's result.
  std::future<std::string> render(const Report& r);
  const Format& format() const { return format_; }
  // Ends the thread, after the render it was given, if any.
  ~RenderThread();
  RenderThread(const RenderThread&) = delete;
  RenderThread& operator=(const RenderThread&) = delete;

 private:
  void work();

  const Format& format_;
  std::mutex mutex_;
  std::condition_variable given_;
  const Report* report_ = nullptr;
  bool asked_ = false;
  bool closing_ = false;
  std::promise<std::string> result_;
  std::thread thread_;  // last: it starts once everything above exists
};

}  // namespace hb::report
