#!/usr/bin/env bash
# Throughput of `kappa batch` (docs/batch.md, "Measured"): jobs per hour over the public
# test meshes with --jobs 1 and --jobs 2, the overhead per job, and the same batch through
# Slurm when a controller answers (or scripts/slurm-localhost.sh can start one, as root).
#
#   scripts/bench-batch.sh KAPPA DATA OUTDIR [ITERATIONS]
#
# KAPPA: the kappa executable; DATA: the test-mesh folder (../shared/data from the project
# root: quad/, open/, features/); OUTDIR: a scratch folder; ITERATIONS: the cap per job
# (default 5, to keep the whole run to minutes). Jobs: quad/* with class planar, open/*
# with minimal, features/* with denoise; meshes over 30000 vertices are skipped (listed).
# Needs python3 (counting vertices, reading the summaries).
set -euo pipefail
kappa=${1:?usage: bench-batch.sh KAPPA DATA OUTDIR [ITERATIONS]}
data=${2:?usage: bench-batch.sh KAPPA DATA OUTDIR [ITERATIONS]}
out=${3:?usage: bench-batch.sh KAPPA DATA OUTDIR [ITERATIONS]}
iterations=${4:-5}
kappa=$(readlink -f "$kappa")
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
out=$(readlink -f "$out")

# The manifest: one job per mesh of at most 30000 vertices.
python3 - "$data" "$out/manifest.jsonl" <<'EOF'
import json, os, struct, sys
data, manifest = sys.argv[1:3]
def vertices(path):
    if path.endswith(".obj"):
        return sum(1 for l in open(path, errors="replace") if l.startswith("v "))
    raw = open(path, "rb").read()
    first = raw.split(b"\n", 1)[0]
    if b"BINARY" in first:  # OFF BINARY: int32 counts after the header line, either byte order
        word = raw[len(first) + 1:len(first) + 5]
        return min(struct.unpack("<i", word)[0], struct.unpack(">i", word)[0], key=lambda n: (n <= 0, n))
    tokens = [t for l in raw.decode(errors="replace").splitlines()[:50] for t in l.split("#")[0].split()]
    return next(int(t) for t in tokens if t.isdigit())
jobs, skipped = [], []
for folder, cls in (("quad", "planar"), ("open", "minimal"), ("features", "denoise")):
    for f in sorted(os.listdir(os.path.join(data, folder))):
        p = os.path.abspath(os.path.join(data, folder, f))
        n = vertices(p)
        if n > 30000: skipped.append(f"{folder}/{f} ({n} vertices)"); continue
        jobs.append({"mesh": p, "class": cls, "name": f"{folder}-{os.path.splitext(f)[0]}"})
with open(manifest, "w") as m:
    for j in jobs: m.write(json.dumps(j) + "\n")
print(f"bench-batch: {len(jobs)} jobs; skipped (over 30000 vertices): {', '.join(skipped) or 'none'}")
EOF

now() { date +%s.%N; }
summary() {  # OUTDIR SECONDS LABEL
  python3 - "$1/batch.json" "$2" "$3" <<'EOF'
import json, sys
doc = json.load(open(sys.argv[1])); wall = float(sys.argv[2])
jobs = doc["jobs"]; n = len(jobs)
opt = sum(j.get("time", 0) for j in jobs)
counts = ", ".join(f"{v} {k}" for k, v in doc["counts"].items())
print(f"{sys.argv[3]}: {n} jobs in {wall:.1f} s = {3600 * n / wall:.0f} jobs/hour ({counts}; "
      f"sum of job times {opt:.1f} s)")
EOF
}

for j in 1 2; do
  rm -rf "$out/jobs$j"
  t0=$(now)
  "$kappa" batch "$out/manifest.jsonl" -o "$out/jobs$j" --iterations "$iterations" --jobs "$j" >"$out/jobs$j.log" 2>&1 || true
  summary "$out/jobs$j" "$(echo "$(now) - $t0" | bc)" "--jobs $j"
done

# Overhead per job: ten copies of a tiny mesh, one iteration each, one at a time; the
# batch's wall time per job against the optimiser's own time (history "seconds").
tiny=$out/tiny
rm -rf "$tiny" && mkdir -p "$tiny/meshes"
"$kappa" gen cylinder --radius 1 --height 1 --segments 12 --rings 6 --perturb 0.02 --seed 1 -o "$tiny/meshes/t.obj" >/dev/null
for k in 1 2 3 4 5 6 7 8 9; do cp "$tiny/meshes/t.obj" "$tiny/meshes/t$k.obj"; done
for gate in on off; do
  budget=(); [ "$gate" = off ] && budget=(--memory-budget off)
  t0=$(now)
  "$kappa" batch --class minimal --iterations 1 -o "$tiny/out-$gate" "$tiny/meshes" --jobs 1 "${budget[@]}" >/dev/null 2>&1
  wall=$(echo "$(now) - $t0" | bc)
  python3 - "$tiny/out-$gate" "$wall" "$gate" <<'EOF'
import json, os, sys
out, wall, gate = sys.argv[1], float(sys.argv[2]), sys.argv[3]
jobs = json.load(open(os.path.join(out, "batch.json")))["jobs"]
opt = [json.load(open(os.path.join(out, j["outputs"]["history"])))["seconds"] for j in jobs]
child = [j["time"] for j in jobs]
n = len(jobs)
print(f"overhead (memory gate {gate}): {n} one-iteration jobs of 72 vertices in {wall:.2f} s: "
      f"{wall / n:.3f} s per job, of which the child process {sum(child) / n:.3f} s and its optimisation "
      f"{sum(opt) / n:.4f} s")
EOF
done

# Slurm: the same manifest as an array of 2 tasks (--submit), timed from submission to
# the collecting job's end.
if ! scontrol ping >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && [ -x "$here/slurm-localhost.sh" ]; then "$here/slurm-localhost.sh" start >/dev/null || true; fi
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
