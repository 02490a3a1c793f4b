#!/usr/bin/env bash
# The ctest `python`: runs the pytest suite of the module `kappa` against the build tree.
# Usage: run_tests.sh MODULE_DIR PYTHON KAPPA_EXECUTABLE SOURCE_DIR
# Exits 77 (ctest: skipped) with one line saying why where the module was not built or
# pytest / numpy are missing.
set -u
module_dir=$1 python=$2 kappa=$3 source_dir=$4
if [ -z "$module_dir" ] || [ ! -d "$module_dir" ]; then
  echo "python: skipped: the module was not built (KAPPA_PYTHON=OFF, or pybind11 / python3-dev missing)"
  exit 77
fi
if ! "$python" -c "import pytest, numpy" 2>/dev/null; then
  echo "python: skipped: $python cannot import pytest and numpy (Debian: python3-pytest python3-numpy)"
  exit 77
fi
export PYTHONPATH="$module_dir${PYTHONPATH:+:$PYTHONPATH}"
export KAPPA_EXECUTABLE="$kappa"
cd "$source_dir" && exec "$python" -m pytest -q -p no:cacheprovider python/tests
