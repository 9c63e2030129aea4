// What the runtime throws, and what the boundaries (the CLI's exit status, the C API's status) make of it:
//   InputError (and SceneError, UnitError, CheckpointError under it): bad input, a scene, an override, an
//     option or a checkpoint that cannot be used; the user can fix it. CLI exit 2, SPREADSIM_ERR_BAD_INPUT.
//   NumericalFailure: a guard found the run unstable (step, time, particle, likely cause). CLI exit 3,
//     SPREADSIM_ERR_NUMERICAL.
//   std::logic_error (std::invalid_argument included): internal misuse, a precondition the program itself
//     broke; a bug in spreadsim, whatever the input. CLI exit 5, SPREADSIM_ERR_INTERNAL, with a message
//     saying so.
//   anything else (I/O errors, out of memory): CLI exit 1, SPREADSIM_ERR_INTERNAL.
#pragma once
#include <exception>
#include <stdexcept>
#include <string>

namespace spreadsim {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A numerical failure found by a guard; the runner turns it into exit status 3.
struct NumericalFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class ErrorKind { Input, Numerical, Internal, Other };

inline ErrorKind error_kind(const std::exception& e) {
  if (dynamic_cast<const InputError*>(&e) != nullptr) return ErrorKind::Input;
  if (dynamic_cast<const NumericalFailure*>(&e) != nullptr) return ErrorKind::Numerical;
  if (dynamic_cast<const std::logic_error*>(&e) != nullptr) return ErrorKind::Internal;
  return ErrorKind::Other;
}

// The CLI's exit status of each kind (README "Exit codes"; 0 success and 4 incomplete are not errors).
inline constexpr int kExitOther = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitNumerical = 3;
inline constexpr int kExitInternal = 5;

inline constexpr int exit_code(ErrorKind k) {
  switch (k) {
    case ErrorKind::Input:
      return kExitBadInput;
    case ErrorKind::Numerical:
      return kExitNumerical;
    case ErrorKind::Internal:
      return kExitInternal;
    case ErrorKind::Other:
      break;
  }
  return kExitOther;
}

// The one-line message of an error at a boundary: an internal error says it is a bug.
inline std::string error_message(const std::exception& e) {
  if (error_kind(e) == ErrorKind::Internal)
    return std::string(
               "internal error (a bug in spreadsim, not a problem with the input; please report it): ")
        .append(e.what());
  return e.what();
}

}  // namespace spreadsim
