#!/usr/bin/env bash
# `cleftplate landmarks` and `cleftplate train` as a user runs them.
set -u
cleftplate=$1
source "$(dirname "$0")/common.sh"

# Prediction with the shipped network on a phantom in a random pose.
"$cleftplate" phantom --type uclp --side right --seed 424242 --triangles 60000 --pose random --noise 0.03 \
  -o "$work/scan.stl" --truth "$work/truth.json" >/dev/null
"$cleftplate" landmarks "$work/scan.stl" -o "$work/predicted.json" >"$work/out"; status=$?
expect "landmarks exits 0" '[ $status -eq 0 ]'
expect "the type and side are found" 'grep -q "uclp-right" "$work/out"'
# The landmarks' mean error within 2 mm and every one within 4.5 mm (on held-out phantoms the
# mean is 0.44 mm and the 95th percentile 1.11 mm).
read -r mean worst < <(python3 - "$work/truth.json" "$work/predicted.json" <<'PY'
import json, math, sys
truth = json.load(open(sys.argv[1]))["landmarks"]
pred = json.load(open(sys.argv[2]))
assert pred["cleft"] == {"type": "uclp", "side": "right"}, pred["cleft"]
assert pred["cleft_from"] == "network" and not pred["cross_check"]["contradicts_diagnosis"], pred["cross_check"]
assert isinstance(pred["stage2"]["replaced"], list)
assert set(pred["landmarks"]) == set(truth), (sorted(pred["landmarks"]), sorted(truth))
assert set(pred["stage2"]["landmarks"]) == set(truth), "stage 2's landmarks are kept beside the answer"
errors = [math.dist(truth[k], pred["landmarks"][k]) for k in truth]
print(sum(errors) / len(errors), max(errors))
PY
)
expect "mean landmark error within 2 mm ($mean mm)" 'python3 -c "import sys; sys.exit(0 if float(\"$mean\") < 2 else 1)"'
expect "every landmark within 4.5 mm (worst $worst mm)" 'python3 -c "import sys; sys.exit(0 if float(\"$worst\") < 4.5 else 1)"'

"$cleftplate" landmarks "$work/scan.stl" >"$work/stdout.json"; status=$?
expect "without -o the JSON goes to standard output, the same landmarks" \
  '[ $status -eq 0 ] && python3 -c "import json,sys; a=json.load(open(\"$work/stdout.json\")); b=json.load(open(\"$work/predicted.json\")); sys.exit(0 if a[\"landmarks\"]==b[\"landmarks\"] else 1)"'

# A scan in inches (some lab scanners write them): refused as it is, with the way through named;
# with --units in, the same jaw, its landmarks in inches.
python3 "$(dirname "$0")/scale_stl.py" "$work/scan.stl" "$(python3 -c "print(1 / 25.4)")" "$work/inches.stl"
"$cleftplate" landmarks "$work/inches.stl" -o "$work/inches.json" 2>"$work/err"; status=$?
expect "a jaw in inches is refused, naming --units in" \
  '[ $status -eq 1 ] && grep -q -- "--units in" "$work/err" && [ ! -e "$work/inches.json" ]'
"$cleftplate" landmarks "$work/inches.stl" --units in -o "$work/inches.json" >/dev/null; status=$?
expect "with --units in the jaw is read" '[ $status -eq 0 ]'
python3 - "$work/predicted.json" "$work/inches.json" <<'PY'; status=$?
import json, math, sys
mm, inches = (json.load(open(p)) for p in sys.argv[1:])
assert inches["cleft"] == mm["cleft"], inches["cleft"]
assert set(inches["landmarks"]) == set(mm["landmarks"])
worst = max(math.dist([c * 25.4 for c in inches["landmarks"][k]], mm["landmarks"][k]) for k in mm["landmarks"])
assert worst < 0.05, worst
PY
expect "the same diagnosis, the landmarks in inches within 0.05 mm of the millimetre file's" '[ $status -eq 0 ]'
# Bad inputs: exit 1, one error line, nothing written.
"$cleftplate" landmarks "$work/scan.stl" --network "$work/missing.pt" -o "$work/bad.json" 2>"$work/err"; status=$?
expect "a missing network is refused" '[ $status -eq 1 ] && [ $(grep -c "^error:" "$work/err") -eq 1 ] && [ ! -e "$work/bad.json" ]'
cp "$work/truth.json" "$work/fake.pt"
"$cleftplate" landmarks "$work/scan.stl" --network "$work/fake.pt" -o "$work/bad.json" 2>"$work/err"; status=$?
expect "a file that is not a network is refused" '[ $status -eq 1 ] && grep -q "not a landmark network" "$work/err"'
printf 'solid tiny\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 10 0 0\nvertex 0 10 0\nendloop\nendfacet\nendsolid\n' >"$work/tiny.stl"
"$cleftplate" landmarks "$work/tiny.stl" -o "$work/bad.json" 2>"$work/err"; status=$?
expect "a triangle is not a jaw" '[ $status -eq 1 ] && [ $(grep -c "^error:" "$work/err") -eq 1 ] && [ ! -e "$work/bad.json" ]'

# Training: a tiny run writes weights and a sidecar with the command; a run cut after one epoch
# and resumed gives the very same weights as one that ran through (deterministic for a seed).
tiny="--scans 4 --validation 1 --width 8 --blocks 1 --local-width 8 --local-blocks 1 --min-triangles 8000 --max-triangles 8000"
mkdir -p "$work/a" "$work/b"
"$cleftplate" train -o "$work/a/net.pt" $tiny --epochs 2 >"$work/train.out"; status=$?
expect "train exits 0" '[ $status -eq 0 ]'
expect "train prints an epoch line with the validation error in mm" 'grep -q "^epoch 2/2 .*mm" "$work/train.out"'
expect "the sidecar names the command, the seed and the generator version" \
  'grep -q "\"command\": \"cleftplate train.* --local-width 8 --local-blocks 1" "$work/a/net.json" && grep -q "\"seed\": 1" "$work/a/net.json" && grep -q "phantom_generator_version" "$work/a/net.json"'
"$cleftplate" train -o "$work/b/net.pt" $tiny --epochs 1 >/dev/null
"$cleftplate" train -o "$work/b/net.pt" $tiny --epochs 2 --resume >"$work/resume.out"; status=$?
expect "resume continues after the last finished epoch" '[ $status -eq 0 ] && grep -q "resumed" "$work/resume.out" && grep -q "^epoch 2/2" "$work/resume.out" && ! grep -q "^epoch 1/2" "$work/resume.out"'
expect "interrupted and resumed, the weights are byte for byte those of the uninterrupted run" 'cmp -s "$work/a/net.pt" "$work/b/net.pt"'
cp "$work/a/net.pt" "$work/net.pt"
"$cleftplate" landmarks "$work/scan.stl" --network "$work/net.pt" -o "$work/small.json" >/dev/null 2>&1; status=$?
expect "the weights it wrote load (an untrained network may still fail to find a jaw: exit 0 or 1)" '[ $status -eq 0 ] || [ $status -eq 1 ]'
"$cleftplate" train -o "$work/net.pt" --scans 1 2>"$work/err"; status=$?
expect "one training scan is refused as a usage error" '[ $status -eq 2 ]'

# Fine-tuning the tiny network on a folder of annotated scans (truth files), with phantoms beside
# them: the validation error before and after, and the sidecar says how it was made.
mkdir -p "$work/clinic"
for seed in 1 2 3; do
  "$cleftplate" phantom --type bclp --seed $((600 + seed)) --triangles 8000 --pose random \
    -o "$work/clinic/c$seed.stl" --truth "$work/clinic/c$seed.json" >/dev/null
done
"$cleftplate" train --fine-tune "$work/a/net.pt" --data "$work/clinic" --validation-data "$work/clinic" --mix-phantoms 1 \
  --epochs 1 -o "$work/ft.pt" --min-triangles 8000 --max-triangles 8000 >"$work/ft.out"; status=$?
expect "fine-tuning exits 0 and reports the error before and after" \
  '[ $status -eq 0 ] && grep -q "^before fine-tuning: validation: mean error" "$work/ft.out" && grep -q "^epoch 1/1" "$work/ft.out"'
expect "its sidecar names the start, the data and the error before" \
  'grep -q "\"command\": \"cleftplate train.*--data .*--mix-phantoms 1 --fine-tune" "$work/ft.json" && grep -q "validation_before_fine_tuning" "$work/ft.json"'
"$cleftplate" train --fine-tune "$work/missing.pt" --data "$work/clinic" -o "$work/ft2.pt" 2>"$work/err"; status=$?
expect "fine-tuning from weights that are not there is a usage error" '[ $status -eq 2 ]'

# Conversion of weights trained in the mirrored frame: converted twice it is the same network
# again (byte for byte, written under the same name), the sidecar keeps the training record.
mkdir -p "$work/c" "$work/d"
"$cleftplate" convert-network "$work/a/net.pt" -o "$work/c/net.pt" >/dev/null; status=$?
expect "convert-network exits 0 and keeps the training record in the sidecar" \
  '[ $status -eq 0 ] && grep -q "\"command\": \"cleftplate train" "$work/c/net.json" && grep -q "\"converted\"" "$work/c/net.json"'
expect "the converted weights differ from the trained ones" '! cmp -s "$work/a/net.pt" "$work/c/net.pt"'
"$cleftplate" convert-network "$work/c/net.pt" -o "$work/d/net.pt" >/dev/null
expect "converted back, they are the trained weights again" 'cmp -s "$work/a/net.pt" "$work/d/net.pt"'
"$cleftplate" convert-network "$work/a/net.pt" -o "$work/no-such-folder/net.pt" 2>"$work/err"; status=$?
expect "an output folder that is not there: exit 1, one error line" '[ $status -eq 1 ] && [ $(grep -c "^error:" "$work/err") -eq 1 ] && [ $(wc -l <"$work/err") -eq 1 ]'
"$cleftplate" convert-network "$work/fake.pt" -o "$work/e.pt" 2>"$work/err"; status=$?
expect "a file that is not a network is not converted, nothing written" '[ $status -eq 1 ] && [ ! -e "$work/e.pt" ]'
finish
