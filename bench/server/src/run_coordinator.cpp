#include "run_coordinator.hpp"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <sstream>

#include <fmt/format.h>

#include "hb/app/central_sync.hpp"
#include "hb/app/files.hpp"
#include "hb/app/instrument_lease.hpp"
#include "hb/app/plan_summary.hpp"
#include "hb/app/session.hpp"
#include "hb/common/errors.hpp"
#include "hb/common/version.hpp"

namespace hb::server {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json vec(const sequencer::Vec3& v) { return json::array({v[0], v[1], v[2]}); }

// The pages plot a dwell's readings: ten a second of lab time, and twenty a second of real
// time, is what a plot can show, so a faster sensor, a paced simulated bench, or the virtual
// clock's thousands a second, is thinned for them (the store keeps every reading). Progress
// within a step is sent at most ten times a second for the same reason; a new step, a
// prompt, a change of state always goes out at once.
constexpr double kSampleSpacing_s = 0.1;
constexpr double kSampleWallSpacing_s = 0.05;
constexpr auto kProgressWallSpacing = std::chrono::milliseconds(100);

void log_line(const std::string& line) {
  std::cerr << "bench serve: " << line << "\n" << std::flush;
}

// A recipe's name as the API takes it: its file stem (".json" may be given too).
bool plain_name(const std::string& name) {
  if (name.empty() || name.size() > 128 || name.front() == '.') return false;
  return std::all_of(name.begin(), name.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '.' || c == '_' || c == '-';
  });
}

const char* phase_of(sequencer::StepKind kind, bool started) {
  switch (kind) {
    case sequencer::StepKind::dwell:
      return started ? "acquiring" : "settling";
    case sequencer::StepKind::power_cycle:
      return "power cycle";
    case sequencer::StepKind::prompt:
      return "prompt";
    case sequencer::StepKind::wait:
      return "waiting";
  }
  return "running";
}

}  // namespace

Reply refusal(unsigned status, const std::string& message) {
  return {status, json{{"error", message}}};
}

const char* RunCoordinator::to_string(State s) {
  switch (s) {
    case State::idle:
      return "idle";
    case State::starting:
      return "starting";
    case State::running:
      return "running";
    case State::prompt:
      return "prompt";
    case State::stopping:
      return "stopping";
    case State::analysing:
      return "analysing";
  }
  return "idle";
}

// The run as the pages see it, after the store has it (app::Recorder calls this second).
// Runs on the run thread: it only notes and publishes, never waits.
class RunCoordinator::Observer final : public sequencer::RunObserver {
 public:
  explicit Observer(RunCoordinator& station) : s_(station) {}

  void step_started(const sequencer::PlannedStep& step,
                    const std::optional<sequencer::Vec3>& readback_nT) override {
    {
      std::lock_guard lock(s_.mutex_);
      if (!s_.live_) return;
      s_.live_->step = step.index;
      s_.live_->phase = phase_of(step.kind, true);
      s_.live_->readback = readback_nT;
      s_.live_->samples = 0;
      s_.live_->last_sample_t_s = -1.0;
    }
    s_.hub_.publish("step", step_json(step, "started", readback_nT));
    s_.publish_progress();
  }

  void samples(const sequencer::PlannedStep& step,
               const std::vector<app::MagSample>& batch) override {
    std::vector<json> shown;
    {
      std::lock_guard lock(s_.mutex_);
      if (!s_.live_) return;
      auto& live = *s_.live_;
      const auto now = std::chrono::steady_clock::now();
      // The readings come in batches (about a second of them); the pages may get one per
      // kSampleWallSpacing of real time since the last one sent, spread evenly over the lab
      // time the batch covers, and never more than one per kSampleSpacing_s of lab time. A
      // budget per batch, not per reading: every reading of a batch arrives at the same moment.
      double spacing = kSampleSpacing_s;
      if (live.last_sample_t_s >= 0.0 && !batch.empty()) {
        const double wall_s = std::chrono::duration<double>(now - live.last_sample_wall).count();
        const double allowed = std::max(1.0, std::floor(wall_s / kSampleWallSpacing_s));
        spacing = std::max(spacing, (batch.back().t_s - live.last_sample_t_s) / allowed);
      }
      for (const auto& m : batch) {
        if (m.valid) {
          ++live.samples;
          ++live.samples_done;
        }
        // The dwell's first reading always, so its plot starts where the dwell does.
        if (live.last_sample_t_s < 0.0 || m.t_s - live.last_sample_t_s >= spacing - 1e-9) {
          live.last_sample_t_s = m.t_s;
          live.last_sample_wall = now;
          shown.push_back({{"step", step.index},
                           {"t_s", m.t_s},
                           {"field_nT", vec(m.field_nT)},
                           {"valid", m.valid},
                           {"n", live.samples}});
        }
      }
    }
    for (const auto& j : shown) s_.hub_.publish("sample", j, Delivery::sample);
    s_.publish_progress(false);
  }

  void step_completed(const sequencer::PlannedStep& step,
                      const std::optional<sequencer::Vec3>& readback_nT) override {
    {
      std::lock_guard lock(s_.mutex_);
      if (!s_.live_) return;
      if (readback_nT) s_.live_->readback = readback_nT;
      // After the last step the sequencer makes the bench safe before anything else.
      if (s_.live_->recipe && step.index + 1 == s_.live_->recipe->plan.steps.size())
        s_.live_->phase = "safe state";
    }
    s_.hub_.publish("step", step_json(step, "completed", readback_nT));
    s_.publish_progress();
  }

  void step_failed(const sequencer::PlannedStep& step, const std::string& reason) override {
    json j = step_json(step, "failed", std::nullopt);
    j["reason"] = reason;
    s_.hub_.publish("step", j);
  }

  void event(common::EventKind kind, const std::string& message) override {
    s_.hub_.publish(
        "event", {{"kind", common::to_string(kind)}, {"message", message}, {"at", app::now_iso()}});
  }

  // The chamber during a soak, as the run reads it (every ~10 s of lab time).
  void soak_progress(const sequencer::PlannedStep& step,
                     const sequencer::SoakProgress& p) override {
    const auto& k = *step.soak;
    s_.hub_.publish("soak", {{"step", step.index},
                             {"plateau", k.plateau + 1},
                             {"plateaus", k.plateaus},
                             {"setpoint_C", p.setpoint_C},
                             {"air_C", p.reading.air_C},
                             {"dut_C", p.reading.dut_C},
                             {"phase", p.phase},
                             {"stable_for_s", p.stable_for_s},
                             {"stable_s", k.stable_s},
                             {"dut_lag_s", k.dut_lag_s},
                             {"fraction", p.fraction}});
  }

  void progress(const sequencer::Progress& p) override {
    bool new_step = false;
    {
      std::lock_guard lock(s_.mutex_);
      if (!s_.live_) return;
      auto& live = *s_.live_;
      const auto& steps = live.recipe->plan.steps;
      if (p.step_index >= steps.size()) {
        live.phase = "done";
        new_step = true;
      } else if (live.step != p.step_index) {
        live.step = p.step_index;
        live.phase = phase_of(steps[p.step_index].kind, false);
        live.samples = 0;
        new_step = true;
      }
      live.fraction = p.fraction;
      live.eta_s = p.eta_s;
    }
    s_.publish_progress(new_step);
  }

 private:
  static json step_json(const sequencer::PlannedStep& step, const char* state,
                        const std::optional<sequencer::Vec3>& readback_nT) {
    json j = {{"index", step.index},
              {"kind", sequencer::to_string(step.kind)},
              {"role", sequencer::to_string(step.role)},
              {"label", step.label},
              {"state", state},
              {"readback_nT", readback_nT ? vec(*readback_nT) : json(nullptr)}};
    if (step.kind == sequencer::StepKind::dwell) {
      j["setpoint_nT"] = vec(step.field_nT);
      j["samples_planned"] = step.samples;
    }
    return j;
  }
  RunCoordinator& s_;
};

RunCoordinator::RunCoordinator(CoordinatorOptions options, EventHub& hub)
    : options_(std::move(options)),
      hub_(hub),
      view_(options_.config, hub),
      monitor_({options_.config, options_.db_path, options_.seed}, view_,
               [this](bool watching, const std::string& why_not) {
                 view_.set_source(watching ? "monitor" : "none", why_not);
               }) {}

RunCoordinator::~RunCoordinator() { join(); }

void RunCoordinator::join() {
  monitor_.stop();
  if (thread_.joinable()) thread_.join();
}

void RunCoordinator::start() { monitor_.start(); }

json RunCoordinator::live_json_locked() const {
  if (!live_) return nullptr;
  const auto& live = *live_;
  const auto& plan = live.recipe->plan;
  json j = {{"id", live.id == 0 ? json(nullptr) : json(live.id)},
            {"recipe", plan.recipe_name},
            {"serial", live.serial.empty() ? json(nullptr) : json(live.serial)},
            {"operator", live.operator_name},
            {"started_at", live.started_at},
            {"elapsed_s",
             std::chrono::duration<double>(std::chrono::steady_clock::now() - live.t0).count()},
            {"phase", live.phase},
            {"steps", plan.steps.size()},
            {"samples_done", live.samples_done},
            {"samples_total", plan.total_samples()},
            {"fraction", live.fraction},
            {"eta_s", live.eta_s},
            {"sim_speed", options_.sim_speed}};
  // The ETA is lab time; how long that takes here depends on the clock the bench runs on.
  const bool simulated = options_.config.coil == "sim" && options_.config.magnetometer == "sim";
  j["eta_wall_s"] = !simulated               ? live.eta_s
                    : options_.sim_speed > 0 ? live.eta_s / options_.sim_speed
                                             : 0.0;
  if (live.step && *live.step < plan.steps.size()) {
    const auto& step = plan.steps[*live.step];
    j["step"] = step.index;
    j["label"] = step.label;
    j["kind"] = sequencer::to_string(step.kind);
    j["role"] = sequencer::to_string(step.role);
    j["setpoint_nT"] = step.kind == sequencer::StepKind::dwell ? vec(step.field_nT) : json(nullptr);
    j["samples"] = live.samples;
    j["samples_planned"] = step.samples;
  } else {
    j["step"] = live.step ? json(*live.step) : json(nullptr);
    j["label"] = live.step ? "done" : "";
    j["setpoint_nT"] = nullptr;
    j["samples"] = 0;
    j["samples_planned"] = 0;
  }
  j["readback_nT"] = live.readback ? vec(*live.readback) : json(nullptr);
  return j;
}

void RunCoordinator::publish_progress(bool now) {
  json j;
  {
    std::lock_guard lock(mutex_);
    if (live_) {
      const auto t = std::chrono::steady_clock::now();
      if (!now && t - live_->last_progress_wall < kProgressWallSpacing) return;
      live_->last_progress_wall = t;
    }
    j = live_json_locked();
    j["state"] = to_string(state_);
  }
  hub_.publish("progress", j, Delivery::latest);
}

json RunCoordinator::status() const {
  std::lock_guard lock(mutex_);
  json prompt = nullptr;
  if (prompt_) prompt = {{"message", prompt_->message}, {"since", prompt_->since}};
  json sensor = nullptr;
  if (const auto serial = view_.sensor_serial()) sensor = *serial;
  return {{"state", to_string(state_)},
          {"instruments", view_.to_json()},
          {"sensor_serial", sensor},
          {"run", live_json_locked()},
          {"prompt", prompt},
          {"last_run", last_end_ ? *last_end_ : json(nullptr)},
          {"station",
           {{"version", common::software_identity()},
            {"database", options_.db_path},
            {"recipes", options_.recipes_dir},
            {"report_dir", options_.report_dir},
            {"sim_speed", options_.sim_speed},
            {"simulated", options_.config.coil == "sim" && options_.config.magnetometer == "sim"},
            {"name", options_.config.station.name}}}};
}

std::optional<fs::path> RunCoordinator::recipe_path(const std::string& requested) const {
  std::string name = requested;
  if (name.size() > 5 && name.ends_with(".json")) name.resize(name.size() - 5);
  if (!plain_name(name)) return std::nullopt;
  std::error_code ec;
  const fs::path folder = fs::canonical(options_.recipes_dir, ec);
  if (ec) return std::nullopt;
  const fs::path file = fs::canonical(folder / (name + ".json"), ec);
  // Links are followed, and what they lead to must still be a file of the folder itself.
  if (ec || file.parent_path() != folder || !fs::is_regular_file(file, ec)) return std::nullopt;
  return file;
}

std::vector<std::shared_ptr<const RunCoordinator::RecipeEntry>> RunCoordinator::recipes() const {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(options_.recipes_dir, ec)) {
    const std::string file = entry.path().filename().string();
    if (!file.ends_with(".json") || file.ends_with(".schema.json")) continue;
    const std::string name = file.substr(0, file.size() - 5);
    if (recipe_path(name)) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  std::lock_guard listing(listing_mutex_);
  std::map<std::string, std::shared_ptr<const RecipeEntry>> before, seen;
  {
    std::lock_guard lock(cache_mutex_);
    before = recipe_cache_;
  }
  std::vector<std::shared_ptr<const RecipeEntry>> out;
  for (const auto& name : names) {
    const auto path = recipe_path(name);
    if (!path) continue;
    const auto modified = fs::last_write_time(*path, ec);
    const auto size = ec ? 0 : fs::file_size(*path, ec);
    auto cached = before.find(path->string());
    if (!ec && cached != before.end() && cached->second->name == name &&
        cached->second->modified == modified && cached->second->size == size) {
      seen.insert(*cached);
      out.push_back(cached->second);
      continue;
    }
    auto e = std::make_shared<RecipeEntry>();
    e->name = name;
    e->modified = modified;
    e->size = size;
    json item = {{"name", name}, {"file", path->filename().string()}};
    try {
      auto recipe = std::make_shared<const app::RecipeFile>(app::load_recipe(path->string()));
      item["plan"] = app::plan_summary(*recipe, options_.config);
      item["error"] = nullptr;
      e->loads = true;
      e->purpose = recipe->plan.purpose;
      e->recipe = std::move(recipe);
    } catch (const std::exception& ex) {
      // Listed all the same: the technician sees why it cannot be started.
      item["plan"] = nullptr;
      item["error"] = ex.what();
    }
    e->item = item.dump(-1, ' ', false, json::error_handler_t::replace);
    if (!ec) seen[path->string()] = e;
    out.push_back(std::move(e));
  }
  std::lock_guard lock(cache_mutex_);
  recipe_cache_ = std::move(seen);  // files gone from the folder are forgotten
  return out;
}

json RunCoordinator::default_recipe(
    const std::vector<std::shared_ptr<const RecipeEntry>>& recipes) const {
  if (const auto& wanted = options_.config.station.default_recipe)
    for (const auto& r : recipes)
      if (r->name == *wanted && r->loads) return r->name;
  for (const auto& r : recipes)
    if (r->loads && r->purpose == "calibration") return r->name;
  for (const auto& r : recipes)
    if (r->loads) return r->name;
  return nullptr;
}

std::shared_ptr<const app::RecipeFile> RunCoordinator::cached_recipe(const fs::path& path) const {
  std::error_code ec;
  const auto modified = fs::last_write_time(path, ec);
  const auto size = ec ? 0 : fs::file_size(path, ec);
  if (ec) return nullptr;
  std::lock_guard lock(cache_mutex_);
  const auto it = recipe_cache_.find(path.string());
  if (it == recipe_cache_.end() || it->second->modified != modified || it->second->size != size)
    return nullptr;
  return it->second->recipe;
}

std::optional<Reply> RunCoordinator::start_run(const StartRequest& request,
                                               std::function<void(Reply)> done) {
  const auto path = recipe_path(request.recipe);
  if (!path)
    return refusal(404, "no recipe named '" + request.recipe + "' in the recipes folder " +
                            options_.recipes_dir);
  std::shared_ptr<const app::RecipeFile> recipe;
  app::NewRun check;
  check.config = options_.config;
  check.instruments.sim_speed = options_.sim_speed;
  check.report_dir = options_.report_dir;
  try {
    recipe = cached_recipe(*path);
    if (!recipe) recipe = std::make_shared<const app::RecipeFile>(app::load_recipe(path->string()));
    app::check_new_run(*recipe, check);
  } catch (const common::InputError& e) {
    return refusal(400, e.what());
  }
  std::thread previous;
  {
    std::lock_guard lock(mutex_);
    if (shutting_down_) return refusal(503, "the station is shutting down");
    if (state_ != State::idle)
      return refusal(409, live_ && live_->id != 0
                              ? fmt::format("run {} is going ({}): one run at a time", live_->id,
                                            to_string(state_))
                              : std::string("a run is starting: one run at a time"));
    state_ = State::starting;
    LiveRun live;
    live.recipe = recipe;
    live.operator_name = request.operator_name;
    if (request.serial) live.serial = *request.serial;
    live.started_at = app::now_iso();
    live.t0 = std::chrono::steady_clock::now();
    live_ = std::move(live);
    prompt_.reset();
    answer_.reset();
    stop_ = false;
    stop_reason_.clear();
    previous = std::move(thread_);
  }
  // The thread of the run before, which has already ended.
  if (previous.joinable()) previous.join();
  thread_ = std::thread(&RunCoordinator::run_thread, this, request, recipe, std::move(done));
  publish_progress();
  return std::nullopt;
}

void RunCoordinator::run_thread(StartRequest request, std::shared_ptr<const app::RecipeFile> recipe,
                                std::function<void(Reply)> done) {
  bool responded = false;
  auto respond = [&](Reply r) {
    if (!responded && done) done(std::move(r));
    responded = true;
  };
  std::optional<app::RunEnd> end;
  std::string failure;
  // The run takes the instruments over: the monitor closes them and gives the lease up.
  monitor_.stop();
  view_.set_source("run");
  try {
    app::NewRun run;
    run.config = options_.config;
    run.instruments.seed = options_.seed;
    run.instruments.sim_speed = options_.sim_speed;
    run.instruments.wrap = [this](app::InstrumentSet& set) { app::watch_instruments(set, view_); };
    run.serial = request.serial;
    run.operator_name = request.operator_name;
    run.db_path = options_.db_path;
    run.report_dir = options_.report_dir;

    Observer observer(*this);
    std::ostringstream results;  // the Table-1 text a terminal shows; the page has its own
    app::RunHooks hooks;
    hooks.live = &observer;
    hooks.ask = [this](const std::string& message) { return ask(message); };
    hooks.stop = &stop_;
    hooks.stop_reason = [this] {
      std::lock_guard lock(mutex_);
      return stop_reason_;
    };
    hooks.out = &results;
    hooks.err = &std::cerr;
    hooks.started = [&](int64_t id) {
      {
        std::lock_guard lock(mutex_);
        live_->id = id;
        if (live_->serial.empty()) live_->serial = view_.sensor_serial().value_or("");
        if (state_ == State::starting) state_ = State::running;
      }
      respond({201, json{{"id", id}}});
      publish_progress();
    };
    hooks.measured = [this] {
      {
        std::lock_guard lock(mutex_);
        if (live_) live_->phase = "analysing";
        state_ = State::analysing;
      }
      publish_progress();
    };
    // The configuration's station.sync_to syncs each run to the central store as `bench run`
    // does; the station id and the URI are settled before anything moves.
    end = app::run_recipe_in_database(*recipe, run, hooks, log_line);
  } catch (const app::InstrumentsBusyError& e) {
    failure = e.what();
    respond(refusal(409, e.what()));
  } catch (const common::InputError& e) {
    failure = e.what();
    respond(refusal(400, e.what()));
  } catch (const app::InstrumentsUnreachableError& e) {
    failure = std::string("cannot reach the instruments: ") + e.what();
    respond(refusal(503, failure));
  } catch (const std::exception& e) {
    failure = e.what();
    respond(refusal(500, failure));
  }
  finish(end, failure);
}

sequencer::PromptAnswer RunCoordinator::ask(const std::string& message) {
  json shown;
  {
    std::lock_guard lock(mutex_);
    prompt_ = Prompt{message, app::now_iso()};
    answer_.reset();
    if (state_ == State::running) state_ = State::prompt;
    if (live_) live_->phase = "prompt";
    shown = {{"message", message}, {"since", prompt_->since}};
  }
  hub_.publish("prompt", shown);
  publish_progress();
  sequencer::PromptAnswer answer;  // not proceeding: a stop came first
  {
    std::unique_lock lock(mutex_);
    prompt_cv_.wait(lock, [&] { return answer_.has_value() || stop_.load(); });
    if (answer_) answer = *answer_;
    answer_.reset();
    prompt_.reset();
    if (state_ == State::prompt) state_ = State::running;
  }
  hub_.publish("prompt", nullptr);
  publish_progress();
  return answer;
}

std::optional<Reply> RunCoordinator::abort_run(int64_t run_id, const std::string& who) {
  {
    std::lock_guard lock(mutex_);
    if (!live_ || live_->id != run_id) return std::nullopt;
    if (state_ == State::analysing)
      return refusal(409, fmt::format("run {} has finished measuring and is being analysed; "
                                      "there is nothing left to stop",
                                      run_id));
    if (state_ != State::stopping) {
      stop_reason_ = "stopped by the operator from the station (Abort" +
                     (who.empty() ? std::string() : " by " + who) + ")";
      stop_ = true;
      state_ = State::stopping;
      if (live_) live_->phase = "stopping";
    }
  }
  prompt_cv_.notify_all();
  publish_progress();
  return Reply{202, json{{"id", run_id}, {"state", "stopping"}}};
}

Reply RunCoordinator::answer_prompt(const std::string& answer, const std::string& who) {
  json reply;
  {
    std::lock_guard lock(mutex_);
    if (!prompt_) return refusal(409, "no prompt is waiting for an answer");
    if (answer_ || stop_) return refusal(409, "the prompt has been answered already");
    sequencer::PromptAnswer a;
    a.proceed = true;
    a.answer = answer;
    a.by = who.empty() && live_ ? live_->operator_name : who;
    a.at = app::now_iso();
    reply = {{"answered", true}, {"message", prompt_->message}, {"by", a.by}, {"at", a.at}};
    answer_ = a;
  }
  prompt_cv_.notify_all();
  return {200, reply};
}

void RunCoordinator::shutdown(std::function<void(bool)> done) {
  bool analysing = false;
  {
    std::lock_guard lock(mutex_);
    shutting_down_ = true;
    if (state_ != State::idle) {
      on_shutdown_ = std::move(done);
      stopped_by_shutdown_ = true;
      if (state_ != State::stopping && state_ != State::analysing) {
        stop_reason_ = "stopped by the operator (signal)";
        stop_ = true;
        state_ = State::stopping;
        if (live_) live_->phase = "stopping";
      }
      analysing = state_ == State::analysing;
      done = nullptr;
    }
  }
  // The bench is safe and the run stored; a sync to the central store must not hold the
  // station's end (it fails, is logged on the run, and the next sync retries it).
  if (analysing) app::cancel_central_work();
  prompt_cv_.notify_all();
  if (done) {
    monitor_.stop();
    done(false);
  }
}

void RunCoordinator::finish(const std::optional<app::RunEnd>& end, const std::string& failure) {
  json e = {{"id", nullptr},
            {"status", "not started"},
            {"reason", failure},
            {"verdict", nullptr},
            {"passed", nullptr}};
  bool shutting = false;
  bool stopped = false;
  std::function<void(bool)> on_shutdown;
  {
    std::lock_guard lock(mutex_);
    const int64_t id = end ? end->run_id : (live_ ? live_->id : 0);
    if (id != 0) e["id"] = id;
    if (end) {
      e["status"] = common::to_string(end->status);
      e["reason"] = end->reason;
      if (end->status == common::RunStatus::completed) {
        // As GET /api/runs/{id} says it: the decision, or not_validated without one.
        e["passed"] = end->decision ? json(*end->decision == analysis::Decision::pass) : json();
        e["verdict"] = end->decision ? analysis::to_string(*end->decision) : "not_validated";
        e["certificate"] = end->certificate ? json(*end->certificate) : json();
      }
    } else if (id != 0) {
      // Stored, then something outside the run itself failed (the analysis' store, say).
      e["status"] = "failed";
    }
    last_end_ = e;
    live_.reset();
    prompt_.reset();
    answer_.reset();
    state_ = State::idle;
    shutting = shutting_down_;
    stopped = stopped_by_shutdown_;
    on_shutdown = std::move(on_shutdown_);
  }
  if (end)
    log_line(fmt::format("run {} {}{}{}", end->run_id, common::to_string(end->status),
                         e["verdict"].is_string() ? ": " + e["verdict"].get<std::string>() : "",
                         end->reason.empty() ? "" : " (" + end->reason + ")"));
  else
    log_line("the run did not start: " + failure);
  if (!shutting) monitor_.start();
  publish_progress();
  hub_.publish("end", e);
  if (shutting && on_shutdown) on_shutdown(stopped);
}

}  // namespace hb::server
