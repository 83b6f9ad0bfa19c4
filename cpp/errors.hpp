// The compiled modules' errors of bad arguments. Each is a std::invalid_argument (so C++ callers can catch that
// one type); the bindings translate them to the classes of the same name in uvms_wbc.exceptions
// (cpp/error_translator.hpp), every other std::invalid_argument to ParameterError.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace uvms_wbc {

// An array argument has the wrong shape (or a count the wrong size).
struct ShapeError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// An argument holds NaN or Inf, or a result overflowed.
struct NonFiniteError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// A scalar argument is out of its range (a negative count, dt <= 0, an id past the model's).
struct ParameterError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// A number as Python's repr would roughly print it (1e+06, 0.001, nan, inf), for messages.
inline std::string number_text(double x) {
  std::ostringstream os;
  os.precision(6);
  os << x;
  return os.str();
}

// x must be finite and > 0 (a step, a time constant that divides).
inline void check_positive(double x, const std::string& what) {
  if (!(x > 0.0) || !std::isfinite(x))
    throw ParameterError(what + " must be a finite number > 0, got " + number_text(x));
}

// x must be finite and >= 0 (a gain, a tolerance, a lag).
inline void check_non_negative(double x, const std::string& what) {
  if (!(x >= 0.0) || !std::isfinite(x))
    throw ParameterError(what + " must be a finite number >= 0, got " + number_text(x));
}

// x must be finite (an amplitude, a frequency, a target).
inline void check_finite_number(double x, const std::string& what) {
  if (!std::isfinite(x)) throw NonFiniteError(what + " must be finite, got " + number_text(x));
}

// An integer count must be in [lo, hi].
inline void check_count(long long x, long long lo, long long hi, const std::string& what) {
  if (x < lo || x > hi)
    throw ParameterError(what + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                         "], got " + std::to_string(x));
}

// Every entry of an Eigen array or matrix must be finite; the message names the first that is not.
template <class Derived>
void check_finite_array(const Derived& x, const std::string& what) {
  if (x.allFinite()) return;
  for (Eigen::Index j = 0; j < x.cols(); ++j)
    for (Eigen::Index i = 0; i < x.rows(); ++i)
      if (!std::isfinite(x(i, j))) {
        const std::string at = x.cols() == 1 ? std::to_string(i) : std::to_string(i) + ", " + std::to_string(j);
        throw NonFiniteError(what + " holds " + (std::isnan(x(i, j)) ? "NaN" : "Inf") + " at index " + at);
      }
}

// An Eigen vector must have n entries.
template <class Derived>
void check_size(const Derived& x, Eigen::Index n, const std::string& what) {
  if (x.size() != n)
    throw ShapeError(what + " must have " + std::to_string(n) + " entries, got " + std::to_string(x.size()));
}

}  // namespace uvms_wbc
