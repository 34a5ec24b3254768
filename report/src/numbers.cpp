#include "numbers.hpp"

#include <cmath>

#include <fmt/format.h>

namespace hb::report::numbers {

std::string num(double v, int decimals) {
  return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : "n/d";
}

std::string vec(const Vec3& v, int decimals) {
  return "(" + num(v[0], decimals) + ", " + num(v[1], decimals) + ", " + num(v[2], decimals) + ")";
}

std::string plus_minus(double v, double u, int decimals, const char* pm) {
  return num(v, decimals) + " " + pm + " " + num(u, decimals);
}

}  // namespace hb::report::numbers
