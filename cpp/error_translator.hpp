// Translation of the compiled errors (cpp/errors.hpp) to uvms_wbc.exceptions, for a nanobind module. The Python
// module is imported when an error is translated, not when the compiled module is, so importing uvms_wbc (which
// imports the compiled modules) cannot cycle; without it (a compiled module used alone) they are ValueErrors.
#pragma once

#include <nanobind/nanobind.h>

#include <exception>

#include "errors.hpp"

namespace uvms_wbc {

inline void raise_package_error(const char* name, const char* message) {
  PyObject* type = PyExc_ValueError;
  nanobind::object cls;
  try {
    cls = nanobind::module_::import_("uvms_wbc.exceptions").attr(name);
    type = cls.ptr();
  } catch (const nanobind::python_error&) {   // no uvms_wbc on the path: a plain ValueError
  }
  PyErr_SetString(type, message);
}

inline void register_error_translator() {
  nanobind::register_exception_translator([](const std::exception_ptr& p, void*) {
    try {
      std::rethrow_exception(p);
    } catch (const ShapeError& e) {
      raise_package_error("ShapeError", e.what());
    } catch (const NonFiniteError& e) {
      raise_package_error("NonFiniteError", e.what());
    } catch (const std::invalid_argument& e) {   // ParameterError and the modules' older checks
      raise_package_error("ParameterError", e.what());
    }
  });
}

}  // namespace uvms_wbc
