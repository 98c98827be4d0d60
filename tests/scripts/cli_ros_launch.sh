# The node under roslaunch (docs/ros.md, "roslaunch, remapping, the ROS package"): the ROS
# package as the build lays it out (SEMSUPER_ROS_PREFIX, build/ros: share/semsuper/package.xml
# and launch/semsuper.launch, lib/semsuper/semsuper), found through ROS_PACKAGE_PATH and
# CMAKE_PREFIX_PATH as a catkin install space is; a loopback roscore on a free port; `roslaunch semsuper semsuper.launch` with the node
# renamed, its left image topic remapped and a private parameter from a YAML (roslaunch's own
# command line takes no `_param:=`); the tiny scene's bag played with its left images on the
# remapped topic. The node publishes the points of every frame on /tracker/points. Before that, a
# `semsuper ros __name:=bad _solver/arap_weight:=heavy` (and bad ~stereo/ and ~tool/ ones): the
# remappings reach ros::init, not the option parser, and the bad private parameter stops the node
# with one line naming it. The YAML also sets a stereo and a tool parameter.
source "$(dirname "$0")/common.sh"
skip_without_device
[ -n "${WRITE_TEST_BAG:-}" ] && [ -n "${RECORD_POINTS:-}" ] && [ -n "${SEMSUPER_ROS_PREFIX:-}" ] \
  || fail "WRITE_TEST_BAG / RECORD_POINTS / SEMSUPER_ROS_PREFIX not set"
for c in roscore roslaunch rosbag; do command -v "$c" >/dev/null || fail "$c not installed"; done
[ -x "$SEMSUPER_ROS_PREFIX/lib/semsuper/semsuper" ] || fail "$SEMSUPER_ROS_PREFIX/lib/semsuper/semsuper missing"
work=$(scratch)
pids=()
cleanup() {
  # roslaunch first, with SIGINT: it stops the node it started.
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
frames=6
"$SEMSUPER" synth --out "$work/d" --preset tiny --frames $frames >/dev/null 2>&1 || fail "synth failed"
"$WRITE_TEST_BAG" "$work/d" "$work/live.bag" --in-order >/dev/null || fail "write_test_bag failed"

port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port" ROS_IP=127.0.0.1 ROS_HOSTNAME=127.0.0.1
export ROS_HOME="$work/ros" ROS_LOG_DIR="$work/ros/log"
export ROS_PACKAGE_PATH="$SEMSUPER_ROS_PREFIX/share" CMAKE_PREFIX_PATH="$SEMSUPER_ROS_PREFIX"
roscore -p "$port" >"$work/roscore.log" 2>&1 &
pids+=($!)

# ROS arguments on the command line reach ros::init (__name:=), and a bad private parameter
# given as _param:= is one line naming it.
set +e
"$SEMSUPER" ros __name:=bad _solver/arap_weight:=heavy --master-timeout 60 >"$work/bad.log" 2>&1; rc=$?
set -e
[ "$rc" -eq 2 ] || { cat "$work/bad.log"; fail "a bad _param:= exits $rc, expected 2"; }
grep -q "ROS parameter ~solver.arap_weight" "$work/bad.log" || { cat "$work/bad.log"; fail "the bad parameter is not named"; }
# So is a bad one of the stereo matcher's or the tool filter's tables (~stereo/..., ~tool/...);
# each node a name of its own (a _param:= stays on the master for the next node of that name).
n=0
for bad in _stereo/block_size:=40 _tool/particles:=0; do
  n=$((n + 1))
  set +e
  "$SEMSUPER" ros __name:=bad$n "$bad" --master-timeout 60 >"$work/bad.log" 2>&1; rc=$?
  set -e
  key=${bad#_}; key=${key%%:=*}; key=${key//\//.}
  [ "$rc" -eq 2 ] && grep -q "ROS parameter ~$key: $key: " "$work/bad.log" \
    || { cat "$work/bad.log"; fail "$bad: exit $rc, or the parameter is not named"; }
done

printf 'solver:\n  arap_weight: 10\nstereo:\n  num_disparities: 64\ntool:\n  particles: 50\n' >"$work/params.yaml"
"$RECORD_POINTS" /tracker/points $frames "$work/points.csv" 120 >"$work/rec.log" 2>&1 &
rec=$!
pids+=($rec)
roslaunch --wait semsuper semsuper.launch name:=tracker left:=/camera/left params:="$work/params.yaml" \
  args:="--drop off --frames $frames --master-timeout 60 --model-every 0 --render-every 0 \
         --classes $work/d/classes.json --tracks $work/d/tracks.json \
         --segmentation-topic /stereo/left/segmentation" \
  >"$work/launch.log" 2>&1 &
launch=$!
pids+=($launch)
for _ in $(seq 240); do
  grep -q "waiting for frames" "$work/launch.log" && grep -q "subscribed" "$work/rec.log" && break
  kill -0 "$launch" 2>/dev/null || { cat "$work/launch.log"; fail "roslaunch exited early"; }
  sleep 0.5
done
grep -q "waiting for frames" "$work/launch.log" || { cat "$work/launch.log" "$work/roscore.log"; fail "the node did not start"; }
# The node's name, its remapped input and its private parameter, as the node reports them.
grep -q "semsuper ros: node /tracker, left /camera/left," "$work/launch.log" \
  || { cat "$work/launch.log"; fail "the name or the remapping did not reach the node"; }
grep -q "ROS parameters solver.arap_weight=10 stereo.num_disparities=64 tool.particles=50," "$work/launch.log" \
  || { cat "$work/launch.log"; fail "the private parameter did not reach the node"; }
# The bag's left images on the remapped topic only.
rosbag play -q --delay 2 "$work/live.bag" /stereo/left/image_raw:=/camera/left >"$work/play.log" 2>&1 \
  || { cat "$work/play.log"; fail "rosbag play failed"; }
wait "$rec" || { cat "$work/rec.log" "$work/launch.log"; fail "the recorder did not get $frames point clouds on /tracker/points"; }
wait "$launch" || { cat "$work/launch.log"; fail "roslaunch failed"; }
grep -q "$frames frames tracked, 0 dropped, 0 failed" "$work/launch.log" || { cat "$work/launch.log"; fail "node summary"; }
grep -q "process has finished cleanly" "$work/launch.log" || { cat "$work/launch.log"; fail "the node did not exit cleanly"; }
python3 - "$work/points.csv" "$work/d/tracks.json" $frames <<'PY' || fail "published points"
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1])))
t = json.load(open(sys.argv[2]))
frames = int(sys.argv[3])
ids = {str(e["point"]) for e in t["tracks"]}
stamps = {r["stamp"] for r in rows}
assert len(stamps) == frames, sorted(stamps)
assert {r["id"] for r in rows} == ids, "ids differ from the ground truth's"
assert len(rows) == frames * len(ids), len(rows)
assert sum(int(r["visible"]) for r in rows) > 0
print(f"{len(rows)} points on /tracker/points in {frames} clouds")
PY
echo "cli_ros_launch: ok"
