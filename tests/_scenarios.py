"""Scenarios built for tests, shared by several test files."""

from __future__ import annotations

import numpy as np

from vo_gym.core.scenarios import Scenario

#: A wall of 61 circles (radius 0.1, 0.1 m apart) across its bounds at x = 2: no path from the start
#: (0, 0) to the goal (4, 0).
WALLED = Scenario(
    name="walled", start=(0.0, 0.0), goal=(4.0, 0.0),
    centers=[(2.0, y) for y in np.arange(-3, 3.01, 0.1)],
    radii=[0.1] * 61, bounds=(-1.0, -3.0, 5.0, 3.0),
)  # fmt: skip
