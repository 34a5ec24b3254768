#include "hb/report/export.hpp"

#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "hb/analysis/analyse.hpp"
#include "hb/analysis/document_json.hpp"
#include "hb/common/csv.hpp"
#include "hb/common/errors.hpp"
#include "hb/report/report.hpp"

namespace hb::report {

namespace {

using nlohmann::json;

// A table built once and written as CSV or JSON, so both formats carry the same columns.
struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<json>> rows;

  std::string render(ExportFormat format) const {
    if (format == ExportFormat::json) {
      // Ordered: the JSON's keys come in the CSV's column order.
      nlohmann::ordered_json out = nlohmann::ordered_json::array();
      for (const auto& row : rows) {
        nlohmann::ordered_json o = nlohmann::ordered_json::object();
        for (std::size_t k = 0; k < columns.size(); ++k) o[columns[k]] = row[k];
        out.push_back(o);
      }
      return out.dump(2) + "\n";
    }
    std::string out = common::csv_record(columns);
    std::vector<std::string> fields;
    for (const auto& row : rows) {
      fields.clear();
      for (const auto& v : row) fields.push_back(text(v));
      out += common::csv_record(fields);
    }
    return out;
  }

  // Numbers in full precision, absent values as empty fields.
  static std::string text(const json& v) {
    if (v.is_null()) return "";
    if (v.is_string()) return v.get<std::string>();
    if (v.is_boolean()) return v.get<bool>() ? "1" : "0";
    if (v.is_number_float()) {
      const double d = v.get<double>();
      return std::isfinite(d) ? fmt::format("{}", d) : "";
    }
    return v.dump();
  }
};

json number(double v) { return std::isfinite(v) ? json(v) : json(); }
template <class T>
json opt(const std::optional<T>& v) {
  return v ? json(*v) : json();
}
void push3(std::vector<json>& row, const std::optional<db::Vec3>& v) {
  for (int k = 0; k < 3; ++k) row.push_back(v ? number((*v)[static_cast<std::size_t>(k)]) : json());
}
void add3(std::vector<std::string>& columns, const std::string& name) {
  for (const char* a : {"x", "y", "z"}) columns.push_back(name + "_" + a + "_nT");
}

Table samples(db::RunReader& store, int64_t run_id) {
  Table t;
  t.columns = {"step", "seq", "t_s"};
  add3(t.columns, "field");
  t.columns.insert(t.columns.end(), {"raw_x", "raw_y", "raw_z", "valid"});
  // "field_x_nT" reads as the reading's x, the name a spreadsheet user looks for.
  for (auto& c : t.columns)
    if (c.rfind("field_", 0) == 0) c = c.substr(6);
  for (const auto& step : store.steps(run_id))
    for (const auto& s : store.samples(run_id, step.idx)) {
      std::vector<json> row{step.idx, s.seq, s.t_s};
      push3(row, s.field_nT);
      row.insert(row.end(), {s.raw[0], s.raw[1], s.raw[2], s.valid});
      t.rows.push_back(std::move(row));
    }
  return t;
}

Table steps(db::RunReader& store, int64_t run_id) {
  Table t;
  t.columns = {"step", "kind", "role", "label", "status"};
  add3(t.columns, "applied");
  t.columns.insert(t.columns.end(), {"settle_s", "samples_planned", "tolerance_nT", "session",
                                     "limit_per_axis_nT", "n_valid", "n_invalid"});
  add3(t.columns, "mean");
  add3(t.columns, "sd");
  add3(t.columns, "sem");
  add3(t.columns, "readback_start");
  add3(t.columns, "readback_end");
  t.columns.insert(t.columns.end(), {"started_at", "ended_at"});
  std::map<int, calib::StepStats> stats;
  for (const auto& d : analysis::recorded_dwells(store, run_id))
    stats[d.step.idx] = d.observation.stats;
  for (const auto& s : store.steps(run_id)) {
    std::vector<json> row{s.idx, s.kind, s.role, s.label, s.status};
    push3(row, s.field_nT);
    row.insert(row.end(), {s.settle_s, s.samples_planned, s.tolerance_nT, opt(s.session),
                           opt(s.limit_per_axis_nT), s.n_valid, s.n_invalid});
    const auto it = stats.find(s.idx);
    auto stat = [&](auto get) -> std::optional<db::Vec3> {
      if (it == stats.end()) return std::nullopt;
      return calib::to_array3(get(it->second));
    };
    push3(row, stat([](const calib::StepStats& st) { return st.mean_nT; }));
    push3(row, stat([](const calib::StepStats& st) { return st.sd_nT; }));
    push3(row, stat([](const calib::StepStats& st) { return st.sem_nT; }));
    push3(row, s.readback_start_nT);
    push3(row, s.readback_end_nT);
    row.insert(row.end(), {opt(s.started_at), opt(s.ended_at)});
    t.rows.push_back(std::move(row));
  }
  return t;
}

Table validation(db::RunReader& store, int64_t run_id) {
  Table t;
  t.columns = {"model", "vector"};
  for (const char* n : {"applied", "measured", "corrected", "error", "U"}) add3(t.columns, n);
  t.columns.insert(t.columns.end(),
                   {"error_modulus_nT", "limit_per_axis_nT", "decision", "passed"});
  std::set<std::string> seen;
  for (const auto& f : store.fits(run_id)) {
    if (!seen.insert(f.model).second) continue;
    const auto v = store.latest_validation(run_id, f.model);
    if (!v) continue;
    const auto rows = analysis::stored::validation_rows_from_json(
        json::parse(v->vectors_json), fmt::format("run {}'s validation", run_id));
    int k = 0;
    for (const auto& x : rows) {
      std::vector<json> row{f.model, ++k};
      for (const Vec3* vec : {&x.true_nT, &x.measured_nT, &x.corrected_nT, &x.error_nT})
        push3(row, calib::to_array3(*vec));
      push3(row, x.U_nT ? std::optional<db::Vec3>(calib::to_array3(*x.U_nT)) : std::nullopt);
      row.insert(row.end(),
                 {x.error_modulus_nT, x.limit_per_axis_nT,
                  x.decision ? json(analysis::to_string(*x.decision)) : json(), x.passed});
      t.rows.push_back(std::move(row));
    }
  }
  return t;
}

Table fits(db::RunReader& store, int64_t run_id) {
  Table t;
  t.columns = {"fit", "model", "created_at", "software_version", "cond_A"};
  add3(t.columns, "B0");
  add3(t.columns, "b");
  for (const char* i : {"x", "y", "z"})
    for (const char* j : {"x", "y", "z"}) t.columns.push_back(std::string("A_") + i + j);
  add3(t.columns, "u_B0");
  add3(t.columns, "u_b");
  for (const char* i : {"x", "y", "z"})
    for (const char* j : {"x", "y", "z"}) t.columns.push_back(std::string("u_A_") + i + j);
  for (const auto& f : store.fits(run_id)) {
    const auto p = analysis::FitSummary::from_json(json::parse(f.parameters_json),
                                                   fmt::format("run {}'s fit {}", run_id, f.id));
    std::vector<json> row{f.id, f.model, f.created_at, f.software_version, opt(f.cond_A)};
    auto vec = [&](const Vec3& v) { push3(row, calib::to_array3(v)); };
    auto mat = [&](const Mat3& m) {
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) row.push_back(number(m(i, j)));
    };
    vec(p.B0_nT);
    vec(p.b_nT);
    mat(p.A);
    vec(p.B0_sigma_nT);
    vec(p.b_sigma_nT);
    mat(p.A_sigma);
    t.rows.push_back(std::move(row));
  }
  return t;
}

}  // namespace

std::string export_run(db::RunReader& store, int64_t run_id, ExportWhat what, ExportFormat format) {
  if (!store.run(run_id)) throw common::NotFoundError(fmt::format("run {}: no such run", run_id));
  switch (what) {
    case ExportWhat::samples:
      return samples(store, run_id).render(format);
    case ExportWhat::steps:
      return steps(store, run_id).render(format);
    case ExportWhat::validation:
      return validation(store, run_id).render(format);
    case ExportWhat::fits:
      return fits(store, run_id).render(format);
  }
  return "";
}

}  // namespace hb::report
