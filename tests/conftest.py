"""Shared test setup: headless rendering and plotting, and the fixtures several test files use.

The display variables are set here, at import, and nowhere else: pytest imports this file before it
collects the test modules, and pygame and matplotlib read them when they are first imported (at
collection, before any fixture could run). Subprocesses started by the tests inherit them.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

#: The variables that make pygame and matplotlib run without a display (or a sound card).
HEADLESS = {"SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy", "MPLBACKEND": "Agg"}

for _name, _value in HEADLESS.items():
    os.environ.setdefault(_name, _value)

#: The checkout's root (README.md, docs/, pyproject.toml).
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The root of the checkout."""
    return REPO


@pytest.fixture
def headless_env() -> dict[str, str]:
    """An environment for a subprocess: this one, with the headless display variables forced."""
    return {**os.environ, **HEADLESS}
