#!/usr/bin/env bash
# navenv-render's HTML animation of a task with a moving obstacle, in a real browser (Debian's
# chromium, headless): a copy of the safety map with one shuttle crossing the vertical corridor.
# The page loads with no console error and plays to the last step; at step K the mover's element
# marks the state mover_trajectory gives (data-x, data-y), and a screenshot shows the mover's box
# where that state puts it (and not there at step 0).
# Usage: render_html_moving.test.sh BIN_DIR SOURCE_DIR. Exits 77 (skipped) without chromium.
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
# The safety map (four blocks, no bounds); start and goal in the horizontal corridor (rear axle);
# the shuttle goes up and down the vertical corridor at x 18, 1 m/s, a 4 x 1.8 m box.
task='{"map": 0,
       "start": {"x": 4.6, "y": 17, "theta": 0, "v": 0, "gamma": 0},
       "goal": {"x": 28.3, "y": 17, "theta": 0, "v": 0, "gamma": 0},
       "moving": [{"motion": "shuttle", "x": 18, "y": 7, "v": 1, "to": [18, 27],
                   "half_length": 2.0, "half_width": 0.9}]}'
cat > "$tmp/moving.json" <<JSON
{
  "format": "navenv-dataset", "format_version": 2, "name": "safety-moving", "version": 1,
  "maps": [{"obstacles": [
    {"cx": 8, "cy": 9, "theta": 0, "half_length": 7, "half_width": 5},
    {"cx": 28, "cy": 9, "theta": 0, "half_length": 7, "half_width": 5},
    {"cx": 8, "cy": 25, "theta": 0, "half_length": 7, "half_width": 5},
    {"cx": 28, "cy": 25, "theta": 0, "half_length": 7, "half_width": 5}]}],
  "splits": {"train": [$task], "val": [$task]}
}
JSON
"$bin/navenv-dataset" validate "$tmp/moving.json"
"$bin/navenv-eval" --policy "$src/agent/policies/ppo-safety.json" --dataset "$tmp/moving.json" \
  --split val --trajectories "$tmp/tr" > /dev/null
traj=$tmp/tr/val_task000.jsonl
"$bin/navenv-render" --dataset "$tmp/moving.json" --split val --task 0 --trajectory "$traj" \
  --fps 200 -o "$tmp/page.html" > /dev/null
last=$(( $(wc -l < "$traj") - 1 ))
mid=$(( last / 2 ))
echo "trajectory: $((last + 1)) lines ($(tail -c 200 "$traj" | grep -o '"outcome":"[a-z_]*"' || true)); step K = $mid"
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
chrome --virtual-time-budget=2000 --dump-dom "file://$tmp/page.html#step=$mid" > "$tmp/dom$mid.html" 2> "$tmp/console$mid.txt"
if grep -F ":CONSOLE" "$tmp/console$mid.txt"; then echo "the page wrote to the console"; exit 1; fi
for k in 0 "$mid"; do
  chrome --window-size=1400,900 --virtual-time-budget=2000 --screenshot="$tmp/step$k.png" \
    "file://$tmp/page.html#step=$k" > /dev/null 2>&1
done
/usr/bin/python3 - "$tmp" "$traj" "$mid" "$last" "$src/agent/policies/ppo-safety.json" <<'PY'
import json, math, re, sys
import matplotlib.image as mpimg
import numpy as np
tmp, traj, k, last, policy = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
page = open(f"{tmp}/page.html").read()
svg = re.search(r"<svg[^>]*>", page).group(0)
t = {a: float(re.search(f'data-{a}="([^"]+)"', svg).group(1)) for a in ("xmin", "ymax", "scale", "left", "top")}
vehicle = json.load(open(policy))["meta"]["env_config"]["vehicle"]
dt = vehicle["dt"]
off = 0.5 * vehicle["length"] - vehicle["rear_overhang"]  # rear axle to body centre
lines = [json.loads(l) for l in open(traj).read().splitlines()]
def body_centre(s):
    return s["x"] + off * math.cos(s["theta"]), s["y"] + off * math.sin(s["theta"])
def to_svg(x, y):
    return t["left"] + (x - t["xmin"]) * t["scale"], t["top"] + (t["ymax"] - y) * t["scale"]
def shuttle(step):  # mover_trajectory of the shuttle (18, 7) -> (18, 27) at 1 m/s
    length = 20.0
    u = math.fmod(step * 1.0 * dt, 2 * length)
    return 18.0, 7.0 + (u if u < length else 2 * length - u)
def mover_attrs(dom):
    el = re.search(r'<rect id="anim-mover-0"[^>]*>', dom).group(0)
    assert 'class="mover"' in el and 'data-index="0"' in el, el
    return {a: float(re.search(f'data-{a}="([^"]+)"', el).group(1)) for a in ("x", "y", "step")}
# The state marked on the element: at the end of playback and at step K.
for dom, step in ((open(f"{tmp}/dom.html").read(), last), (open(f"{tmp}/dom{k}.html").read(), k)):
    m, (ex, ey) = mover_attrs(dom), shuttle(step)
    print(f"step {step}: mover element at ({m['x']:.3f}, {m['y']:.3f}) m, mover_trajectory ({ex:.3f}, {ey:.3f})")
    assert int(m["step"]) == step, m
    assert abs(m["x"] - ex) < 1e-3 and abs(m["y"] - ey) < 1e-3, "the mover is not where mover_trajectory puts it"
# The screenshot: locate the SVG by the start car (as render_html.test.sh), then look for the
# mover's opaque fill (#b8860b, a colour nothing else on the page has at full opacity) half a
# metre beside its centre (its dashed path runs through the centre).
def load(name):
    return mpimg.imread(f"{tmp}/{name}")[:, :, :3] * 255
def is_mover(p):
    return all(abs(p[i] - c) < 12 for i, c in enumerate((0xb8, 0x86, 0x0b)))
a, b = load(f"step{k}.png"), load("step0.png")
green = np.argwhere(np.all(np.abs(a - (177.9, 218.5, 177.9)) < 2, axis=2))
assert len(green) > 100, f"start car not found ({len(green)} pixels)"
sx, sy = to_svg(*body_centre(lines[0]))
oy, ox = green.mean(axis=0) - (sy, sx)
mx, my = shuttle(k)
assert abs(my - shuttle(0)[1]) > 2.5, f"the mover has not moved off its step-0 box by step {k}"
px, py = to_svg(mx + 0.5, my)
x, y = int(round(px + ox)), int(round(py + oy))
print(f"SVG at ({ox:.1f}, {oy:.1f}) px on the page; step {k}: mover ({mx:.2f}, {my:.2f}) m "
      f"-> pixel ({x}, {y}): colour {a[y, x]}, at step 0 {b[y, x]}")
assert is_mover(a[y, x]), "no mover at mover_trajectory's position in the screenshot"
assert not is_mover(b[y, x]), "the mover is drawn there at step 0 as well"
PY
echo ok
