#!/usr/bin/env bash
# Fine-tuning on a clinic's reviewed cases, measured on jaws the shipped network was not trained
# on: 40 phantoms warped smoothly and at random (bench/warp_scan.py: anisotropic scale, a bent
# arch, undulation) stand for the clinic's scans with their reviewed landmarks. The shipped
# network is fine-tuned on 20 of them beside 20 phantoms, and the other 20 are held out: the
# training prints their error before and after. Then both networks on 50 unwarped held-out
# phantoms, to see that nothing was forgotten.
#
#   bash bench/fine_tune_warps.sh [OUTDIR] [EPOCHS] [LEARNING_RATE] [PHANTOMS]   (build/release first;
#                                                                                 the data are made once)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-build/fine-tune-warps}
epochs=${2:-8}
rate=${3:-0.0005}
phantoms=${4:-20}
cleftplate=build/release/cleftplate
mkdir -p "$out/raw" "$out/train" "$out/held-out"
types=(uclp bclp cp prs)
for i in $(seq 0 39); do
  [ -s "$out/held-out/case39.json" ] && break
  type=${types[$((i % 4))]}
  side=()
  [ "$type" = uclp ] && side=(--side "$( [ $((i % 8)) -lt 4 ] && echo left || echo right)")
  base=()
  [ $((i % 3)) -eq 0 ] && base=(--cast-base)
  "$cleftplate" phantom --type "$type" "${side[@]}" "${base[@]}" --seed $((800000000 + i)) --pose random --noise 0.03 \
    --triangles 60000 -o "$out/raw/$i.stl" --truth "$out/raw/$i.json" >/dev/null
  dir=$([ "$i" -lt 20 ] && echo train || echo held-out)
  python3 bench/warp_scan.py "$out/raw/$i.stl" "$out/raw/$i.json" "$i" "$out/$dir/case$i.stl" "$out/$dir/case$i.json"
done
"$cleftplate" train --fine-tune assets/landmarks/network.pt --data "$out/train" --validation-data "$out/held-out" \
  --mix-phantoms "$phantoms" --epochs "$epochs" --learning-rate "$rate" --halving 4 --seed 3 -o "$out/fine-tuned.pt" \
  | tee "$out/train.log"
echo "unwarped held-out phantoms, shipped network:"
build/release/bench/landmark_accuracy --scans 50 | grep -E "type\+side|\| all"
echo "unwarped held-out phantoms, fine-tuned network:"
build/release/bench/landmark_accuracy --scans 50 --network "$out/fine-tuned.pt" | grep -E "type\+side|\| all"
# Per held-out case, both networks: the mean landmark error (mm) and the type, then the median and
# the mean over the cases.
for net in assets/landmarks/network.pt "$out/fine-tuned.pt"; do
  for json in "$out"/held-out/*.json; do
    "$cleftplate" landmarks "${json%.json}.stl" --network "$net" -o "$out/predicted-$(basename "$json")" >/dev/null 2>&1 \
      || echo '{"landmarks": {}}' >"$out/predicted-$(basename "$json")"
  done
  python3 - "$out" "$net" <<'PY'
import glob, json, math, statistics, sys
out, net = sys.argv[1:3]
errors, right = [], 0
for truth_path in sorted(glob.glob(out + "/held-out/*.json")):
    truth = json.load(open(truth_path))
    p = json.load(open(out + "/predicted-" + truth_path.split("/")[-1]))
    e = [math.dist(p["landmarks"][k], v) for k, v in truth["landmarks"].items() if k in p["landmarks"]]
    errors.append(sum(e) / len(e) if e else float("inf"))
    right += p.get("cleft") == {"type": truth["cleft"]["type"], "side": truth["cleft"]["side"] or "none"}
print("%s: per-case mean error median %.2f mm, mean %.2f mm, worst %.2f mm; type+side %d/%d" %
      (net, statistics.median(errors), sum(errors) / len(errors), max(errors), right, len(errors)))
PY
done
