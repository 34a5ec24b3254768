#pragma once
// Small helpers shared by the instrument tests.
#include <gtest/gtest.h>

#include <string>

#include "hb/instruments/clock.hpp"
#include "hb/instruments/types.hpp"

namespace hb::test {

// Expects `f` to throw an InstrumentError and returns it.
template <class F>
instruments::InstrumentError expect_error(F f) {
  try {
    f();
  } catch (const instruments::InstrumentError& e) {
    return e;
  }
  ADD_FAILURE() << "no InstrumentError";
  return instruments::InstrumentError("", "", "");
}

inline bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Polls `pred` every 10 ms until it holds or `limit_s` passes; returns whether it held.
template <class Pred>
bool wait_until(instruments::Clock& clock, Pred pred, double limit_s) {
  const double deadline = clock.now_s() + limit_s;
  while (!pred()) {
    if (clock.now_s() > deadline) return false;
    clock.sleep_for(0.01);
  }
  return true;
}

}  // namespace hb::test
