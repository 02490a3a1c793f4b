#pragma once
// KAPPA_API marks what libkappa (and libkappa_report) export: the public classes and
// functions of the headers in include/kappa/. Everything else is built with hidden
// visibility (CXX_VISIBILITY_PRESET hidden, VISIBILITY_INLINES_HIDDEN), so the
// instantiations of CGAL, nlohmann/json, fmt, Eigen and TBB templates inside the library
// are not part of the ABI a plugin binds to (docs/plugins.md, "ABI policy"). With GCC and
// Clang on ELF the same attribute serves the library and its users.
#if defined(__GNUC__) || defined(__clang__)
#define KAPPA_API __attribute__((visibility("default")))
#else
#define KAPPA_API
#endif
