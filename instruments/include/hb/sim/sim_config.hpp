#pragma once
// The "sim" object of the bench configuration file (docs/simulation.md):
// {"seed": N, "sensor": {serial, B0_nT[3], b_ij_nT[3][3] | b_nT[3], A[3][3], noise_nT,
//  session_sigma_nT, quantize, tempco: {offset_nT_per_C[3], scale_ppm_per_C[3], T_ref_C}},
//  "chamber": {serial, tau_s, dut_tau_s, ambient_C, noise_C, min_C, max_C, ramp_C_per_min}, "coil":
//  {tau_s, noise_nT}, "cage": {coil_matrix_nT_per_A[3][3], ambient_nT[3], tau_s, resistance_ohm,
//  current_noise_A}, "reference": {serial, noise_nT}, "faults": [{"fault": NAME, "at_request": N |
//  "at_s": T, "count", "for_s", "bits", "delay_ms", "code", "bytes"}]}
// (faults.hpp says what each fault does and which keys it takes). Missing keys keep the
// defaults.
#include <string>

#include "hb/common/json_reader.hpp"
#include "hb/sim/physics.hpp"

namespace hb::sim {

// "bench.json: sim.sensor.A[1][2]: must be a number, not a string"
using ConfigError = common::JsonError;

// `where` is the JSON path of `j` in its file ("sim"); `file` names the file in errors.
// Unknown keys are refused.
SimConfig sim_config_from_json(const common::Json& j, const std::string& file,
                               const std::string& where = "sim");

}  // namespace hb::sim
