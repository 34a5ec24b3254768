#pragma once
// The station's one bench: at most one run at a time, on the run engine `bench run` uses
// (app::run_recipe: the same sequencer, store, lease, analysis and reports), in a thread of
// its own so that nothing the HTTP side does can hold it up; the application's idle monitor
// while no run is going; prompts answered from the page; a safe stop from Abort or a signal.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "event_hub.hpp"
#include "hb/app/configuration.hpp"
#include "hb/app/instrument_watch.hpp"
#include "hb/app/session.hpp"
#include "instrument_view.hpp"

namespace hb::server {

struct CoordinatorOptions {
  app::Configuration config;
  std::string db_path;
  std::string recipes_dir;
  std::string report_dir;
  double sim_speed = 0.0;
  std::optional<std::uint64_t> seed;
};

// An answer for the API: an HTTP status and its JSON body ({"error": ...} for a refusal).
struct Reply {
  unsigned status = 200;
  nlohmann::json body;
};
Reply refusal(unsigned status, const std::string& message);

class RunCoordinator {
 public:
  RunCoordinator(CoordinatorOptions options, EventHub& hub);
  ~RunCoordinator();
  // Stops the idle monitor and waits for the run thread to end. The server calls it once its
  // I/O has stopped and before the I/O context goes: the run thread's last replies and events
  // reach connections that live in that context.
  void join();
  RunCoordinator(const RunCoordinator&) = delete;
  RunCoordinator& operator=(const RunCoordinator&) = delete;

  void start();  // the idle monitor

  nlohmann::json status() const;
  const CoordinatorOptions& options() const { return options_; }

  // One recipe of the folder as GET /api/recipes lists it: `item` is its JSON ({name, file,
  // plan, error}), already written out, since a long plan's is megabytes.
  struct RecipeEntry {
    std::string name;
    bool loads = false;
    std::string purpose;
    std::string item;
    std::shared_ptr<const app::RecipeFile> recipe;  // null when it does not load
    std::filesystem::file_time_type modified{};
    std::uintmax_t size = 0;
  };
  // The recipes folder: every `*.json` but schemas, by file stem, with its plan (or why it
  // does not load). A file is loaded, checked and predicted again only when its modification
  // time or size changed: a long recipe costs its seconds once, not on every call. Slow on
  // the first call: not for the I/O thread.
  std::vector<std::shared_ptr<const RecipeEntry>> recipes() const;
  // The one of `recipes` the page's picker opens on: the configuration's station.default_recipe
  // when it is one of them and loads, else the first calibration that loads, else the first
  // recipe that loads; null when none does. Never a check by accident: the folder's first
  // recipe by name may well be a fault-injection check.
  nlohmann::json default_recipe(
      const std::vector<std::shared_ptr<const RecipeEntry>>& recipes) const;
  // The file of the recipe called `name`, only ever inside the recipes folder: a plain name
  // ([A-Za-z0-9._-], not starting with a dot) whose file, links resolved, lies in the folder.
  std::optional<std::filesystem::path> recipe_path(const std::string& name) const;

  struct StartRequest {
    std::string recipe;
    std::optional<std::string> serial;
    std::string operator_name;
  };
  // Refusals that need no instrument come back at once (404, 400, 409, 503); otherwise the
  // run thread calls `done` once, with 201 {id} when the run is stored, or with the reason
  // it could not start (409 the bench is in use, 400 the bench cannot run the recipe, 503 the
  // instruments cannot be reached).
  std::optional<Reply> start_run(const StartRequest& request, std::function<void(Reply)> done);
  // nullopt: `run_id` is not a run this station is running (the caller tells a finished run
  // from an unknown one).
  std::optional<Reply> abort_run(int64_t run_id, const std::string& who);
  Reply answer_prompt(const std::string& answer, const std::string& who);

  // A signal: a running run stops safely (as `bench run` does), later starts are refused, and
  // `done` is called once no run is going (from the run thread, or at once), saying whether a
  // run had to be stopped.
  void shutdown(std::function<void(bool stopped_a_run)> done);

 private:
  enum class State { idle, starting, running, prompt, stopping, analysing };
  static const char* to_string(State s);
  class Observer;

  struct LiveRun {
    int64_t id = 0;
    std::shared_ptr<const app::RecipeFile> recipe;
    std::string serial;
    std::string operator_name;
    std::string started_at;
    std::chrono::steady_clock::time_point t0{};
    std::optional<std::size_t> step;
    std::string phase = "starting";
    std::optional<sequencer::Vec3> readback;
    std::size_t samples = 0;       // valid samples of the step in progress
    std::size_t samples_done = 0;  // valid samples of the run so far
    double fraction = 0.0;
    double eta_s = 0.0;
    double last_sample_t_s = -1.0;  // the last one sent to the pages (decimation)
    std::chrono::steady_clock::time_point last_sample_wall{};
    std::chrono::steady_clock::time_point last_progress_wall{};
  };

  // The folder's recipe at `path` as the last listing loaded it, if the file is unchanged.
  std::shared_ptr<const app::RecipeFile> cached_recipe(const std::filesystem::path& path) const;
  void run_thread(StartRequest request, std::shared_ptr<const app::RecipeFile> recipe,
                  std::function<void(Reply)> done);
  sequencer::PromptAnswer ask(const std::string& message);
  nlohmann::json live_json_locked() const;
  // `now`: a change the pages must see at once; otherwise at most every 100 ms.
  void publish_progress(bool now = true);
  void finish(const std::optional<app::RunEnd>& end, const std::string& failure);

  CoordinatorOptions options_;
  EventHub& hub_;
  InstrumentView view_;
  app::IdleMonitor monitor_;

  mutable std::mutex mutex_;
  std::condition_variable prompt_cv_;
  State state_ = State::idle;
  std::optional<LiveRun> live_;
  std::optional<nlohmann::json> last_end_;
  struct Prompt {
    std::string message;
    std::string since;
  };
  std::optional<Prompt> prompt_;
  std::optional<sequencer::PromptAnswer> answer_;
  std::atomic<bool> stop_{false};
  std::string stop_reason_;
  bool shutting_down_ = false;
  bool stopped_by_shutdown_ = false;
  std::function<void(bool)> on_shutdown_;
  std::thread thread_;

  // The folder's recipes as last read, by file path; one listing at a time, so a second one
  // finds the first's work done.
  mutable std::mutex listing_mutex_;
  mutable std::mutex cache_mutex_;  // held only to read or replace the map, never while loading
  mutable std::map<std::string, std::shared_ptr<const RecipeEntry>> recipe_cache_;
};

}  // namespace hb::server
