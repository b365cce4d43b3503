"""The planner on real worlds: obstacles made of several circles (maps, BARN), the spatial index, and the
mode along a global path; each against its reference (forces.reference_direction with groups,
global_path.lookahead) or against the computation without the index."""

from __future__ import annotations

import numpy as np
import pytest

from vo_gym import FieldConfig, RobotConfig, Scenario, path_fitness, rollout
from vo_gym.core.barn import barn_world, touching_groups
from vo_gym.core.forces import direction_sums, direction_xy, nearest_of_groups, reference_direction
from vo_gym.core.global_path import lookahead, plan_global_path
from vo_gym.core.maps import OccupancyMap, map_scenario
from vo_gym.core.planner import Reading, WorkLimits, rollout_batch
from vo_gym.core.scenarios import get_scenario
from vo_gym.core.spatial import build_index

JACKAL = RobotConfig(diameter=0.43, step=0.1, margin=0.05)
NEAR = FieldConfig(rho0=0.5)
NO_INDEX = WorkLimits(index_above=10**9)  # every circle at every point


def _grouped() -> Scenario:
    """Two walls of three touching circles, a pair, and a lone circle."""
    centers = [[0.0, 0.4], [0.3, 0.4], [0.6, 0.4], [0.0, -0.5], [0.3, -0.5], [0.6, -0.5], [1.5, 0.1],
               [1.5, 0.35], [-1.0, 0.05]]  # fmt: skip
    return Scenario(
        name="walls",
        start=[-2.0, 0.0],
        goal=[2.5, 0.0],
        centers=centers,
        radii=[0.15] * 6 + [0.1, 0.1, 0.05],
        groups=[3, 3, 3, 1, 1, 1, 7, 7, 2],
    )


@pytest.fixture(scope="module")
def depot_cut() -> Scenario:
    """A 6 m x 6 m corner of the depot map."""
    full = map_scenario("depot").occupancy
    data = np.ascontiguousarray(full.data[100:220, 100:220])
    sub = OccupancyMap(
        data=data,
        resolution=full.resolution,
        origin=(full.origin[0] + 100 * full.resolution, full.origin[1] + 100 * full.resolution, 0.0),
        name="depot-cut",
    )
    return map_scenario(sub, seed=3, min_clearance=0.4, min_distance=3.0)


def _scenarios(depot_cut):
    return [
        map_scenario("turtlebot3_world", seed=1, min_clearance=0.3, min_distance=2.0),
        depot_cut,
        _grouped(),
    ]


# -- groups: one push per obstacle --------------------------------------------------------------------


def _assert_follows_reference(res, i, sc, field, push="goal", guide=None, look=1.0, search=2.0):
    """Each step of path ``i`` is ``step`` along the reference direction at its point (within 1e-9)."""
    p = res.path(i)
    stop = len(p) - (2 if res.reached[i] else 1)
    if stop <= 0:
        return 0
    lam = None if np.isinf(res.lam[i]) else np.full(stop, res.lam[i])
    if guide is None:
        d, stuck = reference_direction(
            p[:stop], sc.goal, sc.centers, sc.radii, lam, field, push=push, groups=sc.groups
        )
    else:  # the lookahead point, point after point, with the progress carried along
        prog, rows = 0.0, []
        for k in range(stop):
            target, prog = lookahead(guide, p[k], prog, look, search=search)
            rows.append(
                reference_direction(
                    p[k : k + 1], target, sc.centers, sc.radii, None if lam is None else lam[:1], field,
                    push=push, groups=sc.groups,
                )[0][0]
            )  # fmt: skip
        d, stuck = np.array(rows), np.zeros(stop, dtype=bool)
    assert not stuck.any()
    step = res.robot.step
    np.testing.assert_allclose(p[1 : stop + 1], p[:stop] + step * d, rtol=0, atol=1e-9)
    return stop


def test_grouped_paths_follow_the_reference_field_step_by_step(depot_cut):
    lams = np.array([0.0, 0.3, 0.8, 2.0])
    checked = 0
    for sc in _scenarios(depot_cut):
        assert sc.groups is not None
        for field in (NEAR, FieldConfig()):
            res = rollout(sc, JACKAL, lams, field=field, planner=None, limits=WorkLimits())
            for i in range(len(lams)):
                checked += _assert_follows_reference(res, i, sc, field)
                t = path_fitness(res.path(i), sc.centers, sc.radii, JACKAL, reached=bool(res.reached[i]))
                assert t.min_safe == pytest.approx(res.min_safe[i], abs=1e-9)
                assert t.d == pytest.approx(res.d[i], abs=1e-9)
        classic = rollout(sc, JACKAL, None, field=NEAR)
        checked += _assert_follows_reference(classic, 0, sc, NEAR)
    assert checked > 500


def test_grouped_obstacle_push_reading_follows_the_reference():
    sc = _grouped()
    res = rollout(sc, JACKAL, [0.3, 1.0], reading=Reading(push="obstacle"))
    for i in range(2):
        assert _assert_follows_reference(res, i, sc, sc.field_config, push="obstacle") > 10


def test_one_group_per_circle_is_the_ungrouped_scenario_within_rounding():
    sc = _grouped()
    plain = sc.with_obstacles(sc.centers, sc.radii)
    each = Scenario(name="each", start=sc.start, goal=sc.goal, centers=sc.centers, radii=sc.radii,
                    groups=np.arange(sc.n_obstacles))  # fmt: skip
    lams = np.linspace(0.0, 1.0, 11)
    a, b = rollout(plain, JACKAL, lams), rollout(each, JACKAL, lams)
    np.testing.assert_array_equal(a.reached, b.reached)
    np.testing.assert_array_equal(a.steps, b.steps)
    np.testing.assert_allclose(a.points, b.points, rtol=0, atol=1e-9)
    # one group for a wall pushes less than its circles one by one
    grouped = rollout(sc, JACKAL, lams)
    assert not np.allclose(grouped.min_clearance, a.min_clearance)


def test_nearest_of_groups_by_hand():
    rows = np.array([0, 0, 0, 0, 1, 1, 1])
    groups = np.array([2, 2, 5, 5, 2, 2, 2])
    rho = np.array([0.3, 0.1, 0.2, 0.2, 0.4, 0.4, 0.5])
    # row 0: group 2's second circle; group 5 ties (its first); row 1: group 2 ties (its first)
    np.testing.assert_array_equal(nearest_of_groups(rows, groups, rho), [1, 2, 4])
    np.testing.assert_array_equal(nearest_of_groups(rows[:1], groups[:1], rho[:1]), [0])
    np.testing.assert_array_equal(nearest_of_groups(np.array([0, 1]), np.array([2, 2]), rho[:2]), [0, 1])


def test_direction_sums_equals_direction_xy():
    from vo_gym.core.forces import repulsion_sums

    rng = np.random.default_rng(0)
    m, n = 200, 5
    dgx, dgy = rng.normal(size=m), rng.normal(size=m)
    rho_g = np.hypot(dgx, dgy)
    rho = rng.uniform(-0.1, 1.5, size=(n, m))
    ang = rng.uniform(0, 2 * np.pi, size=(n, m))
    ux, uy = np.cos(ang), np.sin(ang)
    lam = rng.uniform(0, 2, size=m)
    lam[:5] = 0.0
    from vo_gym.core.forces import lambda_weights

    cf, cv = lambda_weights(lam)
    for fc in (FieldConfig(), FieldConfig(eta=2.0, zeta=0.5, rho0=0.8)):
        a = direction_xy(dgx, dgy, rho_g, rho, ux, uy, cf, cv, fc)
        rows = np.repeat(np.arange(m), n)
        sx, sy = repulsion_sums(rows, rho.T.ravel(), ux.T.ravel(), uy.T.ravel(), m, 1 / fc.rho0, 1e-6)
        b = direction_sums(dgx, dgy, rho_g.copy(), rho.min(axis=0), sx, sy, cf, cv, fc)
        np.testing.assert_allclose(a[0], b[0], atol=1e-12)
        np.testing.assert_allclose(a[1], b[1], atol=1e-12)
        np.testing.assert_array_equal(a[2], b[2])


# -- BARN: touching cylinders are one obstacle --------------------------------------------------------


def test_barn_worlds_group_touching_cylinders():
    w = barn_world(0)
    assert w.groups is not None and len(w.groups) == w.n_obstacles
    groups = w.groups
    # every pair of touching cylinders (centres 0.15 m apart) shares a group, no other pair does directly
    d = np.hypot(*(w.centers[:, None] - w.centers[None]).transpose(2, 0, 1))
    touch = d <= 0.15 + 1e-6
    np.fill_diagonal(touch, False)
    i, j = np.nonzero(touch)
    assert (groups[i] == groups[j]).all()
    # the walls (x = -4.425, x = -0.075 and the row at y = 0.075) are one obstacle
    wall = (
        np.isclose(w.centers[:, 0], -4.425)
        | np.isclose(w.centers[:, 0], -0.075)
        | np.isclose(w.centers[:, 1], 0.075)
    )
    assert len(np.unique(groups[wall])) == 1
    # ids number the components in the order of their first circle
    firsts = [int(np.flatnonzero(groups == g)[0]) for g in range(groups.max() + 1)]
    assert firsts == sorted(firsts) and sorted(np.unique(groups)) == list(range(groups.max() + 1))


def test_touching_groups_by_hand():
    centers = np.array([[0.0, 0.0], [0.15, 0.0], [0.3, 0.0], [0.3, 0.15 + 1e-3], [1.0, 1.0], [1.15, 1.15]])
    np.testing.assert_array_equal(touching_groups(centers, np.full(6, 0.075)), [0, 0, 0, 1, 2, 3])
    np.testing.assert_array_equal(touching_groups(centers, np.full(6, 0.08)), [0, 0, 0, 0, 1, 2])
    assert touching_groups(np.zeros((0, 2)), np.zeros(0)).shape == (0,)


# -- the spatial index ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["barn:0", "map:turtlebot3_world"])
def test_index_lists_every_circle_within_reach_and_the_nearest(name):
    from vo_gym.core.scenarios import get_scenario

    sc = get_scenario(name)
    reach = 0.6
    idx = build_index(sc.centers, sc.radii, reach, points=np.vstack((sc.start, sc.goal)))
    lo = np.array(idx.origin) - 1.0
    hi = np.array(idx.origin) + np.array(idx.shape[::-1]) * idx.cell + 1.0
    q = np.random.default_rng(1).uniform(lo, hi, size=(3000, 2))
    b, off = idx.buckets(q[:, 0], q[:, 1])
    rho = np.hypot(q[:, None, 0] - sc.centers[:, 0], q[:, None, 1] - sc.centers[:, 1]) - sc.radii
    assert off.any() and (~off).any()
    for k in range(len(q)):
        listed = idx.flat[idx.start[b[k]] : idx.stop[b[k]]]
        assert idx.flat[idx.stop[b[k]]] == sc.n_obstacles  # the sentinel
        if off[k]:
            assert listed.size == 0 and rho[k].min() > reach
            continue
        need = set(np.flatnonzero(rho[k] <= reach).tolist()) | {int(np.argmin(rho[k]))}
        assert need <= set(listed.tolist())
        assert list(listed) == sorted(listed)
    assert idx.width < sc.n_obstacles


def _same(a, b, atol=1e-9):
    for name in ("reached", "collided", "stuck", "steps", "n_points"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for name in ("length", "min_safe", "alphapath", "d", "end"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=atol, err_msg=name)
    np.testing.assert_array_equal(np.isfinite(a.fitness), np.isfinite(b.fitness))
    ok = np.isfinite(a.fitness)
    np.testing.assert_allclose(a.fitness[ok], b.fitness[ok], rtol=0, atol=atol)
    if a.has_paths:
        np.testing.assert_allclose(a.points, b.points, rtol=0, atol=atol)


@pytest.mark.parametrize("world", [0, 17, 150])
def test_the_index_gives_the_results_without_it_on_barn_worlds(world):
    sc = barn_world(world)
    lams = np.linspace(0.0, 1.0, 21)
    for field in (NEAR, FieldConfig()):
        _same(rollout(sc, JACKAL, lams, field=field), rollout(sc, JACKAL, lams, field=field, limits=NO_INDEX))
    # without groups (each cylinder its own obstacle): the index against the planner over every circle
    plain = sc.with_obstacles(sc.centers, sc.radii)
    _same(rollout(plain, JACKAL, lams, field=NEAR), rollout(plain, JACKAL, lams, field=NEAR, limits=NO_INDEX))


def test_a_small_grouped_scenario_on_the_index_equals_it_without():
    sc = (
        _grouped()
    )  # 9 circles: below index_above, every circle at every point; index_above=0 forces the index
    lams = np.linspace(0.0, 2.0, 9)
    for reading in (None, Reading(push="obstacle")):
        a = rollout(sc, JACKAL, lams, reading=reading)
        b = rollout(sc, JACKAL, lams, reading=reading, limits=WorkLimits(index_above=0))
        _same(a, b, atol=0.0)


def test_the_index_gives_the_results_without_it_on_maps_and_in_batches(depot_cut):
    scs = [barn_world(3), barn_world(40), *_scenarios(depot_cut)[:2]]
    robots = [JACKAL, RobotConfig(diameter=0.3, step=0.05, margin=0.1)]
    rows_sc = [scs[i % 4] for i in range(16)]
    rows_rob = [robots[i % 2] for i in range(16)]
    lam = np.linspace(0.0, 1.0, 16)
    a = rollout_batch(rows_sc, rows_rob, lam, field=NEAR, limits=WorkLimits(chunk=5))
    b = rollout_batch(rows_sc, rows_rob, lam, field=NEAR, limits=NO_INDEX)
    _same(a, b)
    for i in range(16):  # each row is its own rollout, bit for bit
        one = rollout(rows_sc[i], rows_rob[i], lam[i : i + 1], field=NEAR)
        assert a.summary(i) == one.summary(0)
        np.testing.assert_array_equal(a.path(i), one.path(0))


def test_points_off_the_grid_are_scored_over_every_circle(monkeypatch):
    """A path that leaves the index's grid keeps its exact closest approach (found over every circle)."""
    import functools

    from vo_gym.core import planner, spatial
    from vo_gym.core.global_path import GlobalPath

    # the grid reaches only reach (no pad) beyond the circles, the start and the goal
    monkeypatch.setattr(spatial, "build_index", functools.partial(spatial.build_index, pad=0.0))
    monkeypatch.setattr(planner, "_INDEX_CACHE", {})
    ang = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    sc = Scenario(name="ring", start=[0.0, 0.0], goal=[1.5, 0.0], centers=np.c_[1.5 * np.cos(ang) - 2.0,
                  1.5 * np.sin(ang)], radii=np.full(40, 0.1), groups=np.arange(40) // 10)  # fmt: skip
    # a global path out and back: up to y = 6, far beyond the grid, then to the goal
    pts = np.array([[0.0, 0.0], [0.0, 6.0], [1.5, 6.0], [1.5, 0.0]])
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cuts = [pts[:1]] + [a + np.arange(1, 31)[:, None] / 30 * (b - a) for a, b in zip(pts[:-1], pts[1:])]
    dense = np.vstack(cuts)
    cum = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(dense, axis=0).T))))
    path = GlobalPath(points=dense, cumulative=cum, length=float(cum[-1]), inflation=0.3, resolution=0.1)
    assert seg.sum() == pytest.approx(path.length)
    robot = RobotConfig(diameter=0.3, step=0.1, margin=0.05)
    for reading in (None, Reading(push="obstacle")):
        a = rollout(sc, robot, [0.0, 0.5, 2.0], field=NEAR, guide=path, lookahead=0.5, reading=reading)
        b = rollout(sc, robot, [0.0, 0.5, 2.0], field=NEAR, guide=path, lookahead=0.5, reading=reading,
                    limits=NO_INDEX)  # fmt: skip
        if reading is None:
            assert a.path(0)[:, 1].max() > 5.0 and a.reached.all()
        _same(a, b)


def test_work_limits_bound_the_gathered_blocks():
    lim = WorkLimits(block_bytes=120 * 45 * 10)
    assert lim.block_chunk(45) == 10 and lim.block_chunk(0) == 450 and lim.block_chunk(10**9) == 1
    assert WorkLimits().block_chunk(45) == WorkLimits().chunk
    a = rollout(barn_world(5), JACKAL, np.linspace(0, 1, 23), field=NEAR, record_paths=False, limits=lim)
    b = rollout(barn_world(5), JACKAL, np.linspace(0, 1, 23), field=NEAR, record_paths=False)
    np.testing.assert_array_equal(a.fitness, b.fitness)
    with pytest.raises(ValueError, match="beyond the cap"):
        rollout(barn_world(5), JACKAL, [0.5], limits=WorkLimits(max_bytes=50_000))
    for bad in ({"index_above": -1}, {"block_bytes": 0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            WorkLimits(**bad)


# -- along a global path -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def barn_guides():
    return {w: plan_global_path(barn_world(w), JACKAL.radius, margin=JACKAL.margin) for w in (0, 6, 12)}


def test_along_a_global_path_follows_the_reference_lookahead_step_by_step(barn_guides):
    for w, path in barn_guides.items():
        sc = barn_world(w)
        res = rollout(sc, JACKAL, [0.2, 0.9], field=NEAR, guide=path, lookahead=0.8, search=1.5)
        assert res.guide is path and res.summary(0)["mode"] == "global-path"
        for i in range(2):
            assert _assert_follows_reference(res, i, sc, NEAR, guide=path, look=0.8, search=1.5) > 50
        # the fitness and the reaching are the goal's
        t = path_fitness(res.path(0), sc.centers, sc.radii, JACKAL, reached=bool(res.reached[0]))
        assert t.d == pytest.approx(res.d[0], abs=1e-9)
    # on a circle scenario of the paper too (the planner over every circle)
    sc = Scenario(name="two", start=[-2.0, 0.0], goal=[2.0, 0.0], centers=[[0.0, 0.05], [1.0, -0.4]],
                  radii=[0.3, 0.1])  # fmt: skip
    path = plan_global_path(sc, 0.15, margin=0.1)
    robot = RobotConfig(diameter=0.3, step=0.1, margin=0.1)
    res = rollout(sc, robot, [0.0, 0.5, 3.0], guide=path, lookahead=0.5)
    for i in range(3):
        assert _assert_follows_reference(res, i, sc, sc.field_config, guide=path, look=0.5) > 10
    assert res.reached[:2].all()


def test_the_global_path_reaches_where_the_direct_field_is_stuck(barn_guides):
    direct = rollout(barn_world(0), JACKAL, [0.5], field=NEAR)
    along = rollout(barn_world(0), JACKAL, [0.5], field=NEAR, guide=barn_guides[0])
    assert not direct.reached[0] and along.reached[0]
    assert direct.summary(0)["mode"] == "direct" and direct.guide is None


def test_guided_batch_rows_equal_single_rollouts(barn_guides):
    worlds = [0, 6, 12, 6]
    scs = [barn_world(w) for w in worlds]
    guides = [barn_guides[w] for w in worlds]
    look = np.array([0.6, 1.0, 1.4, 0.8])
    lam = np.array([0.1, 0.5, 0.9, 0.5])
    res = rollout_batch(scs, JACKAL, lam, field=NEAR, guide=guides, lookahead=look, search=2.0)
    assert [res.summary(i)["mode"] for i in range(4)] == ["global-path"] * 4
    for i in range(4):
        one = rollout(scs[i], JACKAL, lam[i : i + 1], field=NEAR, guide=guides[i], lookahead=look[i])
        assert res.summary(i) == one.summary(0)
        np.testing.assert_array_equal(res.path(i), one.path(0))
    # mixed rows: direct ones beside guided ones
    mixed = rollout_batch(scs[:2], JACKAL, lam[:2], field=NEAR, guide=[None, guides[1]])
    assert mixed.guides == (None, guides[1])
    assert mixed.summary(0) == rollout(scs[0], JACKAL, lam[:1], field=NEAR).summary(0)


def test_guide_plan_is_planned_once_per_scenario_and_robot(barn_guides):
    sc = barn_world(6)
    a = rollout(sc, JACKAL, [0.5], field=NEAR, guide="plan")
    b = rollout(sc, JACKAL, [0.5], field=NEAR, guide="plan")
    assert a.guide is b.guide
    np.testing.assert_array_equal(a.guide.points, barn_guides[6].points)


def test_reroll_keeps_the_global_path(barn_guides):
    from vo_gym.core.planner import reroll

    res = rollout(barn_world(0), JACKAL, [0.2, 0.6], field=NEAR, guide=barn_guides[0], record_paths=False)
    again = reroll(res, 1)
    assert again.guide is res.guide and again.fitness[0] == res.fitness[1]


def test_the_default_mode_is_unchanged():
    a = rollout("paper-a3", RobotConfig(diameter=0.3, step=0.1, margin=0.113), [0.46])
    assert a.guide is None and a.summary(0)["mode"] == "direct"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"guide": "straight"}, "guide must be None, 'plan' or a GlobalPath"),
        ({"guide": "plan", "lookahead": 0.0}, "lookahead must be"),
        ({"guide": "plan", "search": -1.0}, "search must be"),
    ],
)
def test_bad_guide_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        rollout(barn_world(0), JACKAL, [0.5], **kwargs)


def test_bad_guide_arguments_in_batches():
    with pytest.raises(ValueError, match="guide must be one item or a sequence of 2"):
        rollout_batch(barn_world(0), JACKAL, [0.1, 0.2], guide=[None])
    with pytest.raises(ValueError, match="lookahead must be finite and > 0"):
        rollout_batch(barn_world(0), JACKAL, [0.1, 0.2], guide="plan", lookahead=[1.0, -1.0])
    with pytest.raises(ValueError, match="search must be a number or 2 numbers"):
        rollout_batch(barn_world(0), JACKAL, [0.1, 0.2], guide="plan", search=[1.0, 1.0, 1.0])


# -- Algorithm 2 on a set of worlds --------------------------------------------------------------------


def test_algorithm2_set_scores_every_lam_on_every_world_in_one_call(barn_guides):
    from vo_gym.core.algorithm2 import algorithm2, algorithm2_set, penalised_fitness

    worlds = [barn_world(w) for w in (0, 6, 12)]
    guides = [barn_guides[w] for w in (0, 6, 12)]
    out = algorithm2_set(JACKAL, worlds, resolution=0.25, field=NEAR, guide=guides)
    G = out.grid.size
    assert G == 5 and len(out.per_scenario.rollout) == 3 * G
    # the set's score of each lam is the mean of the worlds' penalised fitness, each world as rolled alone
    rows = []
    for s, (w, sc) in enumerate(zip((0, 6, 12), worlds)):
        one = rollout(sc, JACKAL, out.grid, field=NEAR, guide=barn_guides[w], record_paths=False)
        rows.append(penalised_fitness(one))
        np.testing.assert_array_equal(out.per_scenario.rollout.fitness[s * G : (s + 1) * G], one.fitness)
        try:
            best = algorithm2(JACKAL, sc, resolution=0.25, field=NEAR, guide=barn_guides[w])
            assert out.per_scenario.lam[s] == best.lam
        except ValueError:
            assert not out.per_scenario.found[s]
    np.testing.assert_allclose(out.score, np.mean(rows, axis=0), rtol=0, atol=1e-9)
    assert out.lam == out.grid[int(np.argmin(out.score))] and 0.0 <= out.success[out.index] <= 1.0
    with pytest.raises(ValueError, match="guide must be one item or one per robot"):
        algorithm2_set(JACKAL, worlds, resolution=0.5, guide=[None])


# -- rows with their own gains, and classic rows, in one batch ------------------------------------------


def test_batch_rows_with_their_own_gains_and_classic_rows_equal_single_rollouts(barn_guides):
    scs = [barn_world(0), barn_world(6), get_scenario("paper-a3")]
    fields = [FieldConfig(rho0=0.5), None, FieldConfig(eta=2.0, rho0=1.0)]
    rows_sc = [sc for sc in scs for _ in range(3)]
    lam = np.array([np.inf, 0.3, 0.6] * 3)  # inf: the classic APF, as rollout(lam=None) reports it
    row_fields = [fields[k] for _ in scs for k in range(3)]
    for guide in (None, "plan"):
        res = rollout_batch(rows_sc, JACKAL, lam, field=row_fields, guide=guide)
        assert len(res.distinct_fields) == 3  # None is each scenario's own gains: the defaults here
        assert res.fields[1] == rows_sc[1].field_config and res.fields[2] == fields[2]
        for i, (sc, f) in enumerate(zip(rows_sc, row_fields)):
            one = rollout(sc, JACKAL, None if np.isinf(lam[i]) else lam[i : i + 1], field=f, guide=guide)
            assert res.summary(i) == one.summary(0), (guide, i)
            np.testing.assert_array_equal(res.path(i), one.path(0))


def test_bad_per_row_gains_and_lambdas():
    with pytest.raises(ValueError, match="field must be one FieldConfig or a sequence of 2"):
        rollout_batch(barn_world(0), JACKAL, [0.1, 0.2], field=[NEAR])
    with pytest.raises(ValueError, match="field must be a FieldConfig or None, got 3"):
        rollout_batch(barn_world(0), JACKAL, [0.1, 0.2], field=[NEAR, 3])
    with pytest.raises(ValueError, match=r"lam must be finite or \+inf \(the classic APF\), got -inf"):
        rollout_batch(barn_world(0), JACKAL, [0.1, -np.inf])
    with pytest.raises(ValueError, match="lam must be finite, got inf at index 0"):
        rollout(barn_world(0), JACKAL, [np.inf])


def test_a_rollout_records_its_global_path_lookahead_and_search(barn_guides):
    """rollout's result names what it followed (what reroll rolls out again); straight to the goal: the
    defaults."""
    from vo_gym.core.planner import DEFAULT_LOOKAHEAD, DEFAULT_SEARCH, reroll

    res = rollout(
        barn_world(0), JACKAL, [0.2, 0.6], field=NEAR, guide=barn_guides[0], lookahead=0.7, search=1.2
    )
    assert (res.guide, res.lookahead, res.search) == (barn_guides[0], 0.7, 1.2)
    again = reroll(res, [1])
    assert (again.guide, again.lookahead, again.search) == (barn_guides[0], 0.7, 1.2)
    np.testing.assert_array_equal(again.path(0), res.path(1))
    plain = rollout(barn_world(0), JACKAL, [0.2], field=NEAR)
    assert (plain.guide, plain.lookahead, plain.search) == (None, DEFAULT_LOOKAHEAD, DEFAULT_SEARCH)
