// Fits and validations: re-analysis adds rows and never overwrites one.
#include <gtest/gtest.h>

#include "db_fixture.hpp"

namespace hb::db::test {
namespace {

FitRecord make_fit(int64_t run_id, const std::string& model, double B0_x_nT,
                   const std::string& created_at) {
  FitRecord f;
  f.run_id = run_id;
  f.model = model;
  f.created_at = created_at;
  f.software_version = "0.1.0";
  f.parameters_json = R"({"B0_nT": [)" + std::to_string(B0_x_nT) + R"(, 2, 3]})";
  f.B0_nT = {B0_x_nT, 2.0, 3.0};
  f.b_nT = Vec3{0.5, -0.5, 0.25};
  f.cond_A = 1.0004;
  return f;
}

ValidationRecord make_validation(const FitRecord& fit, int64_t fit_id, bool passed) {
  ValidationRecord v;
  v.fit_id = fit_id;
  v.run_id = fit.run_id;
  v.model = fit.model;
  v.created_at = fit.created_at;
  v.limit_per_axis_nT = 25.0;
  v.passed = passed;
  v.max_axis_error_nT = passed ? 12.5 : 40.0;
  v.mean_modulus_nT = 8.0;
  v.max_modulus_nT = 14.0;
  v.vectors_json = R"([{"input_nT": [1500, 0, 0]}])";
  return v;
}

class DbAnalysis : public ::testing::Test {
 protected:
  TempDir dir_;
  Store store_ = Store::open(dir_.file("bench.db"));
  int64_t run_ = store_.create_run(make_run("u-1", "SN1", "2024-05-01T10:00:00Z"));
};

TEST_F(DbAnalysis, ReanalysisAddsAFitRowAndKeepsTheFirst) {
  const FitRecord first = make_fit(run_, "paper", 100.0, "2024-05-01T11:00:00Z");
  FitRecord affine = make_fit(run_, "affine", 90.0, "2024-05-01T11:00:00Z");
  affine.b_nT = std::nullopt;
  affine.cond_A = std::nullopt;
  const int64_t first_id = store_.add_fit(first);
  store_.add_fit(affine);
  // Same timestamp as the first: "latest" must still be the row added last.
  const int64_t second_id = store_.add_fit(make_fit(run_, "paper", 101.0, "2024-05-01T11:00:00Z"));

  const auto latest = store_.latest_fit(run_, "paper");
  ASSERT_TRUE(latest.has_value());
  EXPECT_EQ(latest->id, second_id);
  EXPECT_EQ(latest->B0_nT, (Vec3{101.0, 2.0, 3.0}));

  const auto all = store_.fits(run_);
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].id, first_id);
  EXPECT_EQ(all[0].parameters_json, first.parameters_json);
  EXPECT_EQ(all[0].B0_nT, first.B0_nT);
  EXPECT_EQ(all[0].b_nT, first.b_nT);
  EXPECT_EQ(all[0].cond_A, first.cond_A);
  EXPECT_EQ(all[1].model, "affine");
  EXPECT_EQ(all[1].b_nT, std::nullopt);
  EXPECT_EQ(all[1].cond_A, std::nullopt);
  EXPECT_EQ(store_.latest_fit(run_, "paper-no-b"), std::nullopt);
}

TEST_F(DbAnalysis, ValidationsAreKeptPerFitAndMustMatchTheirFit) {
  const FitRecord fit = make_fit(run_, "paper", 100.0, "2024-05-01T11:00:00Z");
  const int64_t fit_id = store_.add_fit(fit);
  store_.add_validation(make_validation(fit, fit_id, false));
  const int64_t second = store_.add_validation(make_validation(fit, fit_id, true));

  const auto latest = store_.latest_validation(run_, "paper");
  ASSERT_TRUE(latest.has_value());
  EXPECT_EQ(latest->id, second);
  EXPECT_EQ(latest->fit_id, fit_id);
  EXPECT_TRUE(latest->passed);
  EXPECT_DOUBLE_EQ(latest->max_axis_error_nT, 12.5);
  EXPECT_EQ(latest->vectors_json, R"([{"input_nT": [1500, 0, 0]}])");
  EXPECT_EQ(store_.latest_validation(run_, "affine"), std::nullopt);

  // A validation naming the fit under another model or run is refused.
  ValidationRecord wrong_model = make_validation(fit, fit_id, true);
  wrong_model.model = "affine";
  EXPECT_THROW(store_.add_validation(wrong_model), DbError);
  const int64_t other_run = store_.create_run(make_run("u-2", "SN1", "2024-05-02T10:00:00Z"));
  ValidationRecord wrong_run = make_validation(fit, fit_id, true);
  wrong_run.run_id = other_run;
  try {
    store_.add_validation(wrong_run);
    FAIL() << "a validation of run " << other_run << " used a fit of run " << run_;
  } catch (const DbError& e) {
    EXPECT_EQ(e.code(), SQLITE_CONSTRAINT_FOREIGNKEY) << e.what();
  }
  EXPECT_EQ(store_.latest_validation(other_run, "paper"), std::nullopt);
}

}  // namespace
}  // namespace hb::db::test
