#!/bin/sh
# The diff-drive tunings of docs/barn.md ("Tuning both planners"), one after the other: CMA-ES (seed 0), 24
# evaluations each, on every 5th world of barn-train (50 worlds), BARN's time limit of 100 s. Each prints
# its JSON, saved in docs/results/barn/, and its wall time.
set -e
PY=${PY:-.venv/bin/python}
OUT=docs/results/barn
COMMON="--robot diff-drive --scenario barn-train --every 5 --time-limit 100 --method cma --seed 0 --budget 24 --json --no-progress"
run() {
  name=$1; shift
  echo "== $name: vo-gym tune $COMMON $*"
  start=$(date +%s)
  $PY -m vo_gym.app.cli tune $COMMON "$@" > "$OUT/$name.json.tmp"
  mv "$OUT/$name.json.tmp" "$OUT/$name.json"
  echo "== $name: $(( $(date +%s) - start )) s"
}
[ "$1" = "--rest" ] || run dd-tuned-apf-global-path --guide global-path --params lam,eta,rho0,lookahead
run dd-tuned-dwa-global-path --controller dwa --guide global-path --params pdist,gdist,occdist
run dd-tuned-apf-direct --params lam,eta,rho0
