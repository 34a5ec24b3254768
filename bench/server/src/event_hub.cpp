#include "event_hub.hpp"

#include <algorithm>

namespace hb::server {

std::string EventHub::format(const std::string& event, const nlohmann::json& data) {
  // dump() escapes control characters, so the data is one line, as SSE needs.
  return "event: " + event +
         "\ndata: " + data.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n\n";
}

void EventHub::Client::push(Delivery delivery, const std::string& event, const std::string& text) {
  std::lock_guard lock(mutex_);
  if (overflowed_) return;
  switch (delivery) {
    case Delivery::latest:
      for (auto& m : queue_)
        if (m.delivery == Delivery::latest && m.event == event) {
          m.text = text;  // the page sees the newest state; the older one is stale anyway
          return;
        }
      break;
    case Delivery::sample:
      if (samples_ >= kMaxQueuedSamples) {
        const auto oldest = std::find_if(queue_.begin(), queue_.end(), [](const Message& m) {
          return m.delivery == Delivery::sample;
        });
        if (oldest != queue_.end()) {
          queue_.erase(oldest);
          --samples_;
          ++dropped_;
        }
      }
      ++samples_;
      break;
    case Delivery::every:
      if (others_ >= kMaxQueuedEvents) {
        overflowed_ = true;
        queue_.clear();
        samples_ = others_ = 0;
        return;
      }
      ++others_;
      break;
  }
  queue_.push_back({delivery, event, text});
}

std::string EventHub::Client::take() {
  std::lock_guard lock(mutex_);
  std::string out;
  for (const auto& m : queue_) out += m.text;
  queue_.clear();
  samples_ = others_ = 0;
  return out;
}

bool EventHub::Client::overflowed() const {
  std::lock_guard lock(mutex_);
  return overflowed_;
}

std::uint64_t EventHub::Client::dropped_samples() const {
  std::lock_guard lock(mutex_);
  return dropped_;
}

std::shared_ptr<EventHub::Client> EventHub::subscribe(std::function<void()> wake) {
  auto client = std::make_shared<Client>();
  client->wake_ = std::move(wake);
  std::lock_guard lock(mutex_);
  clients_.push_back(client);
  return client;
}

void EventHub::unsubscribe(const std::shared_ptr<Client>& client) {
  std::lock_guard lock(mutex_);
  std::erase_if(clients_, [&](const std::weak_ptr<Client>& w) {
    const auto c = w.lock();
    return !c || c == client;
  });
}

void EventHub::publish(const std::string& event, const nlohmann::json& data, Delivery delivery) {
  const std::string text = format(event, data);
  std::vector<std::shared_ptr<Client>> targets;
  {
    std::lock_guard lock(mutex_);
    targets.reserve(clients_.size());
    for (const auto& w : clients_)
      if (auto c = w.lock()) targets.push_back(std::move(c));
  }
  for (const auto& c : targets) {
    c->push(delivery, event, text);
    if (c->wake_) c->wake_();
  }
}

std::size_t EventHub::clients() const {
  std::lock_guard lock(mutex_);
  return clients_.size();
}

}  // namespace hb::server
