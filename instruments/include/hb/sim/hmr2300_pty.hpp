#pragma once
// The HMR2300 side of `bench sim`: serves the sensor's command set (docs/protocols/hmr2300.md) on
// a pseudo-terminal, streaming the readings of a SensorModel in real time on the given Clock.
//
// Choices for what the spec leaves open ([?]) or that real devices disagree on:
// - Write enable: `*ddWE` arms the next command only. These need it, else `WE_OFF`: A, B,
//   R=nnn, TN/TF, ID=nn, !BR=S/F, ZN/ZF, VN/VF, D. These do not: P, C, Esc, WE, ]S, ]R,
//   ID= (read), Q, RST, #, F.
// - Replies: `SER# <serial>`, `S/W vers: <firmware>`, `ID= nn`, `BAUD= 9600` or
//   `BAUD= 19,200`, and for Q one line
//   `ID= 00 BAUD= 9600 ASCII R= 20 S/R_ON ZERO_OFF AVG_OFF` (BINARY for binary output).
// - ASCII frames: a space for the positive sign, zeros not blanked (` 01,320  -00,093  …`).
// - R= with a rate not in the datasheet list, or ID= outside 00-98: `Re-Enter`.
// - Commands for another device id are ignored (RS-485 multi-drop); 99 addresses this one.
// - RST stops the stream, keeps the settings and re-runs the set/reset pulse (3 invalid).
// - Replies are sent at once (a real sensor needs ~2 ms); frames and replies never interleave
//   inside a frame.
// - The simulated baud (BR) is recorded in the settings; a pty has no baud.
// - Powered off (SensorModel::powered() false): input is discarded, nothing is sent. After
//   power-up the stream is stopped and the model has restored factory settings.
#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include "hb/instruments/clock.hpp"
#include "hb/sim/faults.hpp"
#include "hb/sim/sensor_model.hpp"

namespace hb::sim {

class Hmr2300Pty {
 public:
  // `link_path`: a symlink to the pty slave is made there (an existing symlink is replaced,
  // any other file is refused).
  Hmr2300Pty(sim::SensorModel& sensor, instruments::Clock& clock, std::string link_path);
  ~Hmr2300Pty();
  Hmr2300Pty(const Hmr2300Pty&) = delete;
  Hmr2300Pty& operator=(const Hmr2300Pty&) = delete;

  // Opens the pty (raw at once), links it and starts serving. Throws InstrumentError.
  void start();
  // Ends the serving thread, closes the pty, removes the link. Idempotent.
  void stop();
  const std::string& link_path() const { return link_path_; }
  std::string slave_path() const;  // e.g. /dev/pts/7, empty before start()

  // Faults for tests: bytes sent as they are (between frames); a silent sensor ignores commands
  // and sends nothing but keeps its state; the first byte of the next frame is XORed with 0x80.
  void inject_garbage(std::string bytes);
  void set_silent(bool silent);
  void flip_next_byte();

  // Scheduled faults (sim/faults.hpp), looked at every turn of the serving loop (at most
  // 10 ms apart, and before every streamed frame), on this simulator's clock; at_request ones
  // once the Modbus server sharing the schedule has counted that request. Applied here:
  // - sensor_silent, sensor_stuck: on the SensorModel (SensorModel::set_silent/set_stuck), so
  //   a silent sensor sends nothing and ignores commands; a stuck one repeats its last
  //   reading exactly. Both end after for_s, if given.
  // - sensor_garbage: `bytes` sent once, between frames.
  // - sensor_truncated: each of the next `count` frames (streamed or polled) is cut to its
  //   first half. ASCII keeps the CR, so each is one bad frame; binary loses the CR too, so
  //   the parser loses sync, counts one bad frame per run of cut frames and resynchronises
  //   on the next whole frame.
  // - sensor_flip_bytes: in each of the next `count` frames one byte the parser checks gets
  //   its high bit flipped (ASCII: byte 0, the sign: each is a bad frame; binary: byte 6, the
  //   CR: one bad frame per run). A flipped binary data byte could pass unseen: the format
  //   has no checksum.
  // - sensor_unplug: `dut_power(false)`, which should be the controller's relay
  //   (world.coil.set_dut_power) so its coil 0 shows it; without it, the sensor's own power.
  void set_fault_schedule(std::shared_ptr<sim::FaultSchedule> schedule,
                          std::function<void(bool on)> dut_power = {});

 private:
  struct State;
  std::unique_ptr<State> state_;
  std::string link_path_;
};

}  // namespace hb::sim
