// Pinocchio models from their string serialization (the one translation unit with Pinocchio's serialization
// headers).
#pragma once

#include <pinocchio/multibody.hpp>
#include <string>

namespace uvms_wbc {

pinocchio::Model model_from_string(const std::string& text);

}  // namespace uvms_wbc
