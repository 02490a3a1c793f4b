#!/usr/bin/env bash
# Memory and time per iteration against mesh size, for each surface class (docs/scaling.md).
#
#   scripts/scaling.sh KAPPA OUTDIR [SIZES] [CLASSES]
#
# KAPPA: the kappa executable; OUTDIR: a scratch folder (meshes, histories, scaling.csv).
# SIZES: segments x rings of the generated cylinders (radius 1, height 1, normal
# perturbation 0.02, seed 1), default "70x36 142x71 284x141" (about 2.5k, 10k, 40k
# vertices); CLASSES: default the seven of docs/scaling.md. Class planar runs on the quad
# version of each cylinder (`kappa gen --quad`), the others on triangles.
#
# Each run is `kappa optimize --iterations 3` under `/usr/bin/time -v` (peak RSS of the
# process); the time per iteration is the mean of the history's iterations[].time.total.
# Three iterations measure the cost, not the result, so the target check is off
# (`stop.require_improvement=false`: a run cut short before its target improves would
# otherwise exit 8 and write no history).
# Prints the table and writes OUTDIR/scaling.csv; then fits time and memory against |V|
# (a least-squares line in log-log) per class. Needs python3 for reading the histories.
set -euo pipefail
kappa=${1:?usage: scaling.sh KAPPA OUTDIR [SIZES] [CLASSES]}
out=${2:?usage: scaling.sh KAPPA OUTDIR [SIZES] [CLASSES]}
sizes=${3:-70x36 142x71 284x141}
classes=${4:-minimal cmc willmore total-curvature total-absolute-curvature developable planar}
mkdir -p "$out"
csv=$out/scaling.csv
echo "class,vertices,faces,rows,solver,factor_nnz,factor_estimate_mib,setup_s,per_iteration_s,iterations,peak_rss_mib,wall_s" >"$csv"
for size in $sizes; do
  s=${size%x*} r=${size#*x}
  for kind in tri quad; do
    flag=""; [ "$kind" = quad ] && flag=--quad
    "$kappa" gen cylinder --radius 1 --height 1 --segments "$s" --rings "$r" --perturb 0.02 --seed 1 $flag \
      -o "$out/cyl-$size-$kind.obj" >/dev/null
  done
done
for cls in $classes; do
  for size in $sizes; do
    kind=tri; [ "$cls" = planar ] && kind=quad
    base=$out/$cls-$size
    /usr/bin/time -v -o "$base.time" "$kappa" optimize "$out/cyl-$size-$kind.obj" --class "$cls" --iterations 3 \
      --set stop.require_improvement=false --quiet -o "$base.obj" --history "$base.json" >"$base.log" 2>&1 ||
      { echo "scaling: $cls $size: exit $? ($(tail -n 1 "$base.log"))" >&2; continue; }
    python3 - "$cls" "$base.json" "$base.time" >>"$csv" <<'EOF'
import json, re, sys
cls, hist, timef = sys.argv[1:4]
t = open(timef).read()
rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", t).group(1)) / 1024
m = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", t).group(1).split(":")
wall = sum(float(x) * 60 ** i for i, x in enumerate(reversed(m)))
h = json.load(open(hist))
it = h["iterations"]
per = sum(i["time"]["total"] for i in it) / len(it) if it else float("nan")
s = h["solver"]
print(f'{cls},{h["mesh"]["vertices"]},{h["mesh"]["faces"]},{h["problem"]["rows"]},{s["name"]},{s.get("factor_nnz", 0)},'
      f'{s.get("factor_estimate_mib", 0):.1f},{h["setup_seconds"]:.3f},{per:.4f},{len(it)},{rss:.0f},{wall:.1f}')
EOF
    tail -n 1 "$csv"
  done
done
python3 - "$csv" <<'EOF'
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
def fit(xs, ys):
    lx = [math.log(x) for x in xs]; ly = [math.log(y) for y in ys]
    n = len(lx); mx = sum(lx) / n; my = sum(ly) / n
    b = sum((a - mx) * (c - my) for a, c in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)
    return b, math.exp(my - b * mx)
print("\nclass: time per iteration ~ |V|^p, peak RSS ~ |V|^q (log-log fit over the sizes)")
for cls in dict.fromkeys(r["class"] for r in rows):
    rs = [r for r in rows if r["class"] == cls]
    if len(rs) < 2: continue
    v = [float(r["vertices"]) for r in rs]
    p, _ = fit(v, [float(r["per_iteration_s"]) for r in rs])
    q, _ = fit(v, [float(r["peak_rss_mib"]) for r in rs])
    print(f"{cls}: p = {p:.2f}, q = {q:.2f}")
EOF
