#pragma once
#include <kappa/export.h>
namespace kappa {
// The project version, e.g. "0.1.0".
KAPPA_API const char* version();
}  // namespace kappa
