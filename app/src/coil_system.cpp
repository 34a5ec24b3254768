#include "hb/app/coil_system.hpp"

#include "hb/app/instrument_factory.hpp"
#include "hb/app/instrument_lease.hpp"
#include "hb/cage/coil_system_fit.hpp"
#include "hb/common/errors.hpp"

namespace hb::app {

namespace {

common::Json matrix(const cage::Mat3& m) {
  common::Json out = common::Json::array();
  for (const auto& row : m) out.push_back({row[0], row[1], row[2]});
  return out;
}

common::Json vector(const cage::Vec3& v) { return {v[0], v[1], v[2]}; }

}  // namespace

common::Json calibrate_coil_system(const Configuration& config, const std::string& db_path,
                                   const CoilSweepOptions& options) {
  if (config.reference_magnetometer == "none")
    throw common::InputError(
        "calibrate-coils: the configuration names no reference_magnetometer to measure with");
  if (options.levels < 21)
    throw common::InputError("--levels: at least 21 per axis, got " +
                             std::to_string(options.levels));
  if (options.samples < 1) throw common::InputError("--samples: at least 1");
  if (!(options.settle_s >= 0.0)) throw common::InputError("--settle: must be >= 0 s");
  // The sweep sets currents, not fields: a cage not calibrated yet is driven with a placeholder
  // the sweep never uses.
  Configuration c = config;
  if (!c.cage.contains("coil_matrix_nT_per_A")) {
    c.cage["coil_matrix_nT_per_A"] = {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
    c.cage["ambient_nT"] = {0.0, 0.0, 0.0};
  }
  const auto lease = InstrumentLease::take(db_path, "calibrating the coil system");
  InstrumentSet b = make_instruments(c);
  auto* cage = dynamic_cast<cage::SupplyCage*>(b.coil.get());
  if (cage == nullptr || !b.reference)
    throw common::InputError(
        "calibrate-coils: the coil must be a supply cage (sim-supplies or "
        "scpi-supplies://…) with a reference magnetometer");
  cage::CoilSystemSweep sweep;
  sweep.max_current_A = options.max_current_A;
  sweep.levels = options.levels;
  sweep.settle_s = options.settle_s;
  sweep.samples = options.samples;
  if (!(options.max_current_A > 0.0) || options.max_current_A > cage->limits().current_limit_A)
    throw common::InputError("--max-current: must be > 0 A and within the cage's limit " +
                             std::to_string(cage->limits().current_limit_A) + " A");
  const auto reference = b.reference->identify();
  const auto fit =
      cage::fit_coil_system(cage::sweep_coil_system(*cage, *b.reference, *b.clock, sweep));
  common::Json out;
  out["cage"] = {{"coil_matrix_nT_per_A", matrix(fit.calibration.coil_matrix_nT_per_A)},
                 {"ambient_nT", vector(fit.calibration.ambient_nT)}};
  out["sigma"] = {{"coil_matrix_nT_per_A", matrix(fit.coil_matrix_sigma_nT_per_A)},
                  {"ambient_nT", vector(fit.ambient_sigma_nT)}};
  out["rms_residual_nT"] = vector(fit.rms_residual_nT);
  out["points"] = fit.points;
  out["reference"] = {{"model", reference.model}, {"serial", reference.serial}};
  return out;
}

}  // namespace hb::app
