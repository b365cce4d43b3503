"""Bad input on real worlds, through every command that takes a scenario (``tune``, ``table``,
``check-lambda``, ``barn``), in-process: a missing or malformed map file, an image that does not match its
YAML, a start or goal inside an obstacle or outside the map, no global path between them, a BARN index out
of range. Each ends in one line on stderr naming the file or the value, and a non-zero exit."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vo_gym.app.cli import main
from vo_gym.core.maps import map_scenario

JACKAL = ["--diameter", "0.43", "--step", "0.1", "--margin", "0.05"]
GOOD_YAML = "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\n" + (
    "free_thresh: 0.196\n"
)


def _argv(command: str, tmp_path: Path, *scenario: str) -> list[str]:
    """A command line of ``command`` with the scenario arguments ``scenario``."""
    if command == "tune":
        return ["tune", *JACKAL, *scenario]
    if command == "table":
        return ["table", "--diameters", "0.43", "--steps", "0.1", "--margins", "0.05", "--out",
                str(tmp_path / "t"), "--no-plot", "--workers", "1", *scenario]  # fmt: skip
    if command == "check-lambda":
        return ["check-lambda", "--lam", "0.5", *JACKAL, *scenario]
    return ["barn", *JACKAL, *scenario]


COMMANDS = ["tune", "table", "check-lambda", "barn"]


def _fails(capsys, argv: list[str], match: str) -> None:
    rc = main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert rc != 0, (argv, out, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"vo-gym {argv[0]}: error: "), lines[0]
    assert match in lines[0], (match, lines[0])


def _map(tmp_path: Path, text: str = GOOD_YAML, image: bytes | None = None) -> str:
    if image is None:
        Image.fromarray(np.full((40, 40), 254, dtype=np.uint8)).save(tmp_path / "m.pgm")
    else:
        (tmp_path / "m.pgm").write_bytes(image)
    (tmp_path / "m.yaml").write_text(text)
    return str(tmp_path / "m.yaml")


@pytest.mark.parametrize("command", COMMANDS)
def test_a_missing_map_file(capsys, tmp_path, command):
    path = str(tmp_path / "nope.yaml")
    _fails(capsys, _argv(command, tmp_path, "--scenario", path), f"map file {path!r} does not exist")
    assert not (tmp_path / "t.csv").exists()  # the table wrote nothing


@pytest.mark.parametrize("command", COMMANDS)
def test_a_malformed_map_file(capsys, tmp_path, command):
    path = _map(tmp_path, "image: [\n")
    _fails(capsys, _argv(command, tmp_path, "--scenario", path), f"map file {path!r} is malformed YAML")


@pytest.mark.parametrize("command", COMMANDS)
def test_an_image_that_does_not_match_its_yaml(capsys, tmp_path, command):
    # the image's header says 40 x 40 cells, it holds 10 bytes of them
    path = _map(tmp_path, image=b"P5\n40 40\n255\n" + bytes(10))
    _fails(capsys, _argv(command, tmp_path, "--scenario", path), "its image 'm.pgm' cannot be decoded")


@pytest.fixture(scope="module")
def depot_wall() -> list[float]:
    """The centre of an occupied cell of the depot map."""
    m = map_scenario("depot").occupancy
    rows, cols = np.nonzero(m.data == 100)
    x, y = m.cell_to_world(rows[0], cols[0])
    return [float(x), float(y)]


@pytest.mark.parametrize("command", COMMANDS)
def test_a_start_or_goal_inside_an_obstacle_or_outside_the_map(capsys, tmp_path, command, depot_wall):
    wall = f"{depot_wall[0]},{depot_wall[1]}"
    argv = _argv(command, tmp_path, "--scenario", "map:depot", "--start", wall, "--goal", "20,10")
    _fails(capsys, argv, f"start {depot_wall} is inside an obstacle of the map 'depot'")
    argv = _argv(command, tmp_path, "--scenario", "map:depot", "--start", "1,1", "--goal=-1,1")
    _fails(capsys, argv, "goal [-1.0, 1.0] lies outside the map 'depot', whose extent is x 0..30.2")
    argv = _argv(command, tmp_path, "--scenario", "map:depot", "--start", "1,x", "--goal", "2,2")
    _fails(capsys, argv, "--start must be two numbers X,Y (metres), got '1,x'")
    argv = _argv(command, tmp_path, "--scenario", "paper-a3", "--pairs", "3")
    _fails(capsys, argv, "pairs apply to a map scenario")


@pytest.mark.parametrize("command", COMMANDS)
def test_no_global_path_between_start_and_goal(capsys, tmp_path, command):
    # the goal inside a ring of touching circles: no path keeps the robot's radius from them
    angles = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    ring = [{"center": [3.0 + 0.8 * np.cos(a), 0.8 * np.sin(a)], "radius": 0.15} for a in angles]
    path = tmp_path / "ring.json"
    path.write_text(json.dumps({"name": "ring", "start": [0.0, 0.0], "goal": [3.0, 0.0], "obstacles": ring}))
    argv = _argv(command, tmp_path, "--scenario", str(path))
    if command != "barn":  # the benchmark always plans the global path; the others along it only
        argv += ["--guide", "global-path"]
    _fails(capsys, argv, "no path from the start [0.0, 0.0] to the goal [3.0, 0.0] of scenario 'ring'")


@pytest.mark.parametrize("command", COMMANDS)
def test_a_barn_index_out_of_range(capsys, tmp_path, command):
    _fails(
        capsys,
        _argv(command, tmp_path, "--scenario", "barn:300"),
        "BARN world index must be an integer in 0..299, got 300",
    )
    _fails(capsys, _argv(command, tmp_path, "--scenario", "barn:-1"), "barn:-1")


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--lookahead", "0.5"], "--lookahead is for --guide global-path"),
        (["--guide", "global-path", "--lookahead", "-1"], "--lookahead must be a finite number > 0"),
        (["--scenario", "map:depot", "--pairs", "0"], "--pairs must be >= 1"),
        (["--scenario", "map:depot", "--pairs", "2", "--pair-seed", "-1"], "--pair-seed must be >= 0"),
        (["--params", "lam,lookahead"], "the lookahead is a parameter of the mode along a global path"),
    ],
)
def test_bad_mode_and_pair_arguments(capsys, argv, match):
    _fails(capsys, ["tune", *JACKAL, *argv], match)


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--scenario", "barn:6", "--dwa"], "--dwa adds BARN's DWA log of its 50 test worlds"),
        (["--scenario", "barn:6", "--figure-worlds", "barn:7"], "--figure-worlds must name evaluated worlds"),
        (["--scenario", "barn:6", "--out", "x.csv"], "--out must name a .json file"),
        (["--scenario", "barn:6", "--headroom", "2"], "--headroom must be a lam grid resolution in (0, 1]"),
        (["--scenario", "barn:6", "--period", "0"], "period must be"),
        (["--scenario", "barn:6", "--tuned", "nope.json"], "tuned-values file 'nope.json' does not exist"),
    ],
)
def test_bad_barn_arguments(capsys, argv, match):
    _fails(capsys, ["barn", *argv], match)
