#!/bin/sh
# The comparison runs of docs/barn.md, one after the other (after scripts/run_compare_tuning.sh): BARN's
# table on barn-test with the holonomic and the diff-drive rows, the same on two ROS maps, and the
# diff-drive robot on random and moving scenes. Each prints its table and its wall time.
set -e
PY=${PY:-.venv/bin/python}
T=docs/results/barn
timed() {
  echo "== $*"
  start=$(date +%s)
  "$@"
  echo "== $(( $(date +%s) - start )) s"
}
timed $PY -m vo_gym.app.cli barn --scenario barn-test --headroom 0.01 \
  --tuned $T/tuned-lam-direct.json --tuned $T/tuned-lam-global-path.json \
  --tuned $T/tuned-gains-direct.json --tuned $T/tuned-gains-global-path.json \
  --tuned $T/dd-tuned-apf-direct.json --tuned $T/dd-tuned-apf-global-path.json \
  --tuned $T/dd-tuned-dwa-global-path.json --dwa --diff-drive \
  --out docs/results/barn.json --markdown docs/results/barn.md --figure docs/figures/barn-paths.png \
  --figure-worlds barn:0,barn:48,barn:96,barn:144,barn:192,barn:264 \
  --figure-disagree docs/figures/barn-disagree.png
timed $PY -m vo_gym.app.cli barn --scenario map:depot --scenario map:turtlebot3_world --pairs 20 --pair-seed 0 \
  --tuned $T/tuned-lam-direct.json --tuned $T/tuned-lam-global-path.json \
  --tuned $T/tuned-gains-direct.json --tuned $T/tuned-gains-global-path.json \
  --tuned $T/dd-tuned-apf-direct.json --tuned $T/dd-tuned-apf-global-path.json \
  --tuned $T/dd-tuned-dwa-global-path.json --diff-drive \
  --out docs/results/barn-maps.json --markdown docs/results/barn-maps.md \
  --figure docs/figures/barn-maps-paths.png \
  --figure-worlds 'map:depot#0,map:depot#1,map:depot#2,map:turtlebot3_world#0,map:turtlebot3_world#1,map:turtlebot3_world#2' \
  --figure-disagree docs/figures/barn-maps-disagree.png
timed $PY scripts/compare_scenes.py --episodes 200 --seed 100000 \
  --tuned $T/dd-tuned-apf-direct.json --tuned $T/dd-tuned-dwa-global-path.json \
  --out docs/results/compare-scenes.json
