// The temperatures of a thermal run's dwells (schema version 10, table step_temperatures).
#include "store_impl.hpp"

namespace hb::db {

void Store::record_step_temperature(int64_t run_id, const StepTemperatureRecord& t) {
  constexpr const char* op = "record_step_temperature";
  Transaction tx(impl_->db, op);
  const auto step = impl_->find_step_in(op, run_id, t.idx, {"running", "completed"});
  {
    Use q(impl_->stmt(op,
                      // A dwell redone after a resume replaces its temperature with the new one.
                      "INSERT OR REPLACE INTO step_temperatures "
                      "(step_id, plateau, plateau_C, air_C, dut_C) "
                      "VALUES (?, ?, ?, ?, ?)"),
          op);
    q->bind(step.id)
        .bind(static_cast<int64_t>(t.plateau))
        .bind(t.plateau_C)
        .bind(t.air_C)
        .bind(t.dut_C)
        .run();
  }
  tx.commit();
}

std::vector<StepTemperatureRecord> Store::step_temperatures(int64_t run_id) {
  constexpr const char* op = "step_temperatures";
  Use q(impl_->stmt(op,
                    "SELECT s.idx, t.plateau, t.plateau_C, t.air_C, t.dut_C "
                    "FROM step_temperatures t JOIN steps s ON s.id = t.step_id "
                    "WHERE s.run_id = ? ORDER BY s.idx"),
        op);
  q->bind(run_id);
  std::vector<StepTemperatureRecord> out;
  while (q->step()) {
    Row r(*q);
    StepTemperatureRecord t;
    t.idx = static_cast<int>(r.integer());
    t.plateau = static_cast<int>(r.integer());
    t.plateau_C = r.real();
    t.air_C = r.real();
    t.dut_C = r.real();
    out.push_back(t);
  }
  return out;
}

}  // namespace hb::db
