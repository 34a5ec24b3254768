#pragma once
// Streaming HMR2300 frame parser: fed arbitrary byte chunks, it emits readings (counts) and
// text replies in arrival order and counts good frames, bad frames and resyncs. Pure, no I/O,
// safe on any input (fuzz target).
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "hb/hmr2300/protocol.hpp"

namespace hb::hmr2300 {

struct ParserEvent {
  enum class Kind { reading, text };
  Kind kind = Kind::reading;
  Counts counts{};   // Kind::reading
  std::string text;  // Kind::text: the reply line without CR and surrounding spaces
};

struct ParserStats {
  std::uint64_t frames = 0;      // readings emitted
  std::uint64_t bad_frames = 0;  // lines / 7-byte windows rejected
  std::uint64_t resyncs = 0;     // ASCII: discarded line prefixes; binary: bytes dropped
  std::uint64_t texts = 0;       // text replies emitted
};

class FrameParser {
 public:
  enum class Mode { ascii, binary };

  explicit FrameParser(Mode mode = Mode::ascii) : mode_(mode) {}

  // Appends what `chunk` completes to `out`. Bytes of an incomplete frame are kept.
  void feed(std::string_view chunk, std::vector<ParserEvent>& out);
  // Switching discards a partial frame (the stream restarts on a frame boundary).
  void set_mode(Mode mode);
  Mode mode() const { return mode_; }
  // Drops buffered bytes; keeps the statistics.
  void reset() { pending_.clear(); }
  const ParserStats& stats() const { return stats_; }
  std::size_t pending_bytes() const { return pending_.size(); }

 private:
  void feed_ascii(std::string_view chunk, std::vector<ParserEvent>& out);
  void feed_binary(std::string_view chunk, std::vector<ParserEvent>& out);
  void finish_line(std::string_view line, std::vector<ParserEvent>& out);

  Mode mode_;
  std::string pending_;
  bool binary_in_sync_ = true;  // a rejected window counts one bad frame per loss of sync
  bool line_overflowed_ = false;
  ParserStats stats_;
};

// Frame encoders, the inverse of the parser, for the simulator and the tests. Counts are
// clamped to ±30 000. ASCII uses the datasheet layout with a space for the positive sign and
// zero-padded digits (` 01,320  -00,093  ...`).
std::string encode_ascii_frame(const Counts& counts);
std::string encode_binary_frame(const Counts& counts);

}  // namespace hb::hmr2300
