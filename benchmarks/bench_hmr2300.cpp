// HMR2300 frame parser throughput. The goal is 1000 times the link's fastest stream (the
// sensor catalog's binary rate at the fastest baud, 154 frames/s: 154 000 frames/s), so
// parsing never limits a driver thread.
#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

#include "hb/hmr2300/frame_parser.hpp"

namespace {

using hb::hmr2300::Counts;
using hb::hmr2300::FrameParser;
using hb::hmr2300::ParserEvent;

constexpr std::size_t kFrames = 10000;

std::string make_stream(FrameParser::Mode mode) {
  std::mt19937 rng(1);
  std::uniform_int_distribution<std::int32_t> counts(-hb::hmr2300::kMaxCounts,
                                                     hb::hmr2300::kMaxCounts);
  std::string out;
  for (std::size_t i = 0; i < kFrames; ++i) {
    const Counts c{counts(rng), counts(rng), counts(rng)};
    out += mode == FrameParser::Mode::ascii ? hb::hmr2300::encode_ascii_frame(c)
                                            : hb::hmr2300::encode_binary_frame(c);
  }
  return out;
}

// Chunks of state.range(0) bytes, as reads from a serial port arrive; 10 000 frames per pass.
void parse(benchmark::State& state, FrameParser::Mode mode) {
  const std::string stream = make_stream(mode);
  const auto chunk = static_cast<std::size_t>(state.range(0));
  std::vector<ParserEvent> events;
  events.reserve(kFrames);
  std::uint64_t frames = 0;
  for (auto _ : state) {
    FrameParser parser(mode);
    events.clear();
    for (std::size_t i = 0; i < stream.size(); i += chunk) {
      parser.feed(std::string_view(stream).substr(i, chunk), events);
    }
    benchmark::DoNotOptimize(events.data());
    frames += parser.stats().frames;
    if (parser.stats().frames != kFrames) state.SkipWithError("frames lost");
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(frames));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * stream.size()));
}

void BM_ParseAscii(benchmark::State& state) { parse(state, FrameParser::Mode::ascii); }
void BM_ParseBinary(benchmark::State& state) { parse(state, FrameParser::Mode::binary); }

BENCHMARK(BM_ParseAscii)->Arg(13)->Arg(256)->Arg(4096);
BENCHMARK(BM_ParseBinary)->Arg(13)->Arg(256)->Arg(4096);

}  // namespace

BENCHMARK_MAIN();
