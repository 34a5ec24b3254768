#pragma once
// Figures as every format prints them. A figure the analysis could not determine is NaN (or
// infinite) in the report model and "n/d" on every page, never "nan": a customer's
// certificate says what is not known in words.
#include <string>

#include "hb/report/report.hpp"

namespace hb::report::numbers {

// `v` with `decimals` decimals, or "n/d".
std::string num(double v, int decimals);
// "(x, y, z)", each as num() prints it.
std::string vec(const Vec3& v, int decimals);
// "v ± u" (the sign as `pm` gives it: "±", or "&plusmn;" in HTML), each as num() prints it.
std::string plus_minus(double v, double u, int decimals, const char* pm = "±");

}  // namespace hb::report::numbers
