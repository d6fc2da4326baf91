#!/usr/bin/env bash
# Makes the brain-to-brain figures of README and docs/fleet.md (docs/images/), the
# way the thesis's figures 20 to 28 show a merge step by step, with the figures of
# each map in its caption:
#   lab-brain-to-brain.png  `ratslam demo` (lab, seed 1): robots A and B
#   lab-pose-cells.png      the same maps in the robots' pose cells
#   lab-fleet-merges.png    the fleet's merges (A and B at the same time) step by step
#   lab-fleet.png           robot A's map at the end of the fleet run
#   roads-in-turn.png       roads, seed 1: robots A..E each map on from the map so far
#                           (sequential sessions, --merge-matches 3), each merge
#                           step by step, and the single robot
# Usage: scripts/figures.sh [WORK_DIR]   (default out/figures; RATSLAM=path/to/ratslam,
# default build/host/tools/ratslam)
set -euo pipefail
cd "$(dirname "$0")/.."
ratslam=${RATSLAM:-build/host/tools/ratslam}
work=${1:-out/figures}
images=docs/images
mkdir -p "$work" "$images"

echo "== lab: ratslam demo"
"$ratslam" demo --out "$work/lab" > "$work/lab.log"
cp "$work/lab/brain-to-brain.png" "$images/lab-brain-to-brain.png"
cp "$work/lab/pose-cells.png" "$images/lab-pose-cells.png"
cp "$work/lab/fleet.png" "$images/lab-fleet-merges.png"
cp "$work/lab/map-AB-fleet.png" "$images/lab-fleet.png"

echo "== roads: A..E in turn"
roads=$work/roads
"$ratslam" sim roads --out "$roads/sim" --seed 1 > /dev/null
"$ratslam" replay "$roads/sim/single" --out "$roads/single" --quiet --no-progress > /dev/null
"$ratslam" replay "$roads/sim/A" --out "$roads/A" --quiet --no-progress > /dev/null

# The map's RMSE over its experiences, each against its own robot's ground truth.
rmse() {  # DIR_OR_MAP TRUTH_OF_ITS_ROBOT [--truth-of R=DATASET ...]
  local map=$1 truth=$2
  shift 2
  "$ratslam" eval "$map" --truth "$truth" "$@" | awk '/^Map over its/ { f = 1 } f && $1 == "all" { print $NF; exit }'
}
# A field of summary.json's merge (the first field of that name whose value is a
# number, or an [robot, seq] pair, given as robot:seq).
merge_field() {  # DIR FIELD
  tr -d ' \n' < "$1/summary.json" | grep -o "\"$2\":\(\[[0-9][0-9]*,[0-9][0-9]*\]\|[0-9][0-9.]*\)" | head -1 |
    sed -e 's/^[^:]*://' -e 's/^\[\([0-9]*\),\([0-9]*\)\]$/\1:\2/'
}

single=$(rmse "$roads/single" "$roads/sim/single")
a=$(rmse "$roads/A" "$roads/sim/A")
panels=("$roads/A" --caption "(a) robot A's map: $a m")
prev=A
truths=(--truth-of "0=$roads/sim/A")
letters=(b c d e f g h i j k l m n)
n=0
robot=1
for x in B C D E; do
  map=$prev$x
  "$ratslam" replay "$roads/sim/$x" --shared "$roads/$prev/map.rsm" --robot-id $robot --merge-matches 3 \
    --out "$roads/$map" --quiet --no-progress > /dev/null
  frame=$(merge_field "$roads/$map" frame)
  joined=$(merge_field "$roads/$map" own_experience)
  joins=$(merge_field "$roads/$map" joins)
  [ "$joins" = 1 ] && joins="1 join" || joins="$joins joins"
  err=$(rmse "$roads/$map" "$roads/sim/$x" "${truths[@]}")
  # Only the last map covers the single robot's route.
  [ $x = E ] && err="$err m, the whole route ($(awk -v m="$err" -v s="$single" \
    'BEGIN { printf "%+.0f%%", 100 * (m / s - 1) }') on the single robot)" || err="$err m"
  panels+=("$roads/$map/merge-own.rsm" --caption "(${letters[n]}) robot $x's own map when it merged, frame $frame"
           "$roads/$map/merge-shared.rsm" --caption "(${letters[n+1]}) $x merged into the $prev map ($joins)"
           --mark "$joined"
           "$roads/$map" --caption "(${letters[n+2]}) after $x mapped on: $err" --mark "$joined")
  truths+=(--truth-of "$robot=$roads/sim/$x")
  n=$((n + 3))
  robot=$((robot + 1))
  prev=$map
done
panels+=("$roads/single" --caption "(${letters[n]}) one robot, whole route: $single m")
"$ratslam" plot "${panels[@]}" --columns 3 -o "$images/roads-in-turn.png" \
  --title "Brain-to-brain mapping: roads, robots A..E in turn (RMSE over the experiences)"
echo "wrote $images/lab-brain-to-brain.png, lab-pose-cells.png, lab-fleet-merges.png and roads-in-turn.png (work in $work)"
