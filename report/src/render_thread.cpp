#include "hb/report/render_thread.hpp"

#include <stdexcept>

#include "hb/report/fonts.hpp"

namespace hb::report {

RenderThread::RenderThread(const Format& format) : format_(format), thread_([this] { work(); }) {}

std::future<std::string> RenderThread::render(const Report& r) {
  std::lock_guard lock(mutex_);
  if (asked_) throw std::logic_error("a render thread renders one report");
  asked_ = true;
  report_ = &r;
  given_.notify_one();
  return result_.get_future();
}

RenderThread::~RenderThread() {
  {
    std::lock_guard lock(mutex_);
    closing_ = true;
    given_.notify_one();
  }
  thread_.join();
}

void RenderThread::work() {
  start_loading_fonts();
  const Report* r = nullptr;
  {
    std::unique_lock lock(mutex_);
    given_.wait(lock, [this] { return report_ != nullptr || closing_; });
    r = report_;
  }
  if (r == nullptr) return;
  try {
    result_.set_value(format_.render(*r));
  } catch (...) {
    // Passed on whole to the caller's future, where it is rethrown as it was.
    result_.set_exception(std::current_exception());
  }
}

}  // namespace hb::report
