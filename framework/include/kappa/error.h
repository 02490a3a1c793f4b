#pragma once
// The small exception hierarchy of kappa. The CLI turns each into one line and a
// non-zero exit; messages name the file and the element (vertex, face, key) at fault.
#include <kappa/export.h>
#include <stdexcept>
#include <string>

namespace kappa {

// The destructors are defined in libkappa (key functions), so the vtables and type info
// live there and not in a plugin: an error thrown by a plugin stays valid after the
// plugin is unloaded while the exception propagates.
struct KAPPA_API Error : std::runtime_error {
  using std::runtime_error::runtime_error;
  ~Error() override;
};
// Unreadable or malformed files, invalid meshes (non-manifold, NaN, degenerate ...).
struct KAPPA_API InputError : Error {
  using Error::Error;
  ~InputError() override;
};
// Unknown or ill-typed recipe keys, term names, parameters.
struct KAPPA_API RecipeError : Error {
  using Error::Error;
  ~RecipeError() override;
};
// A term needs a variable block that no earlier term creates.
struct KAPPA_API MissingBlockError : RecipeError {
  MissingBlockError(std::string block_name, const std::string& message)
      : RecipeError(message), block(std::move(block_name)) {}
  ~MissingBlockError() override;
  std::string block;
};
// A plugin that cannot be loaded, has the wrong ABI, or registers a duplicate name.
struct KAPPA_API PluginError : Error {
  using Error::Error;
  ~PluginError() override;
};
// A linear solver that cannot proceed (out of memory, factorisation impossible).
struct KAPPA_API SolverError : Error {
  using Error::Error;
  ~SolverError() override;
};

}  // namespace kappa
