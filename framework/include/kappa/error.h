#pragma once
// The small exception hierarchy of kappa. The CLI turns each into one line and a
// non-zero exit; messages name the file and the element (vertex, face, key) at fault.
#include <stdexcept>
#include <string>

namespace kappa {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// Unreadable or malformed files, invalid meshes (non-manifold, NaN, degenerate ...).
struct InputError : Error {
  using Error::Error;
};
// Unknown or ill-typed recipe keys, term names, parameters.
struct RecipeError : Error {
  using Error::Error;
};
// A term needs a variable block that no earlier term creates.
struct MissingBlockError : RecipeError {
  MissingBlockError(std::string block_name, const std::string& message)
      : RecipeError(message), block(std::move(block_name)) {}
  std::string block;
};
// A plugin that cannot be loaded, has the wrong ABI, or registers a duplicate name.
struct PluginError : Error {
  using Error::Error;
};
// A linear solver that cannot proceed (out of memory, factorisation impossible).
struct SolverError : Error {
  using Error::Error;
};

}  // namespace kappa
