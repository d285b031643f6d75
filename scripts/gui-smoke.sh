#!/usr/bin/env bash
# Smoke test of the real window: start `quadsim gui` under Xvfb (software Vulkan), render 30 frames
# while the simulation plays, save a screenshot of the window, exit, and check the PNG. Then start it
# paused, press Space in the window (xdotool) and check that the simulation ran: the window's input
# reaches the app. Both native windows: quadsim's own, presenting through MIT-SHM (the default on a
# software rasteriser under X11, src/app/window/x11_window.rs), and eframe's (QUADSIM_PRESENT=swapchain;
# there the app runs in an inner egui context, src/app/window/nested.rs).
#
# Needs: apt-get install -y xvfb xauth libxkbcommon-x11-0 libxcursor1 libxi6 libx11-xcb1 \
#                           mesa-vulkan-drivers libvulkan1 xdotool
# Usage: scripts/gui-smoke.sh [path/to/quadsim] [out.png]
set -euo pipefail

bin="${1:-${CARGO_TARGET_DIR:-target}/debug/quadsim}"
out="${2:-$(mktemp -d)/gui-smoke.png}"
frames="${FRAMES:-30}"

if [ ! -x "$bin" ]; then
    echo "gui-smoke: no quadsim binary at $bin (build it with cargo build first)" >&2
    exit 1
fi
for tool in xvfb-run python3 xdotool; do
    command -v "$tool" >/dev/null || { echo "gui-smoke: $tool is missing" >&2; exit 1; }
done

export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
chmod 700 "$XDG_RUNTIME_DIR"
# Keep the smoke test from reading or writing the user's remembered UI state.
export XDG_DATA_HOME="$(mktemp -d)"
rm -f "$out"

# Both ways the window presents: on this software rasteriser (lavapipe, no DRI3 in Xvfb) the
# default is quadsim's own window presenting through MIT-SHM (src/app/window/x11_window.rs);
# QUADSIM_PRESENT=swapchain is eframe's window (a GPU, Wayland).
for present in shm swapchain; do
# Frames for the key-press run: enough to outlast the window's start and the press (a paused
# frame of the MIT-SHM window, which repaints only what changed, takes a few milliseconds).
case "$present" in
    shm) expect="through MIT-SHM"; input_frames=1500 ;;
    swapchain) expect="Vulkan swapchain"; input_frames=400 ;;
esac
export QUADSIM_PRESENT="$present"
rm -f "$out"
summary="$(timeout 120 xvfb-run -a -s "-screen 0 1280x800x24" \
    "$bin" gui paper-tracking --play --frames "$frames" --screenshot "$out")"
echo "$summary"
grep -q "$expect" <<<"$summary" || { echo "gui-smoke: expected a window presenting $expect" >&2; exit 1; }

python3 - "$out" <<'PY'
import struct, sys, zlib
path = sys.argv[1]
data = open(path, "rb").read()
assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
w, h = struct.unpack(">II", data[16:24])
assert w >= 640 and h >= 400, f"{path}: {w}x{h} is smaller than the window"
# Decode enough to check the frame is not blank (one colour everywhere).
pos, idat = 8, b""
while pos < len(data):
    n = struct.unpack(">I", data[pos:pos + 4])[0]
    kind = data[pos + 4:pos + 8]
    if kind == b"IDAT":
        idat += data[pos + 8:pos + 8 + n]
    pos += 12 + n
raw = zlib.decompress(idat)
distinct = len(set(raw[i:i + 3] for i in range(1, min(len(raw), 4 * w * 200), 7)))
assert distinct > 20, f"{path}: looks blank ({distinct} distinct colours sampled)"
print(f"gui-smoke: OK, {path} is {w}x{h} with {distinct} distinct colours sampled")
PY

# Input: paused at start; Space (the play shortcut) pressed once the window is up.
cat > "$XDG_RUNTIME_DIR/gui-smoke-input.sh" <<'SH'
#!/usr/bin/env bash
set -euo pipefail
"$1" gui paper-tracking --frames "$3" > "$2" 2>&1 &
app=$!
window=$(xdotool search --sync --name "quadsim" | head -n 1)
sleep 1
xdotool windowfocus --sync "$window" || true
xdotool key --window "$window" space
wait "$app"
SH
chmod +x "$XDG_RUNTIME_DIR/gui-smoke-input.sh"
log="$(mktemp)"
timeout 120 xvfb-run -a -s "-screen 0 1280x800x24" "$XDG_RUNTIME_DIR/gui-smoke-input.sh" "$bin" "$log" "$input_frames"
python3 - "$log" "$input_frames" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
m = re.search(r"sim t = ([0-9.]+) s", text)
assert m, f"gui-smoke: no frame summary in the output:\n{text}"
t = float(m.group(1))
assert t > 0.0, f"gui-smoke: Space did not start the simulation (sim t = {t})"
print(f"gui-smoke: OK, Space started the simulation (sim t = {t:.2f} s after {sys.argv[2]} frames)")
PY
done
