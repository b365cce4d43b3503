#!/usr/bin/env python
"""The tuner benchmark (thin wrapper of ``vo-gym benchmark-tuners``; see agents/benchmark.py).

python scripts/benchmark_tuners.py --out results/benchmark-tuners --random 2 --seeds 3 --workers 2
"""

import sys

from vo_gym.app.cli import main

if __name__ == "__main__":
    sys.exit(main(["benchmark-tuners", *sys.argv[1:]]))
