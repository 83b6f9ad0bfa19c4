#include "model_io.hpp"

#include <pinocchio/serialization.hpp>

namespace uvms_wbc {

pinocchio::Model model_from_string(const std::string& text) {
  pinocchio::Model model;
  model.loadFromString(text);
  return model;
}

}  // namespace uvms_wbc
