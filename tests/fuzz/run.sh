#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/CMakeLists.txt) with clang and runs each for
# FUZZ_SECONDS (default 60) with the limits of .ci/run: -rss_limit_mb=2048, -timeout=10.
# Seeds: tests/fuzz/seeds/<target>/, docs/recipes/*.json for the recipe target, and the
# small files (< 200 KB) of ../shared/data when it exists beside the project (skipped
# otherwise). Exit 1 on any crash, leak, timeout or out-of-memory; the input that caused
# it is left in build/fuzz/findings/<target>/ (libFuzzer's crash-*, leak-*, timeout-*).
# Usage: tests/fuzz/run.sh [target ...]   (default: obj off ply recipe validate)
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${FUZZ_BUILD_DIR:-$root/build/fuzz}"
seconds="${FUZZ_SECONDS:-60}"
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(obj off ply recipe validate)
CC=clang CXX=clang++ cmake -S "$root/tests/fuzz" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$build" -j "${FUZZ_JOBS:-2}" --target $(printf 'fuzz_%s ' "${targets[@]}")
shared="$root/../shared/data"
status=0
for t in "${targets[@]}"; do
  corpus="$build/corpus/$t"
  findings="$build/findings/$t"
  mkdir -p "$corpus" "$findings"
  cp "$root/tests/fuzz/seeds/$t/"* "$corpus/" 2>/dev/null || true
  case "$t" in
    recipe) cp "$root"/docs/recipes/*.json "$corpus/" ;;
    obj | off | ply)
      if [ -d "$shared" ]; then
        find "$shared" -type f -iname "*.$t" -size -200k -exec cp {} "$corpus/" \; 2>/dev/null || true
      else
        echo "fuzz: ../shared/data not found; $t seeds are the repository's own"
      fi ;;
  esac
  log="$build/fuzz_$t.log"
  echo "fuzz: $t for ${seconds} s ($(ls "$corpus" | wc -l) seeds)"
  if (cd "$findings" && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
        "$build/fuzz_$t" "$corpus" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
        -print_final_stats=1 >"$log" 2>&1); then
    echo "fuzz: $t: $(grep -m1 'stat::number_of_executed_units' "$log" | awk '{print $2}') inputs, no finding"
  else
    echo "fuzz: $t: FINDING (log $log, inputs in $findings):"
    grep -E "ERROR|SUMMARY|Test unit written" "$log" | head -5
    status=1
  fi
done
exit $status
