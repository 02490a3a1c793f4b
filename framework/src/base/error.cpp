// Key functions of the exception classes (see error.h).
#include <kappa/error.h>

namespace kappa {
Error::~Error() = default;
InputError::~InputError() = default;
RecipeError::~RecipeError() = default;
MissingBlockError::~MissingBlockError() = default;
PluginError::~PluginError() = default;
SolverError::~SolverError() = default;
}  // namespace kappa
