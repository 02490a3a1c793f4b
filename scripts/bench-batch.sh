#!/usr/bin/env bash
# Throughput of `kappa batch` (docs/batch.md, "Measured"): `kappa bench batch` (jobs per
# hour over the test meshes with --jobs 1 and --jobs 2, the overhead per job), then the same
# batch through Slurm when a controller answers (or scripts/slurm-localhost.sh can start
# one, as root; it is stopped again afterwards).
#
#   scripts/bench-batch.sh KAPPA DATA OUTDIR [ITERATIONS]
#
# KAPPA: the kappa executable; DATA: the test-mesh folder (../shared/data from the project
# root: quad/, open/, features/); OUTDIR: a scratch folder; ITERATIONS: the cap per job
# (default 5, to keep the whole run to minutes). Jobs: quad/* with class planar, open/*
# with minimal, features/* with denoise; meshes over 30000 vertices are skipped (listed).
# Needs python3 (reading the Slurm run's summary) and bc.
set -euo pipefail
kappa=${1:?usage: bench-batch.sh KAPPA DATA OUTDIR [ITERATIONS]}
data=${2:?usage: bench-batch.sh KAPPA DATA OUTDIR [ITERATIONS]}
out=${3:?usage: bench-batch.sh KAPPA DATA OUTDIR [ITERATIONS]}
iterations=${4:-5}
kappa=$(readlink -f "$kappa")
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
out=$(readlink -f "$out")

# Locally: `kappa bench batch` writes OUTDIR/manifest.jsonl (every mesh of quad/, open/ and
# features/ up to 30000 vertices), times it with --jobs 1 and 2, and the overhead per job.
"$kappa" bench batch --data "$data" --out "$out" --iterations "$iterations" --jobs 1,2

now() { date +%s.%N; }
summary() {  # OUTDIR SECONDS LABEL
  python3 - "$1/batch.json" "$2" "$3" <<'EOF'
import json, sys
doc = json.load(open(sys.argv[1])); wall = float(sys.argv[2])
jobs = doc["jobs"]; n = len(jobs)
opt = sum(j.get("time", 0) for j in jobs)
counts = ", ".join(f"{v} {k}" for k, v in doc["counts"].items())
print(f"{sys.argv[3]}: {n} jobs in {wall:.1f} s = {3600 * n / wall:.0f} jobs/hour ({counts}; "
      f"sum of the jobs' times {opt:.1f} s)")
EOF
}

# Slurm: the same manifest as an array of 2 tasks (--submit), timed from submission to
# the collecting job's end.
started=""
if ! scontrol ping >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && [ -x "$here/slurm-localhost.sh" ] && "$here/slurm-localhost.sh" start >/dev/null; then
    started=yes
  fi
fi
if scontrol ping >/dev/null 2>&1; then
  rm -rf "$out/slurm"
  t0=$(now)
  sub=$("$kappa" batch "$out/manifest.jsonl" -o "$out/slurm" --iterations "$iterations" --slurm --array-size 2 --submit)
  ids=$(echo "$sub" | sed -n 's/.*submitted \(array\|collecting\) job \([0-9]*\).*/\2/p' | tr '\n' ',')
  while squeue -h -j "${ids%,}" 2>/dev/null | grep -q .; do sleep 1; done
  summary "$out/slurm" "$(echo "$(now) - $t0" | bc)" "slurm, 2 array tasks of 1 CPU"
else
  echo "slurm: no controller answers (scontrol ping) and none could be started; skipped"
fi
[ -n "$started" ] && "$here/slurm-localhost.sh" stop >/dev/null
exit 0
