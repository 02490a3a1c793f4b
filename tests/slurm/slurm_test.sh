#!/usr/bin/env bash
# Issue 14 item 5, for real: `kappa batch --slurm --array-size 3 --submit` on a single-node
# Slurm on localhost (scripts/slurm-localhost.sh), then the merged summary is checked
# (tests/slurm/check_summary.cmake). Exits 77 (ctest: skipped) where Slurm cannot start.
#
#   slurm_test.sh KAPPA SOURCE_DIR WORK_DIR CMAKE
set -uo pipefail
kappa=$1 src=$2 work=$3 cmake=$4
cluster="$src/scripts/slurm-localhost.sh"
timeout_s=${KAPPA_SLURM_TEST_TIMEOUT:-150}

skip() { echo "SKIP: $* (the Slurm test needs root and the Debian packages slurmctld slurmd slurm-client munge)"; exit 77; }
fail() {
  echo "FAIL: $*"
  for f in "$work"/submit.log "$work"/out/slurm-*.out; do
    [ -f "$f" ] && { echo "--- $f"; tail -n 20 "$f"; }
  done
  for f in "${KAPPA_SLURM_DIR:-/tmp/kappa-slurm}"/log/*.log; do
    [ -f "$f" ] && { echo "--- $f"; tail -n 10 "$f"; }
  done
  exit 1
}

[ "$(id -u)" -eq 0 ] || skip "not root"
for c in sbatch squeue scontrol sinfo /usr/sbin/slurmctld /usr/sbin/slurmd /usr/sbin/munged; do
  command -v "$c" >/dev/null 2>&1 || skip "$c not installed"
done

started=0
"$cluster" start
case $? in
  0) started=1 ;;
  2) echo "slurm test: using the Slurm already running" ;;
  *) skip "the localhost Slurm did not start" ;;
esac
cleanup() { [ "$started" -eq 1 ] && "$cluster" stop; }
trap cleanup EXIT

rm -rf "$work"
mkdir -p "$work/meshes" || fail "cannot create $work"
cd "$work" || fail "cannot enter $work"
# Six small cylinders of different sizes (and so different records).
for i in 0 1 2 3 4 5; do
  "$kappa" gen cylinder --radius 1 --height 1 --segments $((10 + 2 * i)) --rings $((6 + i)) --perturb 0.03 \
    --seed $((i + 1)) -o "meshes/c$i.obj" >/dev/null || fail "kappa gen cylinder $i"
done

"$kappa" batch --class minimal --iterations 30 -o out meshes --slurm --array-size 3 --submit >submit.log 2>&1 \
  || fail "kappa batch --submit exited $?"
cat submit.log
array_id=$(sed -n 's/.*submitted array job \([0-9]*\).*/\1/p' submit.log)
collect_id=$(sed -n 's/.*submitted collecting job \([0-9]*\).*/\1/p' submit.log)
[ -n "$array_id" ] && [ -n "$collect_id" ] || fail "no job ids in the output of kappa batch --submit"
grep -q -- '--array=0-2' out/batch.sbatch || fail "batch.sbatch has no --array=0-2"

# Wait until neither the array nor the collecting job is queued or running.
t0=$(date +%s)
while [ -n "$(squeue -h -j "$array_id,$collect_id" 2>/dev/null)" ]; do
  [ $(( $(date +%s) - t0 )) -lt "$timeout_s" ] || { squeue; scancel "$array_id" "$collect_id"; fail "jobs still queued after $timeout_s s"; }
  sleep 1
done
echo "slurm test: array $array_id and collecting job $collect_id ended after $(( $(date +%s) - t0 )) s"

# Exit statuses as Slurm saw them (kept for MinJobAge after the end; no accounting needed).
for id in "$collect_id" "$array_id"; do
  codes=$(scontrol -o show job "$id" 2>/dev/null | sed -n 's/.* ExitCode=\([0-9:]*\).*/\1/p' | sort -u | tr '\n' ' ')
  echo "slurm test: job $id exit codes: $codes"
  [ "$codes" = "0:0 " ] || fail "job $id ended with exit codes '$codes'"
done
for t in 0 1 2; do
  f=$(ls out/slurm-"${array_id}"_$t.out 2>/dev/null) || fail "no log of array task $t"
  grep -q "share $t/3" "$f" || fail "array task $t did not run share $t/3"
done

"$cmake" -DOUT="$work/out" -DJOBS=6 -DSHARDS=3 -P "$src/tests/slurm/check_summary.cmake" || fail "the merged summary"
echo "slurm test: passed"
