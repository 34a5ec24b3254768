// Runs, steps and samples: what the sequencer writes during a run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include "db_fixture.hpp"

namespace hb::db::test {
namespace {

class DbRun : public ::testing::Test {
 protected:
  TempDir dir_;
  std::string path_ = dir_.file("bench.db");
  Store store_ = Store::open(path_);
};

TEST_F(DbRun, RoundTripsARunWithItsStepsAndSamples) {
  RunRecord in = make_run("6f1c2a9e-0000-4000-8000-000000000001", "SN-17", "2024-05-01T10:00:00Z");
  in.seed = std::numeric_limits<uint64_t>::max();  // needs all 64 bits
  const int64_t id = store_.create_run(in);

  StepRecord zero = make_dwell(0, 0.0, 4);
  zero.role = "zero_field";
  zero.session = 3;
  StepRecord check = make_dwell(1, 1500.0, 2);
  check.role = "validation";
  check.limit_per_axis_nT = 25.0;
  StepRecord cycle;
  cycle.idx = 2;
  cycle.kind = "power_cycle";
  cycle.label = "power cycle";
  cycle.source = "steps[2]";
  store_.insert_planned_steps(id, {zero, check, cycle});

  store_.start_step(id, 0, Vec3{1.0, -2.0, 3.5}, "2024-05-01T10:00:01Z");
  store_.append_samples(id, 0, make_samples(0, 2));
  std::vector<SampleRecord> rest = make_samples(2, 2);
  rest[1].valid = false;
  rest[1].field_nT[1] = std::nan("");  // an unparseable reading
  store_.complete_step(id, 0, rest, Vec3{1.5, -2.5, 4.0}, "2024-05-01T10:00:03Z");
  store_.finish_run(id, common::RunStatus::completed, "", "2024-05-01T10:05:00Z");

  const auto out = store_.run(id);
  ASSERT_TRUE(out.has_value());
  EXPECT_EQ(out->id, id);
  EXPECT_EQ(out->uuid, in.uuid);
  EXPECT_EQ(out->recipe_text, in.recipe_text);
  EXPECT_EQ(out->recipe_sha256, in.recipe_sha256);
  EXPECT_EQ(out->config_json, in.config_json);
  EXPECT_EQ(out->coil_serial, in.coil_serial);
  EXPECT_EQ(out->mag_firmware, in.mag_firmware);
  EXPECT_EQ(out->dut_serial, "SN-17");
  EXPECT_EQ(out->operator_name, "tech");
  EXPECT_EQ(out->seed, in.seed);
  EXPECT_EQ(out->owner_pid, 4242);
  EXPECT_EQ(out->lease_until, in.lease_until);
  EXPECT_EQ(out->started_at, "2024-05-01T10:00:00Z");
  EXPECT_EQ(out->ended_at, "2024-05-01T10:05:00Z");
  EXPECT_STREQ(common::to_string(out->status), "completed");
  EXPECT_EQ(out->reason, std::nullopt);
  EXPECT_EQ(store_.run_by_uuid(in.uuid)->id, id);
  EXPECT_FALSE(store_.run_by_uuid("no-such-uuid").has_value());
  EXPECT_FALSE(store_.run(id + 1).has_value());

  const auto steps = store_.steps(id);
  ASSERT_EQ(steps.size(), 3u);
  EXPECT_EQ(steps[0].role, "zero_field");
  EXPECT_EQ(steps[0].session, 3);
  EXPECT_STREQ(common::to_string(steps[0].status), "completed");
  EXPECT_EQ(steps[0].readback_start_nT, (Vec3{1.0, -2.0, 3.5}));
  EXPECT_EQ(steps[0].readback_end_nT, (Vec3{1.5, -2.5, 4.0}));
  EXPECT_EQ(steps[0].started_at, "2024-05-01T10:00:01Z");
  EXPECT_EQ(steps[0].n_valid, 3);
  EXPECT_EQ(steps[0].n_invalid, 1);
  EXPECT_EQ(steps[1].field_nT, (Vec3{1500.0, 0.0, 0.0}));
  EXPECT_EQ(steps[1].limit_per_axis_nT, 25.0);
  EXPECT_EQ(steps[1].session, std::nullopt);
  EXPECT_STREQ(common::to_string(steps[1].status), "pending");
  EXPECT_EQ(steps[1].readback_start_nT, std::nullopt);
  EXPECT_EQ(steps[2].kind, "power_cycle");
  EXPECT_EQ(steps[2].samples_planned, 0);

  const auto samples = store_.samples(id, 0);
  ASSERT_EQ(samples.size(), 4u);
  for (int64_t i = 0; i < 4; ++i) EXPECT_EQ(samples[i].seq, i);
  EXPECT_EQ(samples[1].field_nT, make_samples(1, 1)[0].field_nT);
  EXPECT_EQ(samples[1].raw, (std::array<int32_t, 3>{1, -3, 72000}));
  EXPECT_DOUBLE_EQ(samples[2].t_s, 0.2);
  EXPECT_FALSE(samples[3].valid);
  EXPECT_TRUE(std::isnan(samples[3].field_nT[1]));
  EXPECT_EQ(store_.count_samples(id, false), 4);
  EXPECT_EQ(store_.count_samples(id, true), 3);

  // What a technician would type.
  RawDb raw(path_);
  EXPECT_EQ(raw.integer("SELECT count(*) FROM samples WHERE valid=1"), 3);
  EXPECT_EQ(raw.text("SELECT status FROM runs"), "completed");
  EXPECT_EQ(raw.text("SELECT group_concat(status) FROM (SELECT status FROM steps ORDER BY idx)"),
            "completed,pending,pending");
}

TEST_F(DbRun, CompleteStepStoresSamplesAndStatusTogetherOrNotAtAll) {
  const int64_t id = store_.create_run(make_run("u-1", "SN1", "2024-05-01T10:00:00Z"));
  store_.insert_planned_steps(id, {make_dwell(0, 0.0, 7)});
  store_.start_step(id, 0, Vec3{0, 0, 0}, "2024-05-01T10:00:01Z");
  store_.append_samples(id, 0, make_samples(0, 5));

  // seq 2 is already stored: the unique key fails the last insert of the call.
  std::vector<SampleRecord> last = make_samples(5, 2);
  last.push_back(make_samples(2, 1)[0]);
  try {
    store_.complete_step(id, 0, last, Vec3{0, 0, 0}, "2024-05-01T10:00:02Z");
    FAIL() << "a duplicate sequence number was stored";
  } catch (const DbError& e) {
    EXPECT_EQ(e.code(), SQLITE_CONSTRAINT_UNIQUE) << e.what();
    EXPECT_EQ(e.operation(), "complete_step");
  }
  EXPECT_EQ(store_.count_samples(id, false), 5);  // seq 5 and 6 rolled back with the rest
  EXPECT_STREQ(common::to_string(store_.steps(id)[0].status), "running");
  EXPECT_EQ(store_.steps(id)[0].ended_at, std::nullopt);

  store_.complete_step(id, 0, make_samples(5, 2, 3), Vec3{0, 0, 0}, "2024-05-01T10:00:02Z");
  const StepRecord step = store_.steps(id)[0];
  EXPECT_STREQ(common::to_string(step.status), "completed");
  EXPECT_EQ(step.n_valid, 6);  // seq 6 is every third one
  EXPECT_EQ(step.n_invalid, 1);
  EXPECT_EQ(store_.count_samples(id, false), 7);
}

TEST_F(DbRun, ABatchCommitsItsCallsTogetherAndAFailedCallInsideItAlone) {
  const int64_t id = store_.create_run(make_run("u-1", "SN1", "2024-05-01T10:00:00Z"));
  store_.insert_planned_steps(id, {make_dwell(0, 0.0, 7)});
  RawDb other(path_);
  store_.begin_batch();
  EXPECT_TRUE(store_.in_batch());
  EXPECT_THROW(store_.begin_batch(), DbError);
  store_.start_step(id, 0, Vec3{0, 0, 0}, "2024-05-01T10:00:01Z");
  store_.append_samples(id, 0, make_samples(0, 5));
  // As outside a batch, the call whose last insert fails leaves nothing behind.
  std::vector<SampleRecord> last = make_samples(5, 2);
  last.push_back(make_samples(2, 1)[0]);
  EXPECT_THROW(store_.complete_step(id, 0, last, Vec3{0, 0, 0}, "t"), DbError);
  EXPECT_TRUE(store_.in_batch()) << "the batch goes on";
  EXPECT_EQ(store_.count_samples(id, false), 5);
  store_.add_event(id, common::EventKind::warning, "in the batch", "2024-05-01T10:00:02Z");
  EXPECT_EQ(other.integer("SELECT count(*) FROM samples"), 0) << "nothing committed yet";
  EXPECT_EQ(other.text("SELECT status FROM steps"), "pending");
  store_.end_batch();
  EXPECT_FALSE(store_.in_batch());
  store_.end_batch();  // nothing open: nothing to do
  EXPECT_EQ(other.integer("SELECT count(*) FROM samples"), 5);
  EXPECT_EQ(other.text("SELECT status FROM steps"), "running");
  EXPECT_EQ(other.integer("SELECT count(*) FROM events"), 1);
  // Without a batch every call commits by itself again.
  store_.complete_step(id, 0, make_samples(5, 2), Vec3{0, 0, 0}, "2024-05-01T10:00:03Z");
  EXPECT_EQ(other.text("SELECT status FROM steps"), "completed");
}

TEST_F(DbRun, StepsMoveOnlyThroughTheirStatuses) {
  const int64_t id = store_.create_run(make_run("u-1", "SN1", "2024-05-01T10:00:00Z"));
  store_.insert_planned_steps(id, {make_dwell(0, 0.0, 2), make_dwell(1, 10.0, 2)});
  // Samples of a step that is not running would be silently misattributed.
  EXPECT_THROW(store_.append_samples(id, 0, make_samples(0, 1)), DbError);
  EXPECT_THROW(store_.complete_step(id, 0, {}, std::nullopt, "t"), DbError);
  EXPECT_THROW(store_.start_step(id, 5, std::nullopt, "t"), DbError);

  store_.start_step(id, 0, std::nullopt, "2024-05-01T10:00:01Z");
  EXPECT_THROW(store_.start_step(id, 0, std::nullopt, "t"), DbError);
  store_.append_samples(id, 0, make_samples(0, 1));
  store_.fail_step(id, 0, "coil readback out of tolerance", "2024-05-01T10:00:02Z");
  EXPECT_THROW(store_.append_samples(id, 0, make_samples(1, 1)), DbError);

  const StepRecord failed = store_.steps(id)[0];
  EXPECT_STREQ(common::to_string(failed.status), "failed");
  EXPECT_EQ(failed.n_valid, 1);
  const auto events = store_.events(id);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_STREQ(common::to_string(events[0].kind), "step_failed");
  EXPECT_EQ(events[0].message, "step 0: coil readback out of tolerance");
  EXPECT_EQ(events[0].at, "2024-05-01T10:00:02Z");
}

TEST_F(DbRun, StatusCheckRefusesAnUnknownStatus) {
  const int64_t id = store_.create_run(make_run("u-1", "SN1", "2024-05-01T10:00:00Z"));
  // A run's status is typed (RunStatus), so only a word of the schema reaches it; a step's
  // kind is still a word the schema's CHECK constraint guards.
  EXPECT_STREQ(common::to_string(store_.run(id)->status), "running");
  EXPECT_EQ(store_.run(id)->ended_at, std::nullopt);

  StepRecord bad = make_dwell(0, 0.0, 1);
  bad.kind = "hover";
  EXPECT_THROW(store_.insert_planned_steps(id, {make_dwell(1, 0.0, 1), bad}), DbError);
  EXPECT_TRUE(store_.steps(id).empty());  // the good step went with the bad one

  store_.finish_run(id, common::RunStatus::aborted, "operator pressed Ctrl-C",
                    "2024-05-01T10:05:00Z");
  EXPECT_STREQ(common::to_string(store_.run(id)->status), "aborted");
  EXPECT_EQ(store_.run(id)->reason, "operator pressed Ctrl-C");
  EXPECT_THROW(store_.finish_run(id + 1, common::RunStatus::failed, "x", "t"), DbError);
}

TEST_F(DbRun, ResetStepRemovesOnlyThatStepsSamples) {
  const int64_t a = store_.create_run(make_run("u-a", "SN1", "2024-05-01T10:00:00Z"));
  const int64_t b = store_.create_run(make_run("u-b", "SN1", "2024-05-02T10:00:00Z"));
  for (int64_t run : {a, b}) {
    store_.insert_planned_steps(run, {make_dwell(0, 0.0, 3), make_dwell(1, 10.0, 3)});
    for (int idx : {0, 1}) {
      store_.start_step(run, idx, Vec3{1, 1, 1}, "2024-05-01T10:00:01Z");
      store_.complete_step(run, idx, make_samples(0, 3), Vec3{2, 2, 2}, "2024-05-01T10:00:02Z");
    }
  }

  store_.reset_step(a, 1);

  EXPECT_TRUE(store_.samples(a, 1).empty());
  EXPECT_EQ(store_.samples(a, 0).size(), 3u);
  EXPECT_EQ(store_.samples(b, 1).size(), 3u);
  EXPECT_EQ(store_.count_samples(b, false), 6);
  const StepRecord reset = store_.steps(a)[1];
  EXPECT_STREQ(common::to_string(reset.status), "pending");
  EXPECT_EQ(reset.started_at, std::nullopt);
  EXPECT_EQ(reset.ended_at, std::nullopt);
  EXPECT_EQ(reset.readback_start_nT, std::nullopt);
  EXPECT_EQ(reset.readback_end_nT, std::nullopt);
  EXPECT_EQ(reset.n_valid, 0);
  EXPECT_STREQ(common::to_string(store_.steps(a)[0].status), "completed");

  // A reset step runs again like a fresh one.
  store_.start_step(a, 1, Vec3{1, 1, 1}, "2024-05-03T10:00:01Z");
  store_.complete_step(a, 1, make_samples(0, 3), Vec3{2, 2, 2}, "2024-05-03T10:00:02Z");
  EXPECT_EQ(store_.steps(a)[1].n_valid, 3);
}

TEST_F(DbRun, LatestCompletedRunIsTheNewestCompletedOneOfThatSerial) {
  auto finished = [&](const std::string& uuid, const std::string& serial,
                      const std::string& started, const std::string& status) {
    const int64_t id = store_.create_run(make_run(uuid, serial, started));
    if (status != "running")
      store_.finish_run(id, *common::run_status_from_string(status), "", started);
    return id;
  };
  // Created out of time order, so id order alone would pick the wrong one.
  const int64_t feb = finished("u-feb", "SN1", "2024-02-01T09:00:00Z", "completed");
  const int64_t jan = finished("u-jan", "SN1", "2024-01-01T09:00:00Z", "completed");
  const int64_t mar = finished("u-mar", "SN1", "2024-03-01T09:00:00Z", "failed");
  const int64_t apr = finished("u-apr", "SN1", "2024-04-01T09:00:00Z", "running");
  finished("u-other", "SN2", "2024-05-01T09:00:00Z", "completed");

  EXPECT_EQ(store_.latest_completed_run("SN1"), feb);
  EXPECT_EQ(store_.latest_completed_run("SN3"), std::nullopt);

  std::vector<int64_t> ids;
  for (const RunRecord& r : store_.runs("SN1")) ids.push_back(r.id);
  EXPECT_EQ(ids, (std::vector<int64_t>{apr, mar, feb, jan}));
  EXPECT_EQ(store_.runs().size(), 5u);
  EXPECT_EQ(store_.runs().front().uuid, "u-other");
}

TEST_F(DbRun, TextWithQuotesAndMarkupSurvivesUnchanged) {
  const std::string nasty =
      "it's \"quoted\" '); DROP TABLE runs; -- <script>alert('x')</script> \\ % _ \n\t"
      "Gau\xC3\x9F \xE2\x80\x94 nT";
  RunRecord in = make_run("u-1", nasty, "2024-05-01T10:00:00Z");
  in.operator_name = nasty;
  in.recipe_text = nasty + std::string(1, '\0') + "after a NUL";
  const int64_t id = store_.create_run(in);
  store_.add_event(id, common::EventKind::warning, nasty, "2024-05-01T10:00:01Z");

  const RunRecord out = *store_.run(id);
  EXPECT_EQ(out.dut_serial, nasty);
  EXPECT_EQ(out.operator_name, nasty);
  EXPECT_EQ(out.recipe_text, in.recipe_text);
  EXPECT_EQ(store_.events(id).at(0).message, nasty);
  EXPECT_EQ(store_.latest_completed_run(nasty), std::nullopt);
  store_.finish_run(id, common::RunStatus::completed, "", "2024-05-01T10:01:00Z");
  EXPECT_EQ(store_.latest_completed_run(nasty), id);
  EXPECT_EQ(store_.runs(nasty).size(), 1u);
  RawDb raw(path_);
  EXPECT_EQ(raw.integer("SELECT count(*) FROM runs"), 1);
}

}  // namespace
}  // namespace hb::db::test
