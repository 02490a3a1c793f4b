# kappa_unity_build(TARGET [BATCH n]): compile TARGET's sources as unity batches of n files
# (default KAPPA_UNITY_BATCH_SIZE) when KAPPA_UNITY_BUILD is ON (the root CMakeLists.txt).
# The files of one batch share one translation unit, in the order of the target's source
# list: names at namespace scope of a .cpp (anonymous namespaces, `static` functions, macros,
# using-declarations) must not clash within the target. Mark a file that cannot share a
# translation unit with the source property SKIP_UNITY_BUILD_INCLUSION.
include_guard(GLOBAL)

function(kappa_unity_build target)
  cmake_parse_arguments(ARG "" "BATCH" "" ${ARGN})
  if(NOT KAPPA_UNITY_BUILD)
    return()
  endif()
  if(NOT ARG_BATCH)
    set(ARG_BATCH ${KAPPA_UNITY_BATCH_SIZE})
  endif()
  set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${ARG_BATCH})
endfunction()
