#include "hb/calib/types.hpp"

namespace hb::calib {

const char* to_string(Model model) {
  switch (model) {
    case Model::paper:
      return "paper";
    case Model::paper_no_b:
      return "paper-no-b";
    case Model::affine:
      return "affine";
  }
  return "unknown";
}

std::optional<Model> model_from_string(std::string_view name) {
  for (Model m : {Model::paper, Model::paper_no_b, Model::affine}) {
    if (name == to_string(m)) return m;
  }
  return std::nullopt;
}

const char* axis_name(int axis) {
  static constexpr const char* kNames[] = {"x", "y", "z"};
  return axis >= 0 && axis < 3 ? kNames[axis] : "?";
}

}  // namespace hb::calib
