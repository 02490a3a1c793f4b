#pragma once
// The small meshes of kappa/test_meshes.h, as test::grid, test::small_meshes, ...
#include <kappa/test_meshes.h>

namespace kappa::test {
using namespace kappa::test_meshes;
}  // namespace kappa::test
