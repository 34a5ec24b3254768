#pragma once
// How the simulated bench answers "who are you", in-process and behind the real protocols
// (`bench sim`): its sensor's firmware and its coil controller's serial, which no real
// instrument gives. A run's record of its instruments' identities then says whether the run
// was simulated, without the record or its reader knowing the simulator.
namespace hb::instruments {

inline constexpr const char* kSimulatedSensorFirmware = "SIM-1.0";
inline constexpr const char* kSimulatedCoilSerial = "SIM-VMS12-0001";

}  // namespace hb::instruments
