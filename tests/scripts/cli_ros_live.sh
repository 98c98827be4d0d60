# The live node (docs/ros.md): roscore on 127.0.0.1 with a free port of its own, `semsuper ros
# --drop off`, the tiny scene's bag played by `rosbag play`, and a recorder of ~points and
# ~panel that adds a point on ~add_points after five frames; the published points (pixels)
# equal `semsuper track BAG`'s tracks, their 3-D positions move with them, every frame was
# tracked, the added point appears with a fresh id where it was added and moves with the
# tissue around it, and the panel arrives every --render-every frames. No assertion on speed.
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

# The point to add: where a ground-truth point visible from frame 4 on is in frame 5.
read -r near add_u add_v fresh < <(python3 - "$work/rb/tracks.json" <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))
e = {(x["frame"], x["point"]): x for x in t["tracks"]}
ids = sorted({x["point"] for x in t["tracks"]})
ok = [p for p in ids if all(e[(f, p)]["visible"] for f in range(4, 20))]
assert ok, "no point visible from frame 4 on"
p = ok[len(ok) // 2]
print(p, e[(5, p)]["x"], e[(5, p)]["y"], max(ids) + 1)
PY
)
[ -n "$fresh" ] || fail "no point to add"
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port" ROS_IP=127.0.0.1 ROS_HOSTNAME=127.0.0.1
export ROS_HOME="$work/ros" ROS_LOG_DIR="$work/ros/log"
roscore -p "$port" >"$work/roscore.log" 2>&1 &
pids+=($!)
"$RECORD_POINTS" /semsuper/points 20 "$work/points.csv" 600 --panel /semsuper/panel "$work/panel.csv" \
  --add /semsuper/add_points 5 "$add_u" "$add_v" >"$work/rec.log" 2>&1 &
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
grep -q "semsuper ros: point $fresh added at" "$work/node.log" || { cat "$work/node.log" "$work/rec.log"; fail "the point was not added"; }
python3 - "$work/points.csv" "$work/rb/tracks.json" "$work/d/camera.json" "$work/live/live.json" \
  "$work/panel.csv" "$near" "$add_u" "$add_v" "$fresh" <<'PY' || fail "published points differ from track's"
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1])))
t = json.load(open(sys.argv[2]))
cam = json.load(open(sys.argv[3]))
live = json.load(open(sys.argv[4]))
panels = list(csv.DictReader(open(sys.argv[5])))
near, add_u, add_v, fresh = int(sys.argv[6]), float(sys.argv[7]), float(sys.argv[8]), sys.argv[9]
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
# The added point: from the frame after it was sent on, first where it was added, then with the
# ground-truth point it was added on (the same tissue), its 3-D position projecting to its pixel.
mine = sorted(((frame_of(r), r) for r in rows if r["id"] == fresh), key=lambda m: m[0])
at = {f: r for f, r in mine}
first = mine[0][0] if mine else None
assert mine and 5 <= first <= 15 and sorted(at) == list(range(first, 20)), sorted(at)
assert all(int(r["visible"]) for _, r in mine), "the added point is invisible"
u0, v0 = float(at[first]["u"]), float(at[first]["v"])
assert abs(u0 - add_u) < 1e-3 and abs(v0 - add_v) < 1e-3, (u0, v0, add_u, add_v)
ours = {(frame_of(r), r["id"]): r for r in rows}
rel = lambda f: (float(at[f]["u"]) - float(ours[(f, str(near))]["u"]),
                 float(at[f]["v"]) - float(ours[(f, str(near))]["v"]))
r0 = rel(first)
drift = max(max(abs(rel(f)[0] - r0[0]), abs(rel(f)[1] - r0[1])) for f in at)
moved = max(abs(float(at[f]["u"]) - u0) + abs(float(at[f]["v"]) - v0) for f in at)
assert drift <= 0.5, f"the added point drifts {drift} px from the tissue around it"
print(f"added point {fresh}: from frame {first}, moved {moved:.2f} px, {drift:.3f} px off its neighbour")
worst, worst3d, visible, offsets = 0.0, 0.0, 0, {}
for r in rows:
    f = frame_of(r)
    x, y, z = float(r["x"]), float(r["y"]), float(r["z"])
    if r["id"] == fresh:
        assert z > 0, (f, z)
        d = (float(r["u"]) - (cam["fx"] * x / z + cam["cx"]), float(r["v"]) - (cam["fy"] * y / z + cam["cy"]))
        o = offsets.setdefault(r["id"], d)
        worst3d = max(worst3d, abs(d[0] - o[0]), abs(d[1] - o[1]))
        continue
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
# The node's summary.json is the run's report `track` writes (pipeline::Run): the same frames,
# statuses and scores as `track` on the bag.
python3 - "$work/live/summary.json" "$work/rb/summary.json" <<'PY' || fail "the node's summary.json differs from track's"
import json, sys
live, ref = (json.load(open(f)) for f in sys.argv[1:3])
assert live["run"]["status"] == "complete" and live["run"]["frames_done"] == 20, live["run"]
assert [f["status"] for f in live["per_frame"]] == [f["status"] for f in ref["per_frame"]]
for key in ("mean", "count"):
    a, b = live["reprojection_error_px"][key], ref["reprojection_error_px"][key]
    assert abs(a - b) <= 1e-9, (key, a, b)
print("summary.json: error", live["reprojection_error_px"]["mean"], "as track's")
PY

# No camera info (#39 row 8): frames arrive and none can be tracked. While it runs the node says
# so on stderr every few seconds (what it waits for, how many frames it received), and when it is
# stopped it exits 1 naming the missing topic, with no "nan ms" for a time per frame.
"$WRITE_TEST_BAG" "$work/d" "$work/noinfo.bag" --in-order --no-camera-info >/dev/null || fail "write_test_bag --no-camera-info failed"
"$SEMSUPER" ros --drop off --frames 20 --master-timeout 120 "${args[@]}" >"$work/node2.log" 2>"$work/node2.err" &
node=$!
pids+=($node)
for _ in $(seq 600); do
  grep -q "waiting for frames" "$work/node2.log" && break
  kill -0 "$node" 2>/dev/null || { cat "$work/node2.log" "$work/node2.err"; fail "no camera info: the node exited early"; }
  sleep 0.5
done
rosbag play -q --delay 3 "$work/noinfo.bag" >"$work/play.log" 2>&1 || { cat "$work/play.log"; fail "rosbag play failed"; }
for _ in $(seq 60); do
  grep -Eq "^semsuper ros: waiting for the camera info on /stereo/left/camera_info .*; [1-9][0-9]* frames received, none tracked$" "$work/node2.err" && break
  sleep 0.5
done
kill -INT "$node" 2>/dev/null || true
set +e; wait "$node"; rc=$?; set -e
grep -Eq "^semsuper ros: waiting for the camera info on /stereo/left/camera_info .*; [1-9][0-9]* frames received, none tracked$" "$work/node2.err" \
  || { cat "$work/node2.log" "$work/node2.err"; fail "no camera info: not said while it ran"; }
[ "$rc" -eq 1 ] && grep -Eq "^semsuper ros: error: no frame was tracked of [1-9][0-9]* received: no camera info arrived on /stereo/left/camera_info" "$work/node2.err" \
  || { cat "$work/node2.log" "$work/node2.err"; fail "no camera info: exit $rc, expected 1 and the reason"; }
grep -q "nan" "$work/node2.log" && { cat "$work/node2.log"; fail "no camera info: a nan in the summary"; }
echo "cli_ros_live: ok"
