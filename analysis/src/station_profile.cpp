#include "hb/analysis/station_profile.hpp"

#include <chrono>

#include "hb/common/dates.hpp"

namespace hb::analysis {

using common::Bound;
using common::JsonReader;

double reference_age_years(const StationProfile& station, const std::string& date_iso) {
  const auto from = common::iso_day(station.reference.calibrated);
  const auto to = common::iso_day(date_iso);
  if (!from || !to || *to < *from) return 0.0;
  return static_cast<double>((*to - *from).count()) / 365.25;
}

StationProfile station_from_json(const JsonReader& j) {
  j.object({"id", "name", "lab", "reference", "reference_magnetometer", "uncertainty",
            "recalibration_interval_days", "sync_to", "default_recipe", "coil_calibration",
            "approval", "check_standards", "check_interval_days", "recalibration_from_history",
            "gate_rules", "control_limits"});
  StationProfile s;
  if (const auto v = j.get("id")) s.id = v->string(true);
  if (const auto v = j.get("name")) s.name = v->string();
  if (const auto lab = j.get("lab")) {
    lab->object({"name", "address", "accreditation_id"});
    if (const auto v = lab->get("name")) s.lab.name = v->string();
    if (const auto v = lab->get("address")) s.lab.address = v->string();
    if (const auto v = lab->get("accreditation_id")) s.lab.accreditation_id = v->string();
  }
  if (const auto ref = j.get("reference")) {
    ref->object({"description", "certificate", "calibrated", "due"});
    if (const auto v = ref->get("description")) s.reference.description = v->string();
    if (const auto v = ref->get("certificate")) s.reference.certificate = v->string();
    if (const auto v = ref->get("calibrated")) s.reference.calibrated = v->string();
    if (const auto v = ref->get("due")) s.reference.due = v->string();
  }
  if (const auto ref = j.get("reference_magnetometer")) {
    ref->object({"certificate", "U_nT", "due"});
    StationProfile::ReferenceMagnetometer m;
    m.certificate = ref->at("certificate").string(true);
    m.U_nT = ref->at("U_nT").number(Bound::positive);
    m.due = ref->at("due").string(true);
    s.reference_magnetometer = m;
  }
  if (const auto u = j.get("uncertainty")) {
    u->object({"coil_constant_rel", "orthogonality_deg", "residual_field_nT",
               "reference_magnetometer_nT", "sensor_repeatability_nT", "mounting_alignment_deg",
               "homogeneity_rel", "coil_drift_rel_per_year", "temperature_coefficient"});
    auto& t = s.uncertainty;
    // Bounds a bench's standard uncertainty cannot pass: a coil constant known to no better
    // than 100 %, axes uncertain by a right angle, a field term beyond what the sensor reads
    // at most (the sensor catalog's full scale). A figure beyond them is a typo, and would
    // give a budget of no meaning.
    auto term = [](const JsonReader& v, double max, const std::string& why) {
      const double x = v.number(Bound::non_negative);
      if (x >= max) v.fail(why);
      return x;
    };
    const double full_scale_nT = instruments::kHmr2300.full_scale_nT();
    const std::string field =
        fmt::format("must be below {:.0f} nT, the sensor's full scale", full_scale_nT);
    if (const auto v = u->get("coil_constant_rel"))
      t.coil_constant_rel = term(*v, 1.0, "must be below 1 (100 %)");
    if (const auto v = u->get("orthogonality_deg"))
      t.orthogonality_deg = term(*v, 90.0, "must be below 90 degrees");
    if (const auto v = u->get("residual_field_nT"))
      t.residual_field_nT = term(*v, full_scale_nT, field);
    if (const auto v = u->get("reference_magnetometer_nT"))
      t.reference_magnetometer_nT = term(*v, full_scale_nT, field);
    if (const auto v = u->get("sensor_repeatability_nT"))
      t.sensor_repeatability_nT = term(*v, full_scale_nT, field);
    if (const auto v = u->get("mounting_alignment_deg"))
      t.mounting_alignment_deg = term(*v, 90.0, "must be below 90 degrees");
    if (const auto v = u->get("homogeneity_rel"))
      t.homogeneity_rel = term(*v, 1.0, "must be below 1 (100 %)");
    if (const auto v = u->get("coil_drift_rel_per_year")) {
      t.coil_drift_rel_per_year = term(*v, 1.0, "must be below 1 (100 %) a year");
      if (t.coil_drift_rel_per_year > 0.0 && s.reference.calibrated.empty())
        v->fail(
            "a drift per year needs the date it runs from: give station.reference.calibrated "
            "(YYYY-MM-DD)");
    }
    if (const auto tc = u->get("temperature_coefficient")) {
      tc->object({"scale_ppm_per_C", "offset_nT_per_C", "range_C"});
      if (const auto v = tc->get("scale_ppm_per_C"))
        t.temperature_scale_ppm_per_C = v->number(Bound::non_negative);
      if (const auto v = tc->get("offset_nT_per_C"))
        t.temperature_offset_nT_per_C = term(*v, full_scale_nT, field);
      if (const auto v = tc->get("range_C")) t.temperature_range_C = v->number(Bound::non_negative);
    }
  }
  if (const auto v = j.get("recalibration_interval_days"))
    s.recalibration_interval_days = static_cast<int>(v->integer(1, 100000));
  if (const auto v = j.get("sync_to")) s.sync_to = v->string(true);
  if (const auto v = j.get("default_recipe")) s.default_recipe = v->string(true);
  if (const auto v = j.get("coil_calibration")) s.coil_calibration = v->string(true);
  if (const auto v = j.get("approval"))
    s.approval_required = v->choice({"required", "none"}) == "required";
  if (const auto v = j.get("check_standards")) {
    const std::size_t n = v->array(false);
    for (std::size_t i = 0; i < n; ++i) s.check_standards.push_back((*v)[i].string(true));
  }
  if (const auto v = j.get("check_interval_days"))
    s.check_interval_days = static_cast<int>(v->integer(1, 100000));
  if (const auto v = j.get("gate_rules")) {
    const std::size_t n = v->array(true);
    s.gate_rules.clear();
    for (std::size_t i = 0; i < n; ++i)
      s.gate_rules.push_back((*v)[i].choice({"1", "2", "3", "4", "trend", "ewma", "mr"}));
  }
  if (const auto v = j.get("recalibration_from_history"))
    s.recalibration_from_history = v->boolean();
  if (const auto v = j.get("control_limits")) {
    if (!v->is_object()) v->fail("must be an object of serials");
    for (const auto& [serial, per_json] : v->json().items()) {
      const auto per = v->at(serial);
      if (!per.is_object()) per.fail("must be an object of parameters");
      for (const auto& [name, limit_json] : per_json.items()) {
        const auto l = per.at(name);
        l.object({"center", "sigma"});
        s.control_limits[serial][name] = {l.at("center").number(),
                                          l.at("sigma").number(Bound::positive)};
      }
    }
  }
  return s;
}

common::Json to_json(const StationProfile& s) {
  common::Json u = {{"coil_constant_rel", s.uncertainty.coil_constant_rel},
                    {"orthogonality_deg", s.uncertainty.orthogonality_deg},
                    {"residual_field_nT", s.uncertainty.residual_field_nT},
                    {"reference_magnetometer_nT", s.uncertainty.reference_magnetometer_nT}};
  if (s.uncertainty.sensor_repeatability_nT)
    u["sensor_repeatability_nT"] = *s.uncertainty.sensor_repeatability_nT;
  // The terms added later are written only where given, so a station file of before reads back
  // the same.
  const auto& t = s.uncertainty;
  if (t.mounting_alignment_deg > 0.0) u["mounting_alignment_deg"] = t.mounting_alignment_deg;
  if (t.homogeneity_rel > 0.0) u["homogeneity_rel"] = t.homogeneity_rel;
  if (t.coil_drift_rel_per_year > 0.0) u["coil_drift_rel_per_year"] = t.coil_drift_rel_per_year;
  if (t.temperature_scale_ppm_per_C > 0.0 || t.temperature_offset_nT_per_C > 0.0 ||
      t.temperature_range_C > 0.0)
    u["temperature_coefficient"] = {{"scale_ppm_per_C", t.temperature_scale_ppm_per_C},
                                    {"offset_nT_per_C", t.temperature_offset_nT_per_C},
                                    {"range_C", t.temperature_range_C}};
  common::Json j = {{"id", s.id},
                    {"name", s.name},
                    {"lab",
                     {{"name", s.lab.name},
                      {"address", s.lab.address},
                      {"accreditation_id", s.lab.accreditation_id}}},
                    {"reference",
                     {{"description", s.reference.description},
                      {"certificate", s.reference.certificate},
                      {"calibrated", s.reference.calibrated},
                      {"due", s.reference.due}}},
                    {"uncertainty", u}};
  if (s.reference_magnetometer)
    j["reference_magnetometer"] = {{"certificate", s.reference_magnetometer->certificate},
                                   {"U_nT", s.reference_magnetometer->U_nT},
                                   {"due", s.reference_magnetometer->due}};
  if (s.recalibration_interval_days)
    j["recalibration_interval_days"] = *s.recalibration_interval_days;
  if (j["id"] == "") j.erase("id");
  if (s.sync_to) j["sync_to"] = *s.sync_to;
  if (s.default_recipe) j["default_recipe"] = *s.default_recipe;
  if (s.coil_calibration) j["coil_calibration"] = *s.coil_calibration;
  if (s.approval_required) j["approval"] = "required";
  if (!s.check_standards.empty()) j["check_standards"] = s.check_standards;
  if (s.check_interval_days) j["check_interval_days"] = *s.check_interval_days;
  if (s.gate_rules != std::vector<std::string>{"1"}) j["gate_rules"] = s.gate_rules;
  if (s.recalibration_from_history) j["recalibration_from_history"] = true;
  for (const auto& [serial, per] : s.control_limits)
    for (const auto& [name, l] : per)
      j["control_limits"][serial][name] = {{"center", l.center}, {"sigma", l.sigma}};
  return j;
}

}  // namespace hb::analysis
