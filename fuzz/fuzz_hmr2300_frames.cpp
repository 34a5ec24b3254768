// HMR2300 stream parser on arbitrary bytes. Byte 0 picks the mode (bit 0) and the
// chunk size (bits 1-7, 1..128 bytes); the rest is the serial stream. Besides the sanitizers
// it checks what the driver relies on: readings within the sensor's full scale, text
// replies printable, statistics that match the events, bounded buffering, and the same events
// however the stream is split into reads (buffered bytes may differ: an overlong line keeps
// only its tail, which is all that decides the events).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "hb/hmr2300/frame_parser.hpp"

namespace {

using hb::hmr2300::FrameParser;
using hb::hmr2300::ParserEvent;

// The parser keeps at most one line (64 bytes) in ASCII and one partial frame in binary.
constexpr std::size_t kMaxPendingAscii = 64;
constexpr std::size_t kMaxPendingBinary = hb::hmr2300::kBinaryFrameBytes - 1;

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_hmr2300_frames: invariant broken: %s\n", what);
  std::abort();
}

void check_event(const ParserEvent& ev) {
  if (ev.kind == ParserEvent::Kind::reading) {
    for (const std::int32_t c : ev.counts) {
      if (c < -hb::hmr2300::kMaxCounts || c > hb::hmr2300::kMaxCounts) {
        fail("reading outside the sensor's full scale");
      }
    }
    return;
  }
  if (ev.text.empty()) fail("empty text event");
  for (const char c : ev.text) {
    if (c < 0x20 || c > 0x7e) fail("text event with a non-printable byte");
  }
}

bool same(const ParserEvent& a, const ParserEvent& b) {
  return a.kind == b.kind && a.counts == b.counts && a.text == b.text;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const auto mode = (data[0] & 1u) ? FrameParser::Mode::binary : FrameParser::Mode::ascii;
  const std::size_t chunk = (data[0] >> 1) + 1u;
  const std::string_view stream(reinterpret_cast<const char*>(data) + 1, size - 1);
  const std::size_t max_pending =
      mode == FrameParser::Mode::ascii ? kMaxPendingAscii : kMaxPendingBinary;

  FrameParser chunked(mode);
  std::vector<ParserEvent> events;
  for (std::size_t at = 0; at < stream.size(); at += chunk) {
    chunked.feed(stream.substr(at, chunk), events);
    if (chunked.pending_bytes() > max_pending) fail("unbounded buffering");
  }

  std::uint64_t readings = 0, texts = 0;
  for (const ParserEvent& ev : events) {
    check_event(ev);
    ++(ev.kind == ParserEvent::Kind::reading ? readings : texts);
  }
  const hb::hmr2300::ParserStats& st = chunked.stats();
  if (st.frames != readings || st.texts != texts) fail("stats disagree with the events");

  FrameParser whole(mode);
  std::vector<ParserEvent> whole_events;
  whole.feed(stream, whole_events);
  if (whole_events.size() != events.size()) fail("event count depends on the read size");
  for (std::size_t i = 0; i < events.size(); ++i) {
    if (!same(events[i], whole_events[i])) fail("events depend on the read size");
  }
  return 0;
}
