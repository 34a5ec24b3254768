#include <fmt/format.h>

#include <stdexcept>

#include "hb/common/version.hpp"
#include "hb/report/coil_system.hpp"
#include "pdf_document.hpp"

namespace hb::report {

namespace {

using common::Json;

const char* const kAxes[3] = {"x", "y", "z"};

std::string fixed(double v, int digits) { return fmt::format("{:.{}f}", v, digits); }

std::string coil_lab_text(const analysis::StationProfile& st) {
  std::string lab = st.lab.name.empty() ? "Laboratory: not configured (station.lab)" : st.lab.name;
  if (!st.lab.address.empty()) lab += "\n" + st.lab.address;
  if (!st.lab.accreditation_id.empty()) lab += "\nAccreditation " + st.lab.accreditation_id;
  return lab;
}

std::string coil_reference_text(const CoilSystemCertificate& c) {
  std::string s = c.run.mag_model + " " + c.run.mag_serial;
  if (c.station.reference_magnetometer)
    s += fmt::format(", certificate {} (U = {} nT per axis, k = 2, due {})",
                     c.station.reference_magnetometer->certificate,
                     c.station.reference_magnetometer->U_nT, c.station.reference_magnetometer->due);
  return s;
}

// K (or its U) as rows "field axis i: K_ix, K_iy, K_iz".
std::vector<std::vector<std::string>> coil_matrix_rows(const Json& k, const Json& u) {
  std::vector<std::vector<std::string>> rows{
      {"field axis", "supply x (nT/A)", "supply y (nT/A)", "supply z (nT/A)"}};
  for (std::size_t i = 0; i < 3; ++i) {
    std::vector<std::string> row{kAxes[i]};
    for (std::size_t j = 0; j < 3; ++j)
      row.push_back(fixed(k[i][j].get<double>(), 2) + " ± " + fixed(u[i][j].get<double>(), 2));
    rows.push_back(row);
  }
  return rows;
}

}  // namespace

CoilSystemCertificate coil_system_certificate(const db::RunRecord& run,
                                              const db::CoilCalibrationRecord& calibration) {
  CoilSystemCertificate c;
  c.run = run;
  c.calibration = calibration;
  c.document = Json::parse(calibration.document_json);
  const Json config = Json::parse(run.config_json);
  if (config.contains("station"))
    c.station = analysis::station_from_json(
        common::JsonReader(config["station"], "run " + std::to_string(run.id) + "'s station"));
  const auto uri = [&](const char* key) {
    return config.contains(key) && config[key].is_string() ? config[key].get<std::string>() : "";
  };
  c.simulated = uri("coil") == "sim-supplies" || uri("reference_magnetometer") == "sim" ||
                run.mag_model.starts_with("HB-Sim");
  return c;
}

std::string render_coil_system_json(const CoilSystemCertificate& c) {
  Json doc = c.document;
  doc["number"] = c.calibration.number;
  const Json out = {{"report", "coil-system"},
                    {"simulated", c.simulated},
                    {"run",
                     {{"id", c.run.id},
                      {"uuid", c.run.uuid},
                      {"recipe", c.run.recipe_name},
                      {"station", c.calibration.station_id},
                      {"started", c.run.started_at},
                      {"ended", c.run.ended_at.value_or("")},
                      {"operator", c.run.operator_name},
                      {"software_version", c.run.software_version}}},
                    {"coil_system", doc},
                    {"calibrated_at", c.calibration.calibrated_at},
                    {"due", c.calibration.due},
                    {"cage", {{"model", c.run.coil_model}, {"serial", c.run.coil_serial}}},
                    {"reference",
                     {{"model", c.run.mag_model},
                      {"serial", c.run.mag_serial},
                      {"certificate", c.calibration.reference_certificate}}}};
  return out.dump(2) + "\n";
}

std::string render_coil_system_md(const CoilSystemCertificate& c) {
  const Json& d = c.document;
  std::string s = fmt::format("# {}Coil-system calibration {}\n\n", c.simulated ? "SIMULATED " : "",
                              c.calibration.number);
  s += fmt::format(
      "- Coil system: {} {}\n- Reference: {}\n- Calibrated: {}, due {}\n- Run {} ({})\n\n",
      c.run.coil_model, c.run.coil_serial, coil_reference_text(c), c.calibration.calibrated_at,
      c.calibration.due, c.run.id, c.run.uuid);
  s += "## K (nT/A) ± U (k = 2)\n\n| field axis | supply x | supply y | supply z "
       "|\n|---|---|---|---|\n";
  const auto rows =
      coil_matrix_rows(d["matrix_nT_per_A"], d["expanded_uncertainties"]["matrix_nT_per_A"]);
  for (std::size_t r = 1; r < rows.size(); ++r)
    s += "| " + rows[r][0] + " | " + rows[r][1] + " | " + rows[r][2] + " | " + rows[r][3] + " |\n";
  s += "\n## Ambient field at the centre (nT) ± U (k = 2)\n\n";
  for (std::size_t i = 0; i < 3; ++i)
    s += fmt::format("- {}: {} ± {}\n", kAxes[i], fixed(d["ambient_nT"][i].get<double>(), 2),
                     fixed(d["expanded_uncertainties"]["ambient_nT"][i].get<double>(), 2));
  return s;
}

std::string render_coil_system_pdf(const CoilSystemCertificate& c) {
  const Json& d = c.document;
  const Json& U = d["expanded_uncertainties"];
  PdfDocument p;
  p.lab = coil_lab_text(c.station);
  p.kind = "Coil-system calibration";
  p.number = "No. " + c.calibration.number;
  p.banner = "CALIBRATED";
  p.simulated = c.simulated;
  p.facts = {{"Item", "Three-axis coil system driven by " + c.run.coil_model + ", supplies " +
                          c.run.coil_serial},
             {"Station", c.calibration.station_id},
             {"Reference standard", coil_reference_text(c)},
             {"Method",
              fmt::format("recipe '{}': each supply swept through both signs, the others at 0 A, "
                          "{} levels in all; B = K·I + B_ambient fitted by least squares, row by "
                          "row, to the reference's readings and the supplies' readback "
                          "(MEAS:CURR?)",
                          c.run.recipe_name, d["points"].get<int>())},
             {"Date of calibration", c.calibration.calibrated_at},
             {"Due", c.calibration.due},
             {"Run", fmt::format("{} ({})", c.run.id, c.run.uuid)},
             {"Software", c.run.software_version}};
  p.sections.push_back(
      {"Coil matrix K",
       "Column j is the field one ampere in supply j makes at the centre, cross-coupling "
       "included. Each value with its expanded uncertainty U (k = 2).",
       {0.16, 0.28, 0.28, 0.28},
       coil_matrix_rows(d["matrix_nT_per_A"], U["matrix_nT_per_A"]),
       ""});
  PdfSection ambient{"Ambient field at the centre, all supplies at 0 A",
                     "",
                     {0.16, 0.28, 0.28, 0.28},
                     {{"", "x (nT)", "y (nT)", "z (nT)"}, {"B_ambient"}, {"U (k = 2)"}},
                     ""};
  for (std::size_t i = 0; i < 3; ++i) {
    ambient.rows[1].push_back(fixed(d["ambient_nT"][i].get<double>(), 2));
    ambient.rows[2].push_back(fixed(U["ambient_nT"][i].get<double>(), 2));
  }
  p.sections.push_back(ambient);
  PdfSection budget{
      "Uncertainty budget",
      "Standard uncertainties (k = 1) of the diagonal of K and of B_ambient, by term.",
      {0.34, 0.06, 0.10, 0.10, 0.10, 0.10, 0.10, 0.10},
      {{"term", "type", "K_xx", "K_yy", "K_zz", "B_x", "B_y", "B_z"}},
      "K in nT/A, B in nT. Type A from the sweep's own scatter; type B from the "
      "reference's certificate and the supplies' stated readback accuracy."};
  for (const auto& t : d["budget"]) {
    std::vector<std::string> row{t["term"].get<std::string>(), t["type"].get<std::string>()};
    for (std::size_t i = 0; i < 3; ++i)
      row.push_back(fixed(t["matrix_nT_per_A"][i][i].get<double>(), 3));
    for (std::size_t i = 0; i < 3; ++i) row.push_back(fixed(t["ambient_nT"][i].get<double>(), 3));
    budget.rows.push_back(row);
  }
  {
    std::vector<std::string> row{"expanded (k = 2)", ""};
    for (std::size_t i = 0; i < 3; ++i)
      row.push_back(fixed(U["matrix_nT_per_A"][i][i].get<double>(), 3));
    for (std::size_t i = 0; i < 3; ++i) row.push_back(fixed(U["ambient_nT"][i].get<double>(), 3));
    budget.rows.push_back(row);
  }
  p.sections.push_back(budget);
  const Json& lin = d["linearity"];
  PdfSection linearity{"Linearity",
                       "",
                       {0.34, 0.22, 0.22, 0.22},
                       {{"", "x", "y", "z"}},
                       "Full scale: the field each axis's own coil makes at the sweep's largest "
                       "current."};
  const std::pair<const char*, std::pair<const char*, int>> lin_rows[] = {
      {"largest residual (nT)", {"max_residual_nT", 3}},
      {"rms residual (nT)", {"rms_residual_nT", 3}},
      {"full scale (nT)", {"full_scale_nT", 0}},
      {"largest residual (ppm of full scale)", {"residual_ppm_of_full_scale", 2}}};
  for (const auto& [label, key] : lin_rows) {
    std::vector<std::string> row{label};
    for (std::size_t i = 0; i < 3; ++i)
      row.push_back(fixed(lin[key.first][i].get<double>(), key.second));
    linearity.rows.push_back(row);
  }
  p.sections.push_back(linearity);
  const Json& o = d["orthogonality"];
  PdfSection angles{"Orthogonality of the coils",
                    "",
                    {0.34, 0.22, 0.22, 0.22},
                    {{"", "y, z", "z, x", "x, y"}, {"90° − angle (°)"}, {"U, k = 2 (°)"}},
                    "The angle between the field directions of two coils (columns of K). K "
                    "compensates it when a field is set; it is stated to follow the coils over "
                    "time."};
  for (std::size_t p2 = 0; p2 < 3; ++p2) {
    angles.rows[1].push_back(fixed(o["non_orthogonality_deg"][p2].get<double>(), 4));
    angles.rows[2].push_back(fixed(o["expanded_uncertainty_deg"][p2].get<double>(), 4));
  }
  p.sections.push_back(angles);
  const Json& t = d["dut_terms"];
  p.sections.push_back(
      {"What a calibration on this coil system takes from it",
       "",
       {0.5, 0.5},
       {{"term of a sensor's budget (k = 1)", "value"},
        {"coil constant (relative)", fmt::format("{:.3g}", t["coil_constant_rel"].get<double>())},
        {"orthogonality of the field axes (°)",
         fmt::format("{:.3g}", t["orthogonality_deg"].get<double>())},
        {"residual field at a zero setpoint (nT)",
         fmt::format("{:.3g}", t["residual_field_nT"].get<double>())}},
       "A bench whose station names this calibration (station.coil_calibration) sets its fields "
       "through K and B_ambient and takes these terms in place of typed ones."});
  p.performed_by = c.run.operator_name.empty() ? " " : c.run.operator_name;
  p.title = (c.simulated ? "SIMULATED " : "") + std::string("Coil-system calibration ") +
            c.calibration.number;
  p.creator = "helmholtz-bench " + c.run.software_version;
  p.author = c.station.lab.name;
  p.footer = "Coil-system calibration " + c.calibration.number;
  return render_pdf_document(p);
}

}  // namespace hb::report
