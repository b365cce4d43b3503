"""vo_gym.sim.guide: the global path of an episode's scenario, cached, and the lookahead kernel against the
core's reference (vo_gym.core.global_path.lookahead), bit for bit."""

import numpy as np
import pytest
from _scenarios import WALLED

from vo_gym.core.config import RobotConfig
from vo_gym.core.global_path import lookahead, plan_global_path
from vo_gym.core.scenarios import Scenario, get_scenario
from vo_gym.sim import guide as guide_module
from vo_gym.sim.guide import PathAtlas, lookahead_batch, path_for


@pytest.fixture(scope="module")
def paths():
    return [
        plan_global_path(get_scenario("barn:3"), 0.15, margin=0.1),
        plan_global_path(get_scenario("map:tb3_sandbox"), 0.2, margin=0.05),
        plan_global_path(Scenario(name="open", start=(0.0, 0.0), goal=(3.0, 1.0)), 0.1),  # two points
    ]


def test_lookahead_batch_is_bitwise_the_cores_lookahead(paths):
    atlas = PathAtlas()
    rows = [atlas.slot(p) for p in paths]
    assert rows == [0, 1, 2] and atlas.slot(paths[1]) == 1  # (each path once)
    rng = np.random.default_rng(0)
    m = 3000
    k = rng.integers(0, len(paths), m)
    prog = np.array([rng.uniform(0, paths[j].length) for j in k])
    prog[::7] = 0.0
    prog[3::7] = [paths[j].length for j in k[3::7]]
    q = np.array([paths[j].point_at(s) for j, s in zip(k, prog)]) + rng.normal(0, 0.4, (m, 2))
    for distance, search in ((1.0, 2.0), (0.0, 0.0), (0.5, 0.3), (100.0, 50.0)):
        ox, oy, op = np.empty(m), np.empty(m), np.empty(m)
        lookahead_batch(atlas, np.array(rows)[k], q[:, 0], q[:, 1], prog, distance, search, ox, oy, op)
        for i in range(m):
            point, progress = lookahead(paths[k[i]], q[i], prog[i], distance, search=search)
            assert (ox[i], oy[i], op[i]) == (point[0], point[1], progress), (i, distance, search)


def test_lookahead_batch_may_update_the_progress_in_place(paths):
    atlas = PathAtlas()
    atlas.slot(paths[0])
    prog = np.array([0.0, 2.0])
    q = paths[0].point_at(np.array([1.0, 2.5]))
    expected = [lookahead(paths[0], q[i], prog[i], 1.0)[1] for i in range(2)]
    ox, oy = np.empty(2), np.empty(2)
    lookahead_batch(atlas, np.zeros(2, dtype=np.int64), q[:, 0], q[:, 1], prog, 1.0, 2.0, ox, oy, prog)
    assert prog.tolist() == expected and expected[0] > 0.9


def test_path_for_plans_once_per_scenario_and_robot(monkeypatch):
    calls = []
    original = guide_module.plan_global_path

    def counting(*args, **kwargs):
        calls.append(args[0].name)
        return original(*args, **kwargs)

    monkeypatch.setattr(guide_module, "plan_global_path", counting)
    sc = get_scenario("barn:11")
    robot = RobotConfig(diameter=0.43, step=0.1, margin=0.05)
    first = path_for(sc, robot)
    assert path_for(sc, robot) is first and calls == ["barn:11"]
    other = path_for(sc, RobotConfig(diameter=0.3, step=0.1, margin=0.05))
    assert other is not first and len(calls) == 2
    assert first.inflation == pytest.approx(0.215 + 0.05)


def test_no_path_is_one_line_naming_the_scenario():
    with pytest.raises(ValueError) as exc:
        path_for(WALLED, RobotConfig())
    assert "guide='global-path' on scenario 'walled'" in str(exc.value) and "no path" in str(exc.value)
    assert "\n" not in str(exc.value)
