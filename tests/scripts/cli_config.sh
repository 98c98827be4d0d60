# Configuration files read by yaml-cpp and nlohmann/json: comments, quotes, flow-style lists and
# maps, nested maps, anchors and merges read right (checked through --help-params, which needs no
# device); errors are one line naming the file, the line and the key.
source "$(dirname "$0")/common.sh"
work=$(scratch)
value() { grep -E "^  $1 = " "$work/params" | sed -E 's/^  [^ ]+ = ([^ ]+).*$/\1/'; }
expect() {  # expect KEY VALUE
  local got; got=$(value "$1")
  [ "$got" = "$2" ] || { cat "$work/params"; fail "$1 = '$got', expected '$2'"; }
}
cat >"$work/c.yaml" <<'YAML'
%YAML 1.2
---
# a configuration with the YAML a person writes
method: "super"            # quoted
solver:
  arap_weight: 4
  face_weight: '0.5'       # single quotes
  optimiser: adam
fusion: {max_surfels: 120000, merge_distance_m: 0.002}   # a flow-style map
graph:
  grow: yes
  target_edge_length_m: 6e-3
set: [solver.rot_weight=2, "semantic.morph_weight=0.25"]  # a flow-style list, like --set
render: &loss              # an anchor...
  weight: 0.2
flow:
  <<: *loss                # ...merged here: flow.weight
  huber_px: 2
render.sigma_px: 1.5
YAML
"$SEMSUPER" track --help-params --config "$work/c.yaml" >"$work/params" 2>"$work/err" \
  || { cat "$work/err"; fail "--help-params --config c.yaml failed"; }
grep -q "value for method super" "$work/params" || fail "method: not read from the quoted value"
expect solver.arap_weight 4
expect solver.face_weight 0.5
expect solver.optimiser adam
expect solver.rot_weight 2
expect semantic.morph_weight 0.25
expect fusion.max_surfels 120000
expect fusion.merge_distance_m 0.002
expect graph.grow true
expect graph.target_edge_length_m 0.006
expect render.weight 0.2
expect render.sigma_px 1.5
expect flow.weight 0.2
expect flow.huber_px 2
# The same as JSON (nested objects, dotted keys and a "set" list).
cat >"$work/c.json" <<'JSON'
{"method": "super", "solver": {"arap_weight": 4, "face_weight": 0.5, "optimiser": "adam"},
 "fusion.max_surfels": 120000, "fusion": {"merge_distance_m": 0.002},
 "graph": {"grow": true, "target_edge_length_m": 0.006},
 "set": ["solver.rot_weight=2", "semantic.morph_weight=0.25"],
 "render": {"weight": 0.2, "sigma_px": 1.5}, "flow": {"weight": 0.2, "huber_px": 2}}
JSON
cp "$work/params" "$work/params.yaml"
"$SEMSUPER" track --help-params --config "$work/c.json" >"$work/params" 2>"$work/err" \
  || { cat "$work/err"; fail "--help-params --config c.json failed"; }
cmp -s "$work/params" "$work/params.yaml" || { diff "$work/params.yaml" "$work/params"; fail "JSON and YAML differ"; }
# Errors: one line, the file, the line (and column) and the key.
bad() {  # bad FILE PATTERN
  set +e; "$SEMSUPER" track --help-params --config "$1" >/dev/null 2>"$work/err"; local rc=$?; set -e
  [ "$rc" -eq 1 ] && [ "$(wc -l <"$work/err")" -eq 1 ] && grep -q -- "$2" "$work/err" \
    || { cat "$work/err"; fail "$1: exit $rc, expected 1 and '$2'"; }
}
printf 'solver:\n  arap_weight: [1, 2]\n' >"$work/list.yaml"
bad "$work/list.yaml" "list.yaml: line 2: 'solver.arap_weight' is a list"
printf 'solver:\n  arap_weight: 1\n   face_weight: 2\n' >"$work/indent.yaml"
bad "$work/indent.yaml" "indent.yaml: line 3, column"
printf 'solver: {arap_weight: 1\n' >"$work/open.yaml"
bad "$work/open.yaml" "open.yaml: line"
printf '{"solver": {"arap_weight": 1,}\n}\n' >"$work/comma.json"
bad "$work/comma.json" "comma.json: line 1, column 30: syntax error"
# JSON's errors name the line of the key, as YAML's do.
printf '{"method": "super",\n "fusion": {\n   "max_surfel": 3}}\n' >"$work/typo.json"
bad "$work/typo.json" "typo.json: line 3: unknown parameter 'fusion.max_surfel'"
printf '{"solver": {"arap_weight": -5}}\n' >"$work/negative.json"
bad "$work/negative.json" "negative.json: line 1: solver.arap_weight = -5"
printf 'set: [solver.arap_weight]\n' >"$work/set.yaml"
bad "$work/set.yaml" "set.yaml: line 1: set: 'solver.arap_weight' is not KEY=VALUE"
printf 'fusion:\n  max_surfel: 3\n' >"$work/typo.yaml"
bad "$work/typo.yaml" "typo.yaml: line 2: unknown parameter 'fusion.max_surfel' (did you mean .*fusion.max_surfels"
# A key given twice is an error naming the file, the line and the key (not the last value for a
# parameter and the first for the method), in one mapping, spelt two ways or in `set`; so is a
# second YAML document (it was ignored).
printf 'method: super\nsolver:\n  arap_weight: 1\n  arap_weight: 2\n' >"$work/twice.yaml"
bad "$work/twice.yaml" "twice.yaml: line 4: solver.arap_weight is given twice (first on line 3)"
printf 'method: super\nsolver.arap_weight: 1\nmethod: semantic-super\n' >"$work/method.yaml"
bad "$work/method.yaml" "method.yaml: line 3: method is given twice (first on line 1)"
printf 'solver:\n  arap_weight: 1\nsolver.arap_weight: 2\n' >"$work/dotted.yaml"
bad "$work/dotted.yaml" "dotted.yaml: line 3: solver.arap_weight is given twice (first on line 2)"
printf 'solver: {arap_weight: 1}\nset: [fuse=off, solver.arap_weight=3]\n' >"$work/set2.yaml"
bad "$work/set2.yaml" "set2.yaml: line 2: solver.arap_weight is given twice (first on line 1)"
printf 'method: super\n---\nmethod: semantic-super\n' >"$work/docs.yaml"
bad "$work/docs.yaml" "docs.yaml: line 3: a second YAML document"
printf '{"method": "super",\n "solver": {"arap_weight": 1,\n            "arap_weight": 2}}\n' >"$work/twice.json"
bad "$work/twice.json" "twice.json: line 3: solver.arap_weight is given twice (first on line 2)"
printf '{"method": "super", "solver.arap_weight": 1,\n "method": "semantic-super"}\n' >"$work/method.json"
bad "$work/method.json" "method.json: line 2: method is given twice (first on line 1)"
printf '{"solver": {"arap_weight": 1},\n "set": ["fuse=off",\n         "solver.arap_weight=2"]}\n' >"$work/set2.json"
bad "$work/set2.json" "set2.json: line 3: solver.arap_weight is given twice (first on line 1)"
# Every option that sets one parameter shows that parameter's default (the parameter table is the
# one source of both): `track --help` against `track --help-params`.
"$SEMSUPER" track --help >"$work/help"
"$SEMSUPER" track --help-params >"$work/params"
n=0
while read -r option key unit shown; do
  v=$(value "$key")
  [ -n "$v" ] || fail "--$option: parameter $key not in --help-params"
  case "$shown" in on) shown=true ;; off) shown=false ;; esac
  if [ "$unit" = "mm" ]; then
    awk -v s="$shown" -v v="$v" 'BEGIN { d = s / 1000 - v; exit !(d * d < 1e-18) }' \
      || fail "--$option: help default $shown mm, $key = $v"
  else
    [ "$shown" = "$v" ] || fail "--$option: help default '$shown', $key = '$v'"
  fi
  n=$((n + 1))
done < <(sed -nE 's/^  --([a-z-]+) .*\(([a-z0-9_.]+)(, here in ([a-z]+))?\) \(default: ([^)]*)\)$/\1 \2 \4 \5/p' "$work/help" \
  | awk '{ if (NF == 3) print $1, $2, "-", $3; else print }')
[ "$n" -ge 16 ] || { cat "$work/help"; fail "only $n parameter options found in track --help"; }
# Command-line errors (CLI11 parses): exit 2, one line naming the option.
usage() {  # usage PATTERN -- ARGS...
  local pattern=$1; shift 2
  set +e; "$SEMSUPER" "$@" >/dev/null 2>"$work/err"; local rc=$?; set -e
  [ "$rc" -eq 2 ] && [ "$(wc -l <"$work/err")" -eq 1 ] && grep -q -- "$pattern" "$work/err" \
    || { cat "$work/err"; fail "$*: exit $rc, expected 2 and '$pattern'"; }
}
usage "unknown option --bogus for 'track'" -- track d --out o --bogus
usage "option --render-every needs a value (N)" -- track d --out o --render-every
usage "option --no-fusion takes no value" -- track d --out o --no-fusion=false
usage "unexpected argument 'e' for 'track'" -- track d e --out o
usage "--arap: solver.arap_weight: 'x' is not a number" -- track --help-params --arap x
usage "--edge-mm: '5mm' is not a number" -- track --help-params --edge-mm 5mm
"$SEMSUPER" track --help-params --arap=2.5 --edge-mm 7 --set fusion.max_surfels=90000 --set=fuse=off >"$work/params"
expect solver.arap_weight 2.5
expect graph.target_edge_length_m 0.007
expect fusion.max_surfels 90000
expect fuse false

# Each option does one thing: a term's weight sets the weight of a term that is on, and is
# refused with the switch to add when the method has the term off.
"$SEMSUPER" track --help-params --method super --morph-weight 0.5 >"$work/params" 2>"$work/err" \
  && fail "--morph-weight on a method without the morph term was accepted"
grep -q -- "--morph-weight sets the weight of the morph term, which is off in method super: add --morph on" \
  "$work/err" || { cat "$work/err"; fail "--morph-weight refusal unclear"; }
"$SEMSUPER" track --help-params --morph off --flow-weight 0.1 --flow off >"$work/params" 2>"$work/err" \
  && fail "--flow-weight with --flow off was accepted"
"$SEMSUPER" track --help-params --method super --morph on --morph-weight 0.5 >"$work/params" 2>"$work/err" \
  || { cat "$work/err"; fail "--morph on --morph-weight 0.5 failed"; }
expect semantic.morph_weight 0.5
# track --help lists the options by role.
"$SEMSUPER" track --help >"$work/help"
for heading in "input:" "method:" "output:" "rendering:" "tools (datasets with kinematics/):" \
    "ROS bags (built with SEMSUPER_ROS):" "device:"; do
  grep -qx "$heading" "$work/help" || { cat "$work/help"; fail "track --help lacks '$heading'"; }
done
awk '/^input:/{i=NR} /^  --frames /{f=NR} /^method:/{m=NR} END{exit !(i < f && f < m)}' "$work/help" \
  || fail "--frames is not under input: in track --help"

# Every environment variable the code reads is listed by `semsuper --help` and in the README.
"$SEMSUPER" --help >"$work/overview"
n=0
for var in $(grep -rhoE '(getenv|env_flag)\("SEMSUPER_[A-Z_]+' "$SOURCE_DIR"/engine "$SOURCE_DIR"/io "$SOURCE_DIR"/tracker \
    "$SOURCE_DIR"/tools | sed -E 's/^[a-z_]+\("//' | sort -u); do
  grep -q "^  $var " "$work/overview" || { cat "$work/overview"; fail "$var is not in semsuper --help"; }
  grep -q "$var" "$SOURCE_DIR/README.md" || fail "$var is not in README.md"
  n=$((n + 1))
done
[ "$n" -ge 4 ] || fail "found only $n environment variables in the sources"
rm -rf "$work"
echo "ok"
