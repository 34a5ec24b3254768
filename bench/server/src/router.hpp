#pragma once
// What the station answers: the page's files and the JSON API (docs/api.md), request by
// request, on the I/O thread. Every request must name this station as its Host; the API
// wants the token too, when the station has one.
#include <boost/url/url_view.hpp>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "event_hub.hpp"
#include "hb/db/reader.hpp"
#include "http_message.hpp"
#include "run_coordinator.hpp"
#include "security.hpp"
#include "worker_pool.hpp"

namespace hb::server {

class Session;

// What an API handler gives back: a response now, a response later (a run being started),
// or the live feed.
struct Outcome {
  std::optional<Response> now;
  bool deferred = false;
  bool events = false;
};

class Router {
 public:
  Router(RunCoordinator& station, EventHub& hub, db::RunReader& store, Security security)
      : station_(station), hub_(hub), store_(store), security_(std::move(security)) {}

  Security& security() { return security_; }
  EventHub& hub() { return hub_; }
  RunCoordinator& station() { return station_; }
  bool shutting_down = false;

  // `session` is the connection the request came on: a deferred response is sent on it.
  Outcome handle(const Request& req, const std::shared_ptr<Session>& session);

 private:
  Outcome api(const Request& req, const std::vector<std::string>& segments,
              const boost::urls::url_view& url, const std::shared_ptr<Session>& session);
  Response status(const Request& req);
  Response runs(const Request& req, const boost::urls::url_view& url);
  Outcome start_run(const Request& req, const nlohmann::json& body,
                    const std::shared_ptr<Session>& session);
  Response run(const Request& req, int64_t id);
  Outcome recipes(const Request& req, const std::shared_ptr<Session>& session);
  // Reads from `store`: the report is rendered on a worker, with a connection of its own.
  Response report(const Request& req, int64_t id, const std::string& format, db::RunReader& store);
  // `work` run on `pool`, its response sent on `session` when done; 503 at once when too
  // many such requests wait already.
  Outcome later(WorkerPool& pool, const Request& req, const std::shared_ptr<Session>& session,
                std::function<Response(const Request&)> work);
  Response abort(const Request& req, int64_t id, const nlohmann::json& body);
  // An approver's approval of the run's draft certificate (403 for anyone else), with its
  // reports written on a report worker.
  Outcome approve(const Request& req, int64_t id, const std::shared_ptr<Session>& session);
  Response prompt(const Request& req, const nlohmann::json& body);
  Response asset(const Request& req, const std::string& path);

  RunCoordinator& station_;
  EventHub& hub_;
  db::RunReader& store_;
  Security security_;
  // Last, so they stop (their running jobs finished) before anything those jobs use goes.
  // One thread reads the recipes folder (a second listing would only wait for the first's
  // cache); two render reports, 32 waiting at most.
  WorkerPool recipe_worker_{1, 16};
  WorkerPool report_workers_{2, 32};
};

}  // namespace hb::server
