#include "hb/analysis/station_profile.hpp"

namespace hb::analysis {

using common::Bound;
using common::JsonReader;

StationProfile station_from_json(const JsonReader& j) {
  j.object({"id", "name", "lab", "reference", "reference_magnetometer", "uncertainty",
            "recalibration_interval_days", "sync_to", "default_recipe"});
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
               "reference_magnetometer_nT", "sensor_repeatability_nT"});
    auto& t = s.uncertainty;
    if (const auto v = u->get("coil_constant_rel"))
      t.coil_constant_rel = v->number(Bound::non_negative);
    if (const auto v = u->get("orthogonality_deg"))
      t.orthogonality_deg = v->number(Bound::non_negative);
    if (const auto v = u->get("residual_field_nT"))
      t.residual_field_nT = v->number(Bound::non_negative);
    if (const auto v = u->get("reference_magnetometer_nT"))
      t.reference_magnetometer_nT = v->number(Bound::non_negative);
    if (const auto v = u->get("sensor_repeatability_nT"))
      t.sensor_repeatability_nT = v->number(Bound::non_negative);
  }
  if (const auto v = j.get("recalibration_interval_days"))
    s.recalibration_interval_days = static_cast<int>(v->integer(1, 100000));
  if (const auto v = j.get("sync_to")) s.sync_to = v->string(true);
  if (const auto v = j.get("default_recipe")) s.default_recipe = v->string(true);
  return s;
}

common::Json to_json(const StationProfile& s) {
  common::Json u = {{"coil_constant_rel", s.uncertainty.coil_constant_rel},
                    {"orthogonality_deg", s.uncertainty.orthogonality_deg},
                    {"residual_field_nT", s.uncertainty.residual_field_nT},
                    {"reference_magnetometer_nT", s.uncertainty.reference_magnetometer_nT}};
  if (s.uncertainty.sensor_repeatability_nT)
    u["sensor_repeatability_nT"] = *s.uncertainty.sensor_repeatability_nT;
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
  return j;
}

}  // namespace hb::analysis
