#pragma once
// The station's live feed (Server-Sent Events): the run thread and the idle monitor publish,
// each connected page has its own bounded queue, and the HTTP thread drains it at the pace
// the page reads. Publishing never waits for a page: a page that reads slowly loses its
// oldest samples (only its own), sees only the latest bench and progress update, and one that
// stops reading altogether is dropped once its queue of other events is full, so a stalled
// browser can neither slow a run nor make the station hold memory for it.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hb::server {

// How a message may be thinned for a page that falls behind.
enum class Delivery {
  every,   // events, steps, prompts, the end: each one, in order
  sample,  // live readings: the oldest are dropped first when the page falls behind
  latest,  // bench and progress updates: only the newest one of the kind is kept
};

class EventHub {
 public:
  static constexpr std::size_t kMaxQueuedSamples = 256;
  static constexpr std::size_t kMaxQueuedEvents = 2048;

  class Client {
   public:
    // What this page has not been sent yet, as SSE text; empty when nothing is queued.
    std::string take();
    // The page fell behind on events that cannot be thinned: it must reconnect (and read the
    // status again) instead of seeing a run with holes in it.
    bool overflowed() const;
    std::uint64_t dropped_samples() const;

   private:
    friend class EventHub;
    struct Message {
      Delivery delivery;
      std::string event;
      std::string text;
    };
    void push(Delivery delivery, const std::string& event, const std::string& text);

    mutable std::mutex mutex_;
    std::deque<Message> queue_;
    std::size_t samples_ = 0;
    std::size_t others_ = 0;
    std::uint64_t dropped_ = 0;
    bool overflowed_ = false;
    std::function<void()> wake_;
  };

  // `wake` is called (from any thread, under no lock of the caller's) when the client has
  // something new; it must only schedule the drain, never do it.
  std::shared_ptr<Client> subscribe(std::function<void()> wake);
  void unsubscribe(const std::shared_ptr<Client>& client);
  void publish(const std::string& event, const nlohmann::json& data,
               Delivery delivery = Delivery::every);
  std::size_t clients() const;

  // "event: NAME\ndata: JSON\n\n"
  static std::string format(const std::string& event, const nlohmann::json& data);

 private:
  mutable std::mutex mutex_;
  std::vector<std::weak_ptr<Client>> clients_;
};

}  // namespace hb::server
