"""The compiled DWA of the envs (vo_gym.sim.dwa_fast) against the core's dwa_command: the same choices, costs
and fallbacks on random robots over BARN's fields, few exact circles and walls, with and without a path,
under several parameter sets; its bad input."""

import numpy as np
import pytest

from vo_gym.core.clearance import ScenarioClearance
from vo_gym.core.diffdrive import make_state
from vo_gym.core.dwa import DWAConfig, dwa_command
from vo_gym.core.generators import random_scenario
from vo_gym.core.global_path import plan_global_path
from vo_gym.core.scenarios import get_scenario
from vo_gym.sim.dwa_fast import dwa_fast

SMALL = DWAConfig(vx_samples=3, vtheta_samples=5, sim_granularity=0.1, sim_time=1.0)
CONFIGS = [
    DWAConfig(),  # BARN's
    SMALL.replace(escape_vel=-0.2, speed_scale=0.5, in_place_rotations=False),
    SMALL.replace(vx_samples=1, vtheta_samples=1, occdist_scale=0.0, heading_lookahead=0.0),
    SMALL.replace(acc_lim_x=1.0, min_vel_x=-0.2, pdist_scale=2.0, escape_vel=-0.1),
    DWAConfig(pdist_scale=0.0, inflation_radius=0.215, cost_scaling_factor=3.0),
]


def _batch(seed: int, n: int):
    """``n`` robots on a mix of scenarios (two BARN worlds read through a field, the paper's A3 and a walled
    random scene read exactly), near their global paths (some touching an obstacle already), with
    random headings and velocities."""
    rng = np.random.default_rng(seed)
    scs = [
        get_scenario("barn:3"),
        get_scenario("barn:150"),
        get_scenario("paper-a3"),
        random_scenario(rng, 12, arena=2.0),
    ]
    paths = [plan_global_path(sc, 0.3).points for sc in scs]
    which = rng.integers(0, len(scs), n)
    rows = []
    for k in which:
        p = paths[k][rng.integers(len(paths[k]))]
        rows.append(p + rng.normal(0.0, 0.35, 2))
    xy = np.array(rows)
    state = make_state(
        xy[:, 0], xy[:, 1], rng.uniform(-4, 4, n), rng.uniform(-0.1, 0.6, n), rng.uniform(-2, 2, n)
    )
    cl = ScenarioClearance()
    slot, field, circles, bounds = cl.rows_for(scs)
    cl.set((slot[which], field[which], circles[:, which], bounds[which]))
    goal = np.array([scs[k].goal for k in which])
    path = [paths[k] for k in which]
    local = np.array([paths[k][min(len(paths[k]) - 1, int(rng.integers(0, len(paths[k]))))] for k in which])
    return state, goal, path, local, cl, field[which]


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("cfg", CONFIGS, ids=range(len(CONFIGS)))
def test_the_compiled_dwa_equals_the_core_kernel(seed, cfg):
    state, goal, path, local, cl, field = _batch(seed, 60)
    assert field.any() and not field.all()  # both kinds of clearance in one call
    fallbacks = 0
    for p, lg in ((path, local), (None, None)):
        v, w, info = dwa_command(state, cfg, goal, p, cl, indexed=True, local_goal=lg)
        fv, fw, finfo = dwa_fast(state, cfg, goal, p, cl, local_goal=lg)
        np.testing.assert_allclose(fv, v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fw, w, rtol=0, atol=1e-12)
        for key in ("admissible", "fallback", "escape"):
            np.testing.assert_array_equal(finfo[key], info[key], err_msg=key)
        np.testing.assert_allclose(finfo["cost"], info["cost"], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(finfo["min_clearance"], info["min_clearance"], rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(finfo["local_goal"], info["local_goal"])
        fallbacks += int(info["fallback"].sum())
    if seed == 0 and cfg is CONFIGS[0]:
        assert fallbacks > 0  # the robots touching an obstacle take the fallback in both


def test_one_robot_equals_its_row_in_a_batch():
    state, goal, path, local, cl, _ = _batch(5, 8)
    v, w, info = dwa_fast(state, DWAConfig(), goal, path, cl, local_goal=local)
    slot, field, circles, bounds = cl.slot, cl.field, cl.circles, cl.bounds
    for i in range(8):
        one = ScenarioClearance()
        one.atlas = cl.atlas
        one.set((slot[i : i + 1], field[i : i + 1], circles[:, i : i + 1], bounds[i : i + 1]))
        vi, wi, ii = dwa_fast(state[i], DWAConfig(), goal[i], [path[i]], one, local_goal=local[i])
        assert (vi[0], wi[0], ii["cost"][0]) == (v[i], w[i], info["cost"][i])


def test_bad_input_is_one_line():
    state, goal, path, local, cl, _ = _batch(0, 4)
    cfg = DWAConfig()
    with pytest.raises(ValueError, match="cfg must be a DWAConfig, got dict"):
        dwa_fast(state, {}, goal, path, cl, local_goal=local)
    with pytest.raises(ValueError, match="clearance must be a ScenarioClearance without moving circles"):
        dwa_fast(state, cfg, goal, path, lambda x, y, rows: x, local_goal=local)
    moving = ScenarioClearance()
    moving.set(cl.rows_for([get_scenario("paper-a3")] * 4), moving=(np.zeros((4, 1)),) * 3)
    with pytest.raises(ValueError, match="without moving circles"):
        dwa_fast(state, cfg, goal, path, moving, local_goal=local)
    with pytest.raises(ValueError, match="needs local_goal with a path"):
        dwa_fast(state, cfg, goal, path, cl)
    with pytest.raises(ValueError, match=r"path must hold one \(M, 2\) array per robot \(4\), got 3"):
        dwa_fast(state, cfg, goal, path[:3], cl, local_goal=local)
    with pytest.raises(ValueError, match=r"the clearance's rows \(4\) must be the 3 robots of the call"):
        dwa_fast(state[:3], cfg, goal[:3], None, cl)
