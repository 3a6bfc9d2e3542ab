#!/usr/bin/env bash
# `cleftplate design` with given landmarks, as a user runs it.
set -u
cleftplate=$1
source "$(dirname "$0")/common.sh"
"$cleftplate" phantom --type cp --cast-base --seed 31 --noise 0.05 --pose random --triangles 60000 \
  -o "$work/scan.stl" --truth "$work/truth.json" >/dev/null
"$cleftplate" design "$work/scan.stl" --landmarks "$work/truth.json" -o "$work/out" >"$work/stdout" 2>"$work/progress"; status=$?
expect "design of a printable plate exits 0" '[ $status -eq 0 ]'
expect "it writes plate.stl, report.json and report.html" '[ -s "$work/out/plate.stl" ] && [ -s "$work/out/report.json" ] && [ -s "$work/out/report.html" ]'
expect "progress is reported per stage" '[ $(grep -c "^\[[0-9]/4\]" "$work/progress") -eq 5 ]'
for key in version input cleft landmarks parameters plate timings_s warnings fit_mm thickness_mm self_intersections; do
  expect "report.json has $key" 'grep -q "\"$key\"" "$work/out/report.json"'
done
expect "report.html is self-contained: no script or style loaded from elsewhere" '! grep -qE "<script[^>]* src=|<link[^>]* href=" "$work/out/report.html"'
expect "report.html carries three.js, the 3D view, the fit and thickness maps and still pictures" \
  'grep -q "REVISION" "$work/out/report.html" && grep -q "id=\"report-data\"" "$work/out/report.html" && grep -q "value=\"fit\"" "$work/out/report.html" && grep -q "value=\"thickness\"" "$work/out/report.html" && [ $(grep -o "data:image/png;base64" "$work/out/report.html" | wc -l) -eq 2 ]'
# The page as a browser runs it (Debian's chromium, software WebGL): no script error, a drawn view.
chromium --headless --no-sandbox --enable-unsafe-swiftshader --use-angle=swiftshader --enable-logging=stderr --v=0 \
  --virtual-time-budget=5000 --dump-dom "file://$work/out/report.html" >"$work/dom.html" 2>"$work/console"
expect "report.html runs in a browser without a script error" '[ -s "$work/dom.html" ] && ! grep -q "Uncaught" "$work/console"'
expect "the 3D view drew into its canvas" 'grep -q "<canvas data-engine=\"three.js" "$work/dom.html"'
expect "report.html shows the checks in colour" 'grep -q "class=\"ok\"" "$work/out/report.html"'
expect "the type came from the truth file" 'grep -q "\"type\": \"cp\"" "$work/out/report.json"'
"$cleftplate" check "$work/out/plate.stl" >/dev/null; status=$?
expect "check agrees: the plate is printable" '[ $status -eq 0 ]'
"$cleftplate" design "$work/scan.stl" -o "$work/auto" >/dev/null 2>"$work/progress"; status=$?
expect "without landmarks the network's are used: a plate (exit 0 or 3)" '[ $status -eq 0 ] || [ $status -eq 3 ]'
expect "the network found the type" 'grep -q "\"type\": \"cp\"" "$work/auto/report.json" && grep -q "\"source\": \"network\"" "$work/auto/report.json"'
expect "the landmark stage reports its confidence" 'grep -q "^\[1/4\] landmarks: .*confidence" "$work/progress"'
"$cleftplate" design "$(dirname "$0")/../../assets/demo/shell.stl" -o "$work/none" 2>"$work/err"; status=$?
expect "a hollow sphere is not a jaw: exit 1 and one error line, nothing written" '[ $status -eq 1 ] && [ $(grep -c "^error:" "$work/err") -eq 1 ] && [ ! -e "$work/none" ]'
"$cleftplate" design "$work/scan.stl" --landmarks "$work/truth.json" --nasal-stent -o "$work/stent" 2>"$work/err"; status=$?
expect "a nasal stent on a cleft palate (no cleft of the lip) is refused, nothing written" \
  '[ $status -eq 1 ] && grep -q "uclp, bclp" "$work/err" && [ ! -e "$work/stent" ]'
"$cleftplate" phantom --type uclp --side right --cast-base --seed 33 --pose random --triangles 40000 \
  -o "$work/uclp.stl" --truth "$work/uclp.json" >/dev/null
"$cleftplate" design "$work/uclp.stl" --landmarks "$work/uclp.json" -o "$work/plain" >/dev/null 2>&1
"$cleftplate" design "$work/uclp.stl" --landmarks "$work/uclp.json" --nasal-stent --stent-length 14 -o "$work/stent" \
  >/dev/null 2>"$work/progress"; status=$?
expect "a uclp plate with a nasal stent is printable (exit 0)" '[ $status -eq 0 ]'
expect "the stent is on the cleft side, its parameters in the report" \
  'python3 -c "
import json,sys
r=json.load(open(\"$work/stent/report.json\")); plain=json.load(open(\"$work/plain/report.json\"))
s=r[\"nasal_stent\"]; p=r[\"parameters\"][\"nasal_stent_parameters\"]
gain=r[\"plate\"][\"volume_mm3\"]-plain[\"plate\"][\"volume_mm3\"]
sys.exit(0 if s[\"sides\"]==[\"right\"] and p[\"length_mm\"]==14 and 100<gain<300 and r[\"parameters\"][\"nasal_stent\"] else 1)"'
expect "report.html lists the stent's parameters one by one" 'grep -q "nasal_stent_parameters.length_mm</th><td>14" "$work/stent/report.html"'
"$cleftplate" check "$work/stent/plate.stl" >/dev/null; status=$?
expect "check agrees: the plate with its stent is printable" '[ $status -eq 0 ]'
"$cleftplate" design "$work/uclp.stl" --landmarks "$work/uclp.json" --nasal-stent --stent-diameter 2 -o "$work/thin" 2>"$work/err"; status=$?
expect "a stent thinner than 2.5 mm is refused with the range, nothing written" \
  '[ $status -eq 1 ] && grep -q "2.5" "$work/err" && [ ! -e "$work/thin" ]'
"$cleftplate" design "$work/uclp.stl" --landmarks "$work/uclp.json" --nasal-stent --stent-side left -o "$work/wrong" 2>"$work/err"; status=$?
expect "a uclp stent on the side without the cleft is refused" '[ $status -eq 1 ] && grep -q "cleft" "$work/err"'
"$cleftplate" design "$work/scan.stl" --landmarks "$work/truth.json" --include-premaxilla -o "$work/pm" 2>"$work/err"; status=$?
expect "--include-premaxilla on a cp scan is refused" '[ $status -eq 1 ] && grep -q "bclp" "$work/err"'
"$cleftplate" design "$work/scan.stl" --landmarks "$work/truth.json" --thickness 7 -o "$work/thick" 2>/dev/null; status=$?
expect "an out-of-range thickness is a usage error" '[ $status -eq 2 ]'

# Landmarks as a clinic has them: a CleftMeter point file (the sides from the scan), and a file
# with some landmarks only, which the network completes.
python3 - "$work/uclp.json" "$work/points.txt" "$work/partial.json" <<'PY'
import json, sys
l = json.load(open(sys.argv[1]))["landmarks"]
names = {"I": "incisal", "T": "tuberosity_right", "T'": "tuberosity_left", "C": "canine_left", "C'": "canine_right",
         "P": "cleft_right_medial", "P'": "cleft_right_lateral"}
with open(sys.argv[2], "w") as f:
    f.write("[POINTS]\n" + "".join("%s\t%.6f\t%.6f\t%.6f\n" % ((k,) + tuple(l[v])) for k, v in names.items()))
json.dump({"landmarks": {k: l[k] for k in ("incisal", "tuberosity_left", "tuberosity_right", "canine_left")}},
          open(sys.argv[3], "w"))
PY
"$cleftplate" design "$work/uclp.stl" --landmarks "$work/points.txt" -o "$work/cleftmeter" >/dev/null 2>&1; status=$?
expect "a CleftMeter point file designs the plate of its cleft's side, with the landmarks given" \
  '[ $status -eq 0 ] && python3 -c "
import json,math,sys
r=json.load(open(\"$work/cleftmeter/report.json\")); t=json.load(open(\"$work/uclp.json\"))[\"landmarks\"]
ok=r[\"cleft\"][\"type\"]==\"uclp\" and r[\"cleft\"][\"side\"]==\"right\" and set(r[\"landmark_sources\"].values())=={\"given\"}
ok=ok and all(math.dist(r[\"landmarks\"][k],t[k])<1e-4 for k in t)
sys.exit(0 if ok else 1)"'
"$cleftplate" design "$work/uclp.stl" --landmarks "$work/partial.json" -o "$work/partial" >/dev/null 2>"$work/err"; status=$?
expect "a partial landmark file: the rest from the network, the plate made, the report says which is which" \
  '[ $status -eq 0 ] && grep -q "^warning: landmarks from the network" "$work/err" && python3 -c "
import json,math,sys
r=json.load(open(\"$work/partial/report.json\")); t=json.load(open(\"$work/uclp.json\"))[\"landmarks\"]
s=r[\"landmark_sources\"]
ok=r[\"cleft\"][\"side\"]==\"right\" and sorted(k for k in s if s[k]==\"given\")==[\"canine_left\",\"incisal\",\"tuberosity_left\",\"tuberosity_right\"]
ok=ok and set(s)==set(t) and all(math.dist(r[\"landmarks\"][k],t[k])<2.0 for k in t)
sys.exit(0 if ok else 1)"'
# The shipped weights' plain copy runs without the network's module (libtorch): a design needs it
# only for weights without one. Without the module (an installation that lost it), the network's
# path then says why and what to do instead, and a design from given landmarks and type needs no
# network at all.
CLEFTPLATE_NETWORK_MODULE="$work/missing.so" "$cleftplate" design "$work/scan.stl" -o "$work/without-module" >/dev/null 2>&1; status=$?
expect "the shipped weights design without the module" '[ $status -eq 0 ] && [ -s "$work/without-module/plate.stl" ]'
cp "$(dirname "$0")/../../assets/landmarks/network.pt" "$work/net.pt"
"$cleftplate" export-network "$work/net.pt" >/dev/null 2>&1; status=$?
CLEFTPLATE_NETWORK_MODULE="$work/missing.so" "$cleftplate" landmarks "$work/uclp.stl" --network "$work/net.pt" -o "$work/lm-plain.json" >/dev/null 2>&1
CLEFTPLATE_NETWORK_ENGINE=torch "$cleftplate" landmarks "$work/uclp.stl" --network "$work/net.pt" -o "$work/lm-torch.json" >/dev/null 2>&1
expect "export-network writes a plain copy that finds the landmarks libtorch finds, within 1e-4 mm" '[ $status -eq 0 ] && python3 -c "
import json,math,sys
a=json.load(open(\"$work/lm-plain.json\")); b=json.load(open(\"$work/lm-torch.json\"))
ok=a[\"cleft\"]==b[\"cleft\"] and set(a[\"all_landmarks\"])==set(b[\"all_landmarks\"])
ok=ok and all(math.dist(a[\"all_landmarks\"][k],b[\"all_landmarks\"][k])<1e-4 for k in a[\"all_landmarks\"])
sys.exit(0 if ok else 1)"'
printf 'not plain weights' >"$work/net.pt.plain"
CLEFTPLATE_NETWORK_MODULE="$work/missing.so" "$cleftplate" design "$work/scan.stl" --network "$work/net.pt" -o "$work/nomodule" 2>"$work/err"; status=$?
expect "weights without a plain copy that is one need the module: without it, exit 1 with one error line naming the way through" \
  '[ $status -eq 1 ] && [ $(grep -c "^error:" "$work/err") -eq 1 ] && grep -q "could not be loaded" "$work/err" && grep -q -- "--landmarks" "$work/err" && [ ! -e "$work/nomodule" ]'
printf 'not a shared object' >"$work/broken.so"
CLEFTPLATE_NETWORK_ENGINE=torch CLEFTPLATE_NETWORK_MODULE="$work/broken.so" "$cleftplate" landmarks "$work/scan.stl" -o "$work/lm.json" 2>"$work/err"; status=$?
expect "a broken module is refused with the loader's reason, not a crash" '[ $status -eq 1 ] && grep -q "could not be loaded" "$work/err"'
CLEFTPLATE_NETWORK_MODULE="$work/missing.so" "$cleftplate" design "$work/scan.stl" --landmarks "$work/truth.json" --type cp \
  -o "$work/given" >/dev/null 2>&1; status=$?
expect "given landmarks and type design without the module" '[ $status -eq 0 ] && [ -s "$work/given/plate.stl" ]'
expect "report.json carries the registration's quality report" 'python3 -c "
import json,sys
q=json.load(open(\"$work/out/report.json\"))[\"registration\"]
sys.exit(0 if all(k in q for k in (\"folds\",\"max_stretch\",\"region_coverage\",\"landmark_residuals_mm\",\"landmarks_set_aside\")) and q[\"region_coverage\"][\"ridge\"]>0.8 else 1)"'
# A cast of the second jaw family, whose cleft sits at the midline (the incisal point on the
# cleft's edge) and whose lesser segment stands high: the plate's shell folds, and it is made as
# a volume instead. It must still be printable.
"$cleftplate" phantom --family sculpted --type uclp --side left --cast-base --seed 21 --triangles 60000 --pose random \
  -o "$work/sculpted.stl" --truth "$work/sculpted.json" >/dev/null
"$cleftplate" design "$work/sculpted.stl" --landmarks "$work/sculpted.json" -o "$work/sculpted" >/dev/null 2>"$work/progress"; status=$?
expect "a sculpted cast with its true landmarks gives a printable plate (exit 0)" '[ $status -eq 0 ]'
expect "the report says the incisal point was set aside and how the plate was made" 'python3 -c "
import json,sys
r=json.load(open(\"$work/sculpted/report.json\"))
aside=[a[\"landmark\"] for a in r[\"registration\"][\"landmarks_set_aside\"]]
sys.exit(0 if aside==[\"incisal\"] and r[\"plate\"][\"construction\"] in (\"shell\",\"volume\") and r[\"plate\"][\"printable\"] else 1)"'
"$cleftplate" check "$work/sculpted/plate.stl" >/dev/null; status=$?
expect "check agrees: that plate is printable" '[ $status -eq 0 ]'
"$cleftplate" check "$work/sculpted/plate.stl" --json >"$work/sculpted-check.json"
expect "the report counts the holes through the plate as check counts them on plate.stl, with a warning where there are any" 'python3 -c "
import json,sys
r=json.load(open(\"$work/sculpted/report.json\")); c=json.load(open(\"$work/sculpted-check.json\"))
n=r[\"plate\"][\"holes_through\"][\"count\"]
warned=any(\"through it\" in w for w in r[\"warnings\"])
sys.exit(0 if c[\"holes_through\"]==n and warned==(n is not None and n>0) else 1)"'
# Its textured surface has hollows tighter than the plate's thickness: blocked out by default,
# followed when asked.
"$cleftplate" design "$work/sculpted.stl" --landmarks "$work/sculpted.json" --follow-hollows -o "$work/hollows" >/dev/null 2>&1; status=$?
expect "--follow-hollows designs, and the reports say which plate bridged hollows" '[ $status -eq 0 ] && python3 -c "
import json,sys
b=json.load(open(\"$work/sculpted/report.json\")); f=json.load(open(\"$work/hollows/report.json\"))
ok=b[\"parameters\"][\"block_out_hollows\"] and not f[\"parameters\"][\"block_out_hollows\"]
ok=ok and b[\"plate\"][\"blocked_out\"][\"area_mm2\"]>1 and 0.1<b[\"plate\"][\"blocked_out\"][\"max_mm\"]<=2
ok=ok and f[\"plate\"][\"blocked_out\"][\"area_mm2\"]==0 and f[\"plate\"][\"blocked_out\"][\"max_mm\"]==0
sys.exit(0 if ok else 1)"'
finish
