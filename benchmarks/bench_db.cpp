// Storing a run's samples: the paper's procedure stores 16 400 samples in some 50 step
// commits (one transaction per step, docs/storage.md).
#include <benchmark/benchmark.h>

#include <filesystem>
#include <random>

#include "hb/db/store.hpp"

namespace {

void BM_StorePaperRunSamples(benchmark::State& state) {
  constexpr int kSteps = 50;
  constexpr int kPerStep = 328;  // 50 × 328 = 16 400
  const auto dir = std::filesystem::temp_directory_path() / "hb-bench-db";
  std::vector<hb::db::SampleRecord> samples(kPerStep);
  for (int k = 0; k < kPerStep; ++k) {
    samples[k].seq = k;
    samples[k].t_s = 0.1 * k;
    samples[k].field_nT = {-622.0 + k, 1320.0, -444.0};
  }
  for (auto _ : state) {
    state.PauseTiming();
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    auto store = hb::db::Store::open((dir / "bench.db").string());
    hb::db::RunRecord run;
    run.uuid = "bench";
    run.started_at = "2026-01-01T00:00:00Z";
    const int64_t id = store.create_run(run);
    std::vector<hb::db::StepRecord> plan(kSteps);
    for (int i = 0; i < kSteps; ++i) {
      plan[i].idx = i;
      plan[i].role = "fit";
      plan[i].samples_planned = kPerStep;
    }
    store.insert_planned_steps(id, plan);
    state.ResumeTiming();
    for (int i = 0; i < kSteps; ++i) {
      store.start_step(id, i, hb::db::Vec3{0, 0, 0}, "2026-01-01T00:00:01Z");
      store.complete_step(id, i, samples, hb::db::Vec3{0, 0, 0}, "2026-01-01T00:00:02Z");
    }
  }
  state.SetItemsProcessed(state.iterations() * kSteps * kPerStep);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_StorePaperRunSamples)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
