"""Train an SB3 agent: ``python scripts/train.py --env vo_gym/LambdaTuning-v0 [--set key=value ...]``.

The same as ``vo-gym train``; see ``agents/training.py`` (``vo_gym.agents.training``) for the run
directory's contents and ``agents/hyperparams/`` for the shipped configurations.
"""

import sys

from vo_gym.app.cli import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]]))
