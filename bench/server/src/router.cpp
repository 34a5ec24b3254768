#include "router.hpp"

#include <algorithm>
#include <boost/url/parse.hpp>
#include <cctype>
#include <initializer_list>

#include <fmt/format.h>

#include "api.hpp"
#include "assets.hpp"
#include "connection.hpp"
#include "hb/app/certificates.hpp"
#include "hb/app/files.hpp"
#include "hb/app/session.hpp"
#include "hb/common/json_reader.hpp"
#include "hb/common/text.hpp"
#include "hb/report/control_charts.hpp"
#include "hb/report/formats.hpp"
#include "quality.hpp"

namespace hb::server {

using nlohmann::json;

namespace {

constexpr std::size_t kMaxTextField = 200;
constexpr std::size_t kMaxAnswer = 1000;

std::optional<int64_t> run_id_of(const std::string& s) {
  if (s.empty() || s.size() > 18 || !std::all_of(s.begin(), s.end(), ::isdigit))
    return std::nullopt;
  const auto id = std::stoll(s);
  if (id <= 0) return std::nullopt;
  return id;
}

// A text field of a request body: absent, or a string within `max` characters that can be
// stored and shown as it is (common::unsafe_text); `error` says what is wrong otherwise.
std::optional<std::string> text_field(const json& body, const char* key, std::size_t max,
                                      std::string& error) {
  const auto it = body.find(key);
  if (it == body.end() || it->is_null()) return std::nullopt;
  if (!it->is_string()) {
    error = std::string(key) + " must be a string";
    return std::nullopt;
  }
  std::string s = trim(it->get<std::string>());
  if (s.size() > max)
    error = fmt::format("{} must be at most {} characters", key, max);
  else if (const std::string why = common::unsafe_text(s); !why.empty())
    error = std::string(key) + " cannot be used: " + why;
  return s;
}

std::string unknown_key(const json& body, std::initializer_list<const char*> known) {
  for (const auto& [key, value] : body.items()) {
    if (std::none_of(known.begin(), known.end(), [&](const char* k) { return key == k; })) {
      std::string list;
      for (const char* k : known) list += std::string(list.empty() ? "" : ", ") + k;
      return "unknown key '" + key + "' (known: " + list + ")";
    }
  }
  return "";
}

}  // namespace

// --- routing ---

Outcome Router::handle(const Request& req, const std::shared_ptr<Session>& session) {
  if (auto refused = check_host(req, security_)) return {std::move(refused)};
  const auto parsed = boost::urls::parse_origin_form(req.target());
  if (!parsed) return {error_response(req, 400, "malformed request target")};
  const boost::urls::url_view url = *parsed;
  std::vector<std::string> segments;
  for (const auto& s : url.segments()) segments.emplace_back(s);
  if (!segments.empty() && segments.front() == "api") {
    if (auto refused = check_token(req, security_)) return {std::move(refused)};
    return api(req, segments, url, session);
  }
  // The page and its files: nothing else is served, so no path can reach outside them.
  if (req.method() != http::verb::get)
    return {error_response(req, 405, "only GET is served outside /api/")};
  return {asset(req, url.path())};
}

Response Router::asset(const Request& req, const std::string& path) {
  const Asset* a = find_asset(path);
  if (!a) return error_response(req, 404, "not found: " + path);
  auto res =
      make_response(req, http::status::ok, std::string(a->content_type), std::string(a->data));
  res.set(http::field::cache_control, "no-cache");
  // The page runs its own files only; the reports it opens keep their inline styles.
  res.set("Content-Security-Policy",
          "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
          "img-src 'self' data: blob:; connect-src 'self'; frame-ancestors 'none'; "
          "base-uri 'none'; form-action 'none'");
  return res;
}

Outcome Router::api(const Request& req, const std::vector<std::string>& seg,
                    const boost::urls::url_view& url, const std::shared_ptr<Session>& session) {
  const auto method = req.method();
  const bool get = method == http::verb::get;
  const bool post = method == http::verb::post;
  auto not_allowed = [&](const char* allow) {
    auto res = error_response(req, 405,
                              std::string(req.method_string()) + " is not allowed on " +
                                  std::string(url.path()) + " (allowed: " + allow + ")");
    res.set(http::field::allow, allow);
    return Outcome{std::move(res)};
  };
  // A mutating request must say it is JSON: a form of another site cannot send that without
  // the browser asking this station first (CORS), which it never allows.
  // Through the bench's own reader, as every file is: a duplicate key is refused (the last
  // would otherwise win unseen), and so is nesting past a few levels, which no request needs.
  std::string refused;
  auto body = [&]() -> std::optional<json> {
    if (req.body().empty()) return json::object();
    common::JsonLimits limits;
    limits.max_depth = 8;
    try {
      return json(common::parse_json(req.body(), "the body", limits));
    } catch (const common::JsonError& e) {
      refused = e.reason();
      return std::nullopt;
    }
  };
  auto mutating = [&](auto&& call) -> Outcome {
    if (!is_json(req))
      return {error_response(req, 415,
                             "a " + std::string(req.method_string()) +
                                 " request must be Content-Type: application/json")};
    const auto j = body();
    if (!j) return {error_response(req, 400, "the body is not acceptable JSON: " + refused)};
    if (!j->is_object()) return {error_response(req, 400, "the body must be a JSON object")};
    return call(*j);
  };

  const std::size_t n = seg.size();
  if (n == 2 && seg[1] == "status") {
    if (!get) return not_allowed("GET");
    return {status(req)};
  }
  if (n == 2 && seg[1] == "recipes") {
    if (!get) return not_allowed("GET");
    return recipes(req, session);
  }
  if (n == 2 && seg[1] == "events") {
    if (!get) return not_allowed("GET");
    return {std::nullopt, false, true};
  }
  if (n == 2 && seg[1] == "prompt") {
    if (!post) return not_allowed("POST");
    return mutating([&](const json& j) { return Outcome{prompt(req, j)}; });
  }
  if (n >= 2 && seg[1] == "quality") {
    if (!get) return not_allowed("GET");
    if (n == 2)
      return later(report_workers_, req, session, [this](const Request& r) {
        const auto store = app::open_another_reader(station_.options().db_path);
        return json_response(
            r, 200, quality_state(*store, station_.options().config.station, app::now_iso()));
      });
    if (n == 3 && seg[2] == "chart.svg") {
      std::string serial, param;
      for (const auto& p : url.params()) {
        if (p.key == "serial")
          serial = p.value;
        else if (p.key == "param")
          param = p.value;
        else
          return {error_response(
              req, 400,
              "unknown query parameter '" + std::string(p.key) + "' (known: serial, param)")};
      }
      const auto& names = report::chart_parameters();
      if (!param.empty() && std::find(names.begin(), names.end(), param) == names.end())
        return {error_response(req, 400, "no parameter '" + param + "' to chart")};
      return later(report_workers_, req, session, [this, serial, param](const Request& r) {
        const auto store = app::open_another_reader(station_.options().db_path);
        const auto svg =
            quality_chart_svg(*store, station_.options().config.station, serial, param);
        if (!svg) return error_response(r, 404, "serial " + serial + ": no run to chart");
        return make_response(r, http::status::ok, "image/svg+xml", *svg);
      });
    }
  }
  if (n >= 2 && seg[1] == "runs") {
    if (n == 2) {
      if (get) return {runs(req, url)};
      if (post) return mutating([&](const json& j) { return start_run(req, j, session); });
      return not_allowed("GET, POST");
    }
    const auto id = run_id_of(seg[2]);
    if (!id) return {error_response(req, 400, "'" + seg[2] + "' is not a run id")};
    if (n == 3) {
      if (!get) return not_allowed("GET");
      return {run(req, *id)};
    }
    if (n == 4 && seg[3] == "abort") {
      if (!post) return not_allowed("POST");
      return mutating([&](const json& j) { return Outcome{abort(req, *id, j)}; });
    }
    if (n == 4 && seg[3] == "approve") {
      if (!post) return not_allowed("POST");
      return mutating([&](const json&) { return approve(req, *id, session); });
    }
    if (n == 4 && seg[3].starts_with("report.")) {
      if (!get) return not_allowed("GET");
      return later(report_workers_, req, session,
                   [this, id = *id, format = seg[3].substr(7)](const Request& r) {
                     const auto store = app::open_another_reader(station_.options().db_path);
                     return report(r, id, format, *store);
                   });
    }
  }
  return {error_response(req, 404, "no such endpoint: " + std::string(url.path()))};
}

Outcome Router::approve(const Request& req, int64_t id, const std::shared_ptr<Session>& session) {
  const StationUser* user = user_of(req, security_);
  if (!user || user->role != "approver")
    return {error_response(
        req, 403,
        user ? user->name + " is an operator: only an approver may approve a certificate"
             : "only an approver may approve a certificate: the station's token file names "
               "each person with a role (TOKEN approver NAME)")};
  const std::string by = user->name;
  return later(report_workers_, req, session, [this, id, by](const Request& r) {
    try {
      const auto made = app::approve_in_database(station_.options().db_path, id, by,
                                                 station_.options().report_dir);
      return json_response(
          r, 200,
          json{{"run", id},
               {"certificate", made.number},
               {"status", made.status},
               {"approved_by", by},
               {"replaces", made.replaces ? json(*made.replaces) : json(nullptr)}});
    } catch (const common::NotFoundError& e) {
      return error_response(r, 404, e.what());
    } catch (const common::InputError& e) {
      return error_response(r, 400, e.what());
    }
  });
}

Outcome Router::later(WorkerPool& pool, const Request& req, const std::shared_ptr<Session>& session,
                      std::function<Response(const Request&)> work) {
  auto job = [req, session, work = std::move(work)] {
    Response res;
    try {
      res = work(req);
    } catch (const std::exception& e) {
      res = error_response(req, 500, e.what());
    }
    session->send_later(std::move(res));
  };
  if (!pool.post(std::move(job))) {
    auto res = error_response(req, 503, "the station is busy with such requests: try again");
    res.set(http::field::retry_after, "1");
    return {std::move(res)};
  }
  return {std::nullopt, true};
}

// --- handlers ---

Outcome Router::recipes(const Request& req, const std::shared_ptr<Session>& session) {
  return later(recipe_worker_, req, session, [this](const Request& r) {
    const auto list = station_.recipes();
    // The items are written out already; the answer is put together around them.
    std::string body =
        "{\"folder\":" +
        json(station_.options().recipes_dir).dump(-1, ' ', false, json::error_handler_t::replace) +
        ",\"recipes\":[";
    for (std::size_t i = 0; i < list.size(); ++i) body += (i ? "," : "") + list[i]->item;
    body += "],\"default\":" + station_.default_recipe(list).dump() + "}\n";
    return make_response(r, http::status::ok, "application/json; charset=utf-8", std::move(body));
  });
}

Response Router::status(const Request& req) {
  json j = station_.status();
  j["station"]["token"] = security_.token.has_value() || !security_.users.empty();
  j["station"]["clients"] = hub_.clients();
  return json_response(req, 200, j);
}

Response Router::runs(const Request& req, const boost::urls::url_view& url) {
  std::optional<std::string> serial, search;
  std::size_t limit = 50;
  for (const auto& p : url.params()) {
    if (p.key == "serial") {
      serial = p.value;
    } else if (p.key == "q") {
      search = p.value;
    } else if (p.key == "limit") {
      const std::string v = p.value;
      if (v.empty() || v.size() > 6 || !std::all_of(v.begin(), v.end(), ::isdigit) || v == "0")
        return error_response(req, 400, "limit must be a whole number from 1 to 999999");
      limit = static_cast<std::size_t>(std::stoul(v));
    } else {
      return error_response(
          req, 400,
          "unknown query parameter '" + std::string(p.key) + "' (known: serial, q, limit)");
    }
  }
  return json_response(req, 200, {{"runs", run_list(store_, serial, search, limit)}});
}

Outcome Router::start_run(const Request& req, const json& body,
                          const std::shared_ptr<Session>& session) {
  if (const auto e = unknown_key(body, {"recipe", "serial", "operator"}); !e.empty())
    return {error_response(req, 400, e)};
  const auto recipe = body.find("recipe");
  if (recipe == body.end() || !recipe->is_string() || recipe->get<std::string>().empty())
    return {error_response(req, 400, "recipe must be given: the name of a recipe file")};
  std::string error;
  RunCoordinator::StartRequest r;
  r.recipe = recipe->get<std::string>();
  r.serial = text_field(body, "serial", kMaxTextField, error);
  if (r.serial && r.serial->empty())
    error = "serial must not be empty (leave it out to use the sensor's)";
  r.operator_name = text_field(body, "operator", kMaxTextField, error).value_or("");
  if (!error.empty()) return {error_response(req, 400, error)};
  if (shutting_down) return {error_response(req, 503, "the station is shutting down")};

  auto keep_alive = req.keep_alive();
  auto version = req.version();
  auto now = station_.start_run(r, [session, keep_alive, version](Reply reply) {
    Request shape;
    shape.version(version);
    shape.keep_alive(keep_alive);
    auto res = json_response(shape, reply.status, reply.body);
    if (reply.status == 201 && reply.body.contains("id"))
      res.set(http::field::location,
              "/api/runs/" + std::to_string(reply.body["id"].get<int64_t>()));
    session->send_later(std::move(res));
  });
  if (now) return {json_response(req, now->status, now->body)};
  return {std::nullopt, true};
}

Response Router::run(const Request& req, int64_t id) {
  const auto detail = run_detail(store_, id);
  if (!detail) return error_response(req, 404, fmt::format("run {}: no such run", id));
  return json_response(req, 200, *detail);
}

Response Router::report(const Request& req, int64_t id, const std::string& format,
                        db::RunReader& store) {
  if (!report::find_format(format))
    return error_response(req, 404,
                          "no report format '" + format + "' (" + report::format_names() + ")");
  if (!store.run(id)) return error_response(req, 404, fmt::format("run {}: no such run", id));
  const auto r = render_report(store, id, format);
  if (!r)
    return error_response(req, 404,
                          fmt::format("run {} has no report: it has no fit (status {})", id,
                                      common::to_string(store.run(id)->status)));
  auto res = make_response(req, http::status::ok, r->content_type, r->body);
  // A report shows what operators typed: whatever it holds, it runs nothing.
  res.set("Content-Security-Policy",
          "default-src 'none'; style-src 'unsafe-inline'; img-src data:; frame-ancestors 'none'");
  if (format != "html")
    res.set(http::field::content_disposition, fmt::format("inline; filename=\"{}\"", r->file_name));
  return res;
}

Response Router::abort(const Request& req, int64_t id, const json& body) {
  if (const auto e = unknown_key(body, {"operator"}); !e.empty())
    return error_response(req, 400, e);
  std::string error;
  const std::string who = text_field(body, "operator", kMaxTextField, error).value_or("");
  if (!error.empty()) return error_response(req, 400, error);
  if (const auto reply = station_.abort_run(id, who))
    return json_response(req, reply->status, reply->body);
  const auto r = store_.run(id);
  if (!r) return error_response(req, 404, fmt::format("run {}: no such run", id));
  return error_response(req, 409,
                        r->status == common::RunStatus::running
                            ? fmt::format("run {} is run by another process, not this station", id)
                            : fmt::format("run {} is {}: only a running run can be aborted", id,
                                          common::to_string(r->status)));
}

Response Router::prompt(const Request& req, const json& body) {
  if (const auto e = unknown_key(body, {"answer", "operator"}); !e.empty())
    return error_response(req, 400, e);
  const auto answer = body.find("answer");
  if (answer == body.end() || !answer->is_string())
    return error_response(req, 400, "answer must be given, as a string");
  std::string error;
  const std::string text = text_field(body, "answer", kMaxAnswer, error).value_or("");
  const std::string who = text_field(body, "operator", kMaxTextField, error).value_or("");
  if (!error.empty()) return error_response(req, 400, error);
  const Reply reply = station_.answer_prompt(text, who);
  return json_response(req, reply.status, reply.body);
}

}  // namespace hb::server
