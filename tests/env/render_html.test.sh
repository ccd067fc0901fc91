#!/usr/bin/env bash
# navenv-render's HTML animation in a real browser (Debian's chromium, headless): the page loads
# with no console error, plays to the last step, and a screenshot at step K shows the car where
# line K of the trajectory puts it (and not where it is at step 0).
# Usage: render_html.test.sh BIN_DIR SOURCE_DIR. Exits 77 (skipped) without chromium.
set -euo pipefail
bin=$1
src=$2
browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "SKIP: no chromium on PATH (scripts/bootstrap.sh installs it)"
  exit 77
fi
tmp=$(mktemp -d)
trap "rm -rf $tmp" EXIT
"$bin/navenv-eval" --policy "$src/agent/policies/ppo-safety.json" --dataset "$src/datasets/safety.json" \
  --split val --trajectories "$tmp/tr" > /dev/null
traj=$tmp/tr/val_task003.jsonl
"$bin/navenv-render" --dataset "$src/datasets/safety.json" --split val --task 3 --trajectory "$traj" \
  --fps 200 -o "$tmp/page.html" > /dev/null
last=$(( $(wc -l < "$traj") - 1 ))
mid=$(( last / 2 ))
# A fresh profile per call; root needs --no-sandbox. Virtual time runs the page's timers at once.
chrome() {
  "$browser" --headless=new --no-sandbox --disable-gpu --no-first-run --hide-scrollbars \
    --user-data-dir="$tmp/profile-$RANDOM" --enable-logging=stderr --v=0 "$@"
}
chrome --virtual-time-budget=60000 --dump-dom "file://$tmp/page.html" > "$tmp/dom.html" 2> "$tmp/console.txt"
if grep -F ":CONSOLE" "$tmp/console.txt"; then echo "the page wrote to the console"; exit 1; fi
body=$(grep -o '<body[^>]*>' "$tmp/dom.html")
echo "$body"
case "$body" in *data-error*) echo "script error"; exit 1 ;; esac
grep -q "data-done=\"1\"" <<< "$body" || { echo "playback did not reach the end"; exit 1; }
grep -q "data-step=\"$last\"" <<< "$body" || { echo "last shown step is not $last"; exit 1; }
grep -q "data-steps=\"$last\"" <<< "$body" || { echo "data-steps is not $last"; exit 1; }
for k in 0 "$mid"; do
  chrome --window-size=1400,900 --virtual-time-budget=2000 --screenshot="$tmp/step$k.png" \
    "file://$tmp/page.html#step=$k" > /dev/null 2>&1
done
/usr/bin/python3 - "$tmp" "$traj" "$mid" "$src/agent/policies/ppo-safety.json" <<'PY'
import json, math, re, sys
import matplotlib.image as mpimg
import numpy as np
tmp, traj, k, policy = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
svg = re.search(r"<svg[^>]*>", open(f"{tmp}/page.html").read()).group(0)
t = {a: float(re.search(f'data-{a}="([^"]+)"', svg).group(1)) for a in ("xmin", "ymax", "scale", "left", "top")}
vehicle = json.load(open(policy))["meta"]["env_config"]["vehicle"]
off = 0.5 * vehicle["length"] - vehicle["rear_overhang"]  # rear axle to body centre
lines = [json.loads(l) for l in open(traj).read().splitlines()]
def body_centre(s):
    return s["x"] + off * math.cos(s["theta"]), s["y"] + off * math.sin(s["theta"])
def to_svg(x, y):
    return t["left"] + (x - t["xmin"]) * t["scale"], t["top"] + (t["ymax"] - y) * t["scale"]
def load(name):
    return mpimg.imread(f"{tmp}/{name}")[:, :, :3] * 255
def is_car(p):  # the animated car's fill, #9467bd (a colour nothing else on the page has)
    return all(abs(p[i] - c) < 12 for i, c in enumerate((0x94, 0x67, 0xbd)))
a, b = load(f"step{k}.png"), load("step0.png")
# Where the SVG sits on the page: the start car (#2ca02c at 0.35 over the plot's #fafafa) is drawn
# at the first line's pose; its centroid on the screenshot against its SVG position gives the shift.
green = np.argwhere(np.all(np.abs(a - (177.9, 218.5, 177.9)) < 2, axis=2))  # not the legend's, over white
assert len(green) > 100, f"start car not found ({len(green)} pixels)"
sx, sy = to_svg(*body_centre(lines[0]))
oy, ox = green.mean(axis=0) - (sy, sx)
cx, cy = body_centre(lines[k])
px, py = to_svg(cx, cy)
px, py = px + ox, py + oy
x, y = int(round(px)), int(round(py))
print(f"SVG at ({ox:.1f}, {oy:.1f}) px on the page; step {k}: body centre ({cx:.2f}, {cy:.2f}) m "
      f"-> pixel ({x}, {y}): colour {a[y, x]}, at step 0 {b[y, x]}")
assert is_car(a[y, x]), "no car at the trajectory's position in the screenshot"
assert not is_car(b[y, x]), "the car is drawn there at step 0 as well"
PY
echo ok
