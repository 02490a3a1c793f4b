#pragma once
// Meshes outside the repository (kappa's ../shared/data, SOURCES.md there), by path relative
// to KAPPA_SHARED_DATA_DIR (a compile definition of kappa_add_test; empty out of tree unless
// the plugin's build sets it). A test that needs them is declared with the decorator
//
//   TEST_CASE("minimal: the shared hemisphere ..." * kappa::test::needs_shared("open/hemisphere.off"))
//
// so that where the file is absent doctest reports the case as skipped (its "skipped" count),
// never as passed. A case that loops over several files needs the folder and reports each
// absent file with MESSAGE.
#include <doctest/doctest.h>

#include <filesystem>
#include <string>
#include <string_view>

#ifndef KAPPA_SHARED_DATA_DIR
#define KAPPA_SHARED_DATA_DIR ""
#endif

namespace kappa::test {

inline std::string shared_data(const std::string& relative) {
  return std::string(KAPPA_SHARED_DATA_DIR) + "/" + relative;
}
inline bool have_shared_data(const std::string& relative) {
  return !std::string_view(KAPPA_SHARED_DATA_DIR).empty() && std::filesystem::exists(shared_data(relative));
}
// doctest decorator: skip the case unless ../shared/data/RELATIVE exists ("" = the folder).
inline doctest::skip needs_shared(const std::string& relative) {
  return doctest::skip(!have_shared_data(relative));
}

}  // namespace kappa::test
