"""Evaluate a trained run: ``python scripts/evaluate.py --run runs/VirtualObstacle-v0/ppo-seed0 [options]``.

The same as ``vo-gym evaluate``: adaptive mode for a run on VirtualObstacle-v0 (the policy against the
best static lambda, a default lambda and plain APF on held-out seeds), amortised mode for a run on
LambdaTuning-v0 (regret against the per-configuration optimum). See docs/rl.md.
"""

import sys

from vo_gym.app.cli import main

if __name__ == "__main__":
    sys.exit(main(["evaluate", *sys.argv[1:]]))
