#!/usr/bin/env python
"""Reproduce the paper's Figures A1 to A7 and its optima: a thin wrapper of ``vo-gym reproduce``.

python scripts/reproduce_paper.py --out docs/figures      # what docs/reproduction.md shows
python scripts/reproduce_paper.py --out DIR --no-figures  # the tables only
"""

from __future__ import annotations

import sys

from vo_gym.app.cli import main

if __name__ == "__main__":
    sys.exit(main(["reproduce", *sys.argv[1:]]))
