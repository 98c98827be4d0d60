# The live node (docs/ros.md): roscore on 127.0.0.1 with a free port of its own, `semsuper ros
# --drop off`, the tiny scene's bag played by `rosbag play`, and a recorder of ~points and
# ~panel; the published points (pixels) equal `semsuper track BAG`'s tracks, their 3-D
# positions move with them, every frame was tracked, and the panel arrives every
# --render-every frames. No assertion on speed.
source "$(dirname "$0")/common.sh"
skip_without_device
[ -n "${WRITE_TEST_BAG:-}" ] && [ -n "${RECORD_POINTS:-}" ] || fail "WRITE_TEST_BAG / RECORD_POINTS not set"
command -v roscore >/dev/null && command -v rosbag >/dev/null || fail "roscore / rosbag not installed"
work=$(scratch)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
"$SEMSUPER" synth --out "$work/d" --preset tiny >/dev/null 2>&1 || fail "synth failed"
"$WRITE_TEST_BAG" "$work/d" "$work/live.bag" --in-order >/dev/null || fail "write_test_bag failed"
args=(--classes "$work/d/classes.json" --tracks "$work/d/tracks.json" --segmentation-topic /stereo/left/segmentation)
"$SEMSUPER" track "$work/live.bag" --out "$work/rb" "${args[@]}" >"$work/tb" 2>&1 \
  || { cat "$work/tb"; fail "track BAG failed"; }

port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port" ROS_IP=127.0.0.1 ROS_HOSTNAME=127.0.0.1
export ROS_HOME="$work/ros" ROS_LOG_DIR="$work/ros/log"
roscore -p "$port" >"$work/roscore.log" 2>&1 &
pids+=($!)
"$RECORD_POINTS" /semsuper/points 20 "$work/points.csv" 600 --panel /semsuper/panel "$work/panel.csv" \
  >"$work/rec.log" 2>&1 &
rec=$!
pids+=($rec)
"$SEMSUPER" ros --drop off --frames 20 --master-timeout 120 --model-every 1 --render-every 5 \
  --out "$work/live" "${args[@]}" \
  >"$work/node.log" 2>&1 &
node=$!
pids+=($node)
# Both ends are up (the node says it waits for frames; the recorder that it subscribed).
for _ in $(seq 600); do
  grep -q "waiting for frames" "$work/node.log" && grep -q "subscribed" "$work/rec.log" && break
  kill -0 "$node" 2>/dev/null || { cat "$work/node.log"; fail "the node exited early"; }
  sleep 0.5
done
grep -q "waiting for frames" "$work/node.log" || { cat "$work/node.log" "$work/roscore.log"; fail "the node did not start"; }
# --delay: subscribers connect to the player's new publishers before the first message.
rosbag play -q --delay 3 "$work/live.bag" >"$work/play.log" 2>&1 || { cat "$work/play.log"; fail "rosbag play failed"; }
wait "$node" || { cat "$work/node.log"; fail "semsuper ros failed"; }
wait "$rec" || { cat "$work/rec.log"; fail "the recorder did not get 20 point clouds"; }
grep -q "20 frames tracked, 0 dropped, 0 failed" "$work/node.log" || { cat "$work/node.log"; fail "node summary"; }
python3 - "$work/points.csv" "$work/rb/tracks.json" "$work/d/camera.json" "$work/live/live.json" \
  "$work/panel.csv" <<'PY' || fail "published points differ from track's"
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1])))
t = json.load(open(sys.argv[2]))
cam = json.load(open(sys.argv[3]))
live = json.load(open(sys.argv[4]))
panels = list(csv.DictReader(open(sys.argv[5])))
ref = {(e["frame"], e["point"]): e for e in t["tracks"]}
frame_of = lambda r: round((float(r["stamp"]) - 1000) * 30)
frames = {frame_of(r) for r in rows}
assert frames == set(range(20)), sorted(frames)
# ~panel: every 5th frame, the 3 x 2 tiles of the camera's size, rgb8, not blank.
assert sorted(frame_of(p) for p in panels) == [0, 5, 10, 15], [frame_of(p) for p in panels]
for p in panels:
    w, h = int(p["width"]), int(p["height"])
    assert (w, h) == (3 * cam["width"], 2 * cam["height"]), (w, h)
    assert p["encoding"] == "rgb8" and int(p["step"]) == 3 * w, p
    assert float(p["mean"]) > 10, p
worst, worst3d, visible, offsets = 0.0, 0.0, 0, {}
for r in rows:
    f = frame_of(r)
    e = ref[(f, int(r["id"]))]
    assert bool(int(r["visible"])) == e["visible"], (f, r["id"])
    if not e["visible"]:
        continue
    visible += 1
    u, v = float(r["u"]), float(r["v"])
    worst = max(worst, abs(u - e["x"]), abs(v - e["y"]))
    # The point's 3-D position (its surfel) projects to its pixel less the offset it was bound
    # with, the same in every frame.
    x, y, z = float(r["x"]), float(r["y"]), float(r["z"])
    assert z > 0, (f, r["id"], z)
    d = (u - (cam["fx"] * x / z + cam["cx"]), v - (cam["fy"] * y / z + cam["cy"]))
    first = offsets.setdefault(r["id"], d)
    worst3d = max(worst3d, abs(d[0] - first[0]), abs(d[1] - first[1]))
assert visible > 500, visible
assert worst <= 0.01, f"published pixels differ from track's by {worst} px"
assert worst3d <= 0.01, f"3-D points move {worst3d} px against their pixels"
assert live["frames_tracked"] == 20 and len(live["latency_ms"]) == 20
print(f"{visible} visible points, worst {worst:.2g} px; latency median {live['median_latency_ms']:.0f} ms")
PY
echo "cli_ros_live: ok"
