"""The pymunk world, the obstacles' motion and the controller (vo_gym.sim.world)."""

import copy
import math
import pickle

import numpy as np
import pymunk
import pytest

from vo_gym.core.config import FieldConfig, RobotConfig
from vo_gym.core.forces import direction_xy, lambda_weights, step_direction
from vo_gym.core.scenarios import Scenario
from vo_gym.sim.world import OBSTACLE, ROBOT, WALL, Controller, ObstacleMotion, World


def _scenario(centers, radii, start=(0.0, 0.0), goal=(3.0, 0.0), velocities=None, bounds=None):
    return Scenario(
        name="t",
        start=np.array(start),
        goal=np.array(goal),
        centers=np.array(centers, dtype=float).reshape(-1, 2),
        radii=np.array(radii, dtype=float),
        velocities=velocities,
        bounds=bounds,
    )


# -- the space ---------------------------------------------------------------------------------------


def test_world_builds_a_fresh_space(paper_robot):
    sc = _scenario([[1.0, 1.0], [2.0, -1.0]], [0.2, 0.0], bounds=(-1, -2, 4, 2))
    w1 = World(sc, paper_robot)
    w2 = World(sc, paper_robot)
    assert w1.space is not w2.space
    assert tuple(w1.space.gravity) == (0.0, 0.0) and w1.space.damping == 1.0
    assert w1.body.body_type == pymunk.Body.DYNAMIC and w1.body.moment == math.inf
    assert w1.shape.radius == pytest.approx(0.15) and w1.shape.collision_type == ROBOT
    assert [s.collision_type for s in w1.obstacle_shapes] == [OBSTACLE, OBSTACLE]
    assert [s.radius for s in w1.obstacle_shapes] == [0.2, 0.0]
    assert len(w1.wall_shapes) == 4 and all(s.collision_type == WALL for s in w1.wall_shapes)
    assert all(s.body.body_type == pymunk.Body.STATIC for s in w1.obstacle_shapes)
    assert [tuple(s.offset) for s in w1.obstacle_shapes] == [(1.0, 1.0), (2.0, -1.0)]
    assert w1.position == (0.0, 0.0) and w1.time == 0.0 and w1.contacts == 0


def test_move_without_contact_lands_exactly_on_the_target(paper_robot):
    w = World(_scenario([[3.0, 3.0]], [0.1]), paper_robot, dt=0.1, substeps=7)
    x, y = 0.0, 0.0
    for k in range(30):
        tx, ty = x + 0.1 * math.cos(0.3 * k), y + 0.1 * math.sin(0.3 * k)
        assert w.move_to(tx, ty) is False
        assert w.position == (tx, ty)
        assert tuple(w.body.position) == (tx, ty)
        x, y = tx, ty
    assert w.time == pytest.approx(3.0)
    assert w.contacts == 0


def test_driving_into_an_obstacle_is_a_contact(paper_robot):
    w = World(_scenario([[0.5, 0.0]], [0.2]), paper_robot, substeps=4)
    contacts = [w.move_to(w.px + 0.1, w.py) for _ in range(5)]
    # the surfaces meet after 0.15 m: the second step
    assert contacts[0] is False and contacts[1] is True
    assert w.contacts >= 1
    # pymunk resolved the contact: the robot does not end inside the obstacle by more than a step
    assert math.hypot(w.px - 0.5, w.py) > 0.35 - 0.1


def test_no_tunnelling_past_a_point_between_substeps(paper_robot):
    """A point at 0.9 R from the robot's line, passed in one step of R: pymunk alone (one sub-step,
    contacts at the step's end only) misses it; the closed-form check does not."""
    R = paper_robot.radius
    robot = RobotConfig(diameter=0.3, step=0.15, margin=0.0)
    sc = _scenario([[0.075, 0.9 * R]], [0.0], start=(0.0, 0.0), goal=(3.0, 0.0))
    w = World(sc, robot, substeps=1)
    w2 = World(sc, robot, substeps=1)
    # both ends of the move are farther than R from the point
    assert math.hypot(0.075, 0.9 * R) > R and math.hypot(0.075 - 0.15, 0.9 * R) > R
    w.space.step(1e-9)  # (a pymunk step at rest: no contact at the start)
    assert w.contacts == 0
    assert w.move_to(0.15, 0.0) is True
    # what pymunk alone would report: the overlap happens only in the middle of the move
    w2.body.velocity = (1.5, 0.0)
    w2.space.step(0.1)
    assert w2.contacts == 0


def test_no_tunnelling_randomised(paper_robot):
    """Random straight moves of at most R among random circles: overlap mid-move is always reported."""
    rng = np.random.default_rng(0)
    R = paper_robot.radius
    for _ in range(200):
        c = rng.uniform(-0.4, 0.4, 2)
        r = float(rng.uniform(0.0, 0.2))
        start = np.array([-0.3, rng.uniform(-0.3, 0.3)])
        if np.hypot(*(start - c)) <= r + R:
            continue
        ang = rng.uniform(-0.5, 0.5)
        end = start + R * np.array([math.cos(ang), math.sin(ang)])
        w = World(_scenario([c], [r], start=start, goal=(5.0, 5.0)), paper_robot, substeps=1)
        hit = w.move_to(float(end[0]), float(end[1]))
        # the exact answer: the segment's distance to the centre against r + R
        d = end - start
        s = np.clip(np.dot(c - start, d) / np.dot(d, d), 0, 1)
        overlap = np.hypot(*(start + s * d - c)) < r + R
        if overlap:
            assert hit


def test_walls_are_contacts(paper_robot):
    sc = _scenario([], [], start=(0.0, 0.0), goal=(0.5, 0.0), bounds=(-1.0, -1.0, 1.0, 1.0))
    w = World(sc, paper_robot)
    hits = [w.move_to(w.px + 0.1, w.py) for _ in range(9)]
    # the move to x = 0.9 brings the robot's surface to 1.05 > 1: the ninth move
    assert hits.index(True) == 8
    assert w.wall_contacts >= 1 and w.contacts >= 1


def test_a_robot_pushed_into_a_wall_ends_every_step_inside_the_arena():
    """Driven 0.15 m a step into the wall x = 1 (R = 0.15): pymunk alone lets the centre sink in and
    cross; the resolution puts it back at x = 1 - R (less 1e-9 m) after every contact."""
    robot = RobotConfig(diameter=0.3, step=0.15, margin=0.0)
    sc = _scenario([], [], start=(0.5, 0.0), goal=(0.6, 0.0), bounds=(-1.0, -1.0, 1.0, 1.0))
    w = World(sc, robot)
    xs = []
    for _ in range(20):
        hit = w.move_to(w.px + 0.15, w.py + 0.01)
        xs.append(w.px)
        assert w.px <= 1.0 - 0.15 and w.py <= 1.0 - 0.15
    assert hit and xs[-1] == pytest.approx(0.85 - 1e-9, abs=1e-12)
    assert w.py == pytest.approx(0.2, abs=1e-9)  # it slides along the wall


def test_a_robot_pushed_into_an_obstacle_is_put_back_on_its_surface():
    """Straight at a circle of radius 0.1 at (0.3, 0): the contact leaves the robot at distance
    r + R (plus 1e-9 m) on the near side, on the line of the move."""
    robot = RobotConfig(diameter=0.3, step=0.15, margin=0.0)
    sc = _scenario([[0.3, 0.0]], [0.1], start=(0.0, 0.0), goal=(3.0, 0.0))
    w = World(sc, robot)
    for _ in range(10):
        assert w.move_to(w.px + 0.15, w.py) is True
        assert w.px == pytest.approx(0.3 - 0.25 - 1e-9, abs=1e-12) and w.py == 0.0


def test_a_point_obstacle_is_never_crossed_by_repeated_pushes():
    """Pushed 0.15 m a step (= R) at a point just off its line: the robot ends no step over the point;
    it slides round it (below, the side its centre is on), not through it."""
    robot = RobotConfig(diameter=0.3, step=0.15, margin=0.0)
    sc = _scenario([[0.5, 0.02]], [0.0], start=(0.0, 0.0), goal=(3.0, 0.0))
    w = World(sc, robot)
    for _ in range(30):
        w.move_to(w.px + 0.15, w.py)
        assert math.hypot(w.px - 0.5, w.py - 0.02) >= 0.15
        assert w.py < 0.02  # never on the point's far side
    assert w.px > 0.5


def test_resolution_against_an_obstacle_pressing_on_a_wall_keeps_the_wall(paper_robot):
    """Squeezed between a moving obstacle and a wall the robot may overlap the obstacle, never the wall."""
    sc = _scenario(
        [[0.0, 0.0]],
        [0.3],
        velocities=[[2.0, 0.0]],
        start=(0.7, 0.0),
        goal=(0.7, 0.5),
        bounds=(-1.0, -1.0, 1.0, 1.0),
    )
    w = World(sc, paper_robot)
    for _ in range(4):
        w.move_to(w.px, w.py)
        assert -0.85 <= w.px <= 0.85 and -0.85 <= w.py <= 0.85


def test_a_robot_squeezed_between_two_obstacles_goes_to_the_nearest_free_position(paper_robot):
    """Circles of radius 0.1 at (0, 0.2) and (0, -0.2), robot R = 0.15 at (0, 0): pushing it out of one
    pushes it into the other. The nearest free positions are where the inflated circles (radius 0.25)
    meet: (+-0.15, 0)."""
    sc = _scenario([[0.0, 0.2], [0.0, -0.2]], [0.1, 0.1], start=(-0.5, 0.0), goal=(3.0, 0.0))
    w = World(sc, paper_robot)
    x, y = w._resolve(0.0, 0.0, 0.1, 0.0)
    assert x == pytest.approx(0.15, abs=1e-8) and y == pytest.approx(0.0, abs=1e-12)
    assert not w._overlaps(x, y)


def test_moving_obstacle_hits_a_robot_at_rest(paper_robot):
    sc = _scenario([[1.0, 0.0]], [0.2], velocities=[[-1.0, 0.0]], goal=(0.0, 3.0))
    w = World(sc, paper_robot, dt=0.1, substeps=2)
    hits = [w.move_to(w.px, w.py) for _ in range(10)]
    # gap 1 - 0.35 = 0.65 m closed at 1 m/s: contact during the 7th step
    assert hits[:6] == [False] * 6 and hits[6] is True
    assert w.contacts >= 1


def test_kinematic_obstacles_follow_their_motion(paper_robot):
    sc = _scenario([[1.0, 1.0]], [0.1], velocities=[[0.3, 0.0]], goal=(0.0, 3.0), bounds=(-2, -2, 2, 2))
    w = World(sc, paper_robot, dt=0.1)
    for k in range(1, 40):
        w.move_to(w.px, w.py)
        expected = w.motion.positions(0.1 * k)[0]
        np.testing.assert_allclose((w.cx[0], w.cy[0]), expected, atol=1e-12)
        ob = w.obstacle_shapes[0].body
        np.testing.assert_allclose(tuple(ob.position), expected, atol=1e-9)
        assert ob.body_type == pymunk.Body.KINEMATIC


# -- motion ------------------------------------------------------------------------------------------


def test_bounce_motion_stays_inside_and_reflects():
    m = ObstacleMotion([[0.0, 0.0]], [0.5], [[1.0, 0.25]], bounds=(-2.0, -1.0, 2.0, 1.0))
    ts = np.linspace(0, 50, 2001)
    p = np.array([m.positions(t)[0] for t in ts])
    assert p[:, 0].min() >= -1.5 - 1e-12 and p[:, 0].max() <= 1.5 + 1e-12
    assert p[:, 1].min() >= -0.5 - 1e-12 and p[:, 1].max() <= 0.5 + 1e-12
    # x reaches the wall 1.5 at t = 1.5, then comes back: at t = 2, x = 1.0
    np.testing.assert_allclose(m.positions(1.5)[0, 0], 1.5)
    np.testing.assert_allclose(m.positions(2.0)[0], [1.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(m.positions(2.5)[0], [0.5, 0.375], atol=1e-12)
    # the period of x is 2 * 3 / 1 = 6 s
    np.testing.assert_allclose(m.positions(0.7)[0, 0], m.positions(6.7)[0, 0], atol=1e-12)


def test_straight_motion_without_bounds_and_static_obstacles():
    m = ObstacleMotion([[0.0, 0.0], [5.0, 5.0]], [0.1, 0.2], [[1.0, -2.0], [0.0, 0.0]])
    np.testing.assert_allclose(m.positions(3.0), [[3.0, -6.0], [5.0, 5.0]])
    assert m.moving.tolist() == [0] and not m.is_static
    static = ObstacleMotion([[1.0, 2.0]], [0.3], [[0.0, 0.0]])
    assert static.is_static and static.positions(10.0).tolist() == [[1.0, 2.0]]


def test_waypoint_loops():
    m = ObstacleMotion([[0.0, 0.0]], [0.1], [[0.0, 0.0]], loops={0: [[1.0, 0.0], [1.0, 1.0]]}, loop_speed=0.5)
    perimeter = 1.0 + 1.0 + math.sqrt(2.0)
    np.testing.assert_allclose(m.positions(0.0)[0], [0.0, 0.0])
    np.testing.assert_allclose(m.positions(2.0)[0], [1.0, 0.0], atol=1e-12)  # 1 m at 0.5 m/s
    np.testing.assert_allclose(m.positions(3.0)[0], [1.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(m.positions(perimeter / 0.5)[0], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(m.positions(1.3)[0], m.positions(1.3 + perimeter / 0.5)[0], atol=1e-12)
    # the speed of a loop is the obstacle's speed when it has one
    m2 = ObstacleMotion([[0.0, 0.0]], [0.1], [[0.0, 2.0]], loops={0: [[1.0, 0.0]]})
    np.testing.assert_allclose(m2.positions(0.25)[0], [0.5, 0.0], atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(loops={3: [[1, 1]]}), "loops"),
        (dict(loops={0: [[0, 0]]}), "coincide"),
        (dict(loops={0: "abc"}), "loops"),
        (dict(loops={0: [[float("nan"), 1]]}), "finite"),
        (dict(loop_speed=0.0), "loop_speed"),
    ],
)
def test_motion_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ObstacleMotion([[0.0, 0.0]], [0.1], [[0.0, 0.0]], **kwargs)


def test_moving_obstacle_outside_bounds_is_refused():
    with pytest.raises(ValueError, match="does not fit inside the bounds"):
        ObstacleMotion([[1.95, 0.0]], [0.1], [[1.0, 0.0]], bounds=(-2, -2, 2, 2))


@pytest.mark.parametrize(
    "kwargs, name", [(dict(dt=0.0), "dt"), (dict(substeps=0), "substeps"), (dict(substeps=1.5), "substeps")]
)
def test_world_bad_arguments(paper_a3, paper_robot, kwargs, name):
    with pytest.raises(ValueError, match=name):
        World(paper_a3, paper_robot, **kwargs)


def test_world_pickles_and_copies(paper_robot):
    sc = _scenario([[1.0, 0.5]], [0.2], velocities=[[0.0, -0.2]], goal=(3.0, 0.0), bounds=(-2, -2, 4, 2))
    w = World(sc, paper_robot)
    for _ in range(5):
        w.move_to(w.px + 0.1, w.py)
    for clone in (pickle.loads(pickle.dumps(w)), copy.deepcopy(w)):
        assert clone.position == w.position and clone.time == w.time
        assert clone.space is not w.space and tuple(clone.body.position) == w.position
        a = [w2.move_to(w2.px + 0.1, w2.py + 0.02) for w2 in (clone,) for _ in range(8)]
        assert len(a) == 8
    ref = pickle.loads(pickle.dumps(w))
    out1 = [w.move_to(w.px + 0.1, w.py + 0.02) for _ in range(8)]
    out2 = [ref.move_to(ref.px + 0.1, ref.py + 0.02) for _ in range(8)]
    assert out1 == out2 and w.position == ref.position and w.cx == ref.cx


# -- the controller ----------------------------------------------------------------------------------


def _random_inputs(rng, n):
    rho = rng.uniform(-0.05, 3.0, n)
    ang = rng.uniform(-math.pi, math.pi, n)
    dgx, dgy = rng.normal(size=2).tolist()
    return (
        dgx,
        dgy,
        math.sqrt(dgx * dgx + dgy * dgy),
        rho.tolist(),
        np.cos(ang).tolist(),
        np.sin(ang).tolist(),
    )


@pytest.mark.parametrize("field", [FieldConfig(), FieldConfig(zeta=0.7, eta=1.6, rho0=1.5)])
def test_fast_controller_agrees_with_direction_xy(field):
    rng = np.random.default_rng(0)
    fast = Controller(field, 1e-6, "fast")
    core = Controller(field, 1e-6, "core")
    for _ in range(3000):
        n = int(rng.integers(0, 5))
        dgx, dgy, rg, rho, ux, uy = _random_inputs(rng, n)
        lam = float(rng.choice([0.0, 1.0, rng.uniform(0.0, 1.0), rng.uniform(1.0, 4.0)]))
        a = fast.direction(dgx, dgy, rg, (rho, ux, uy), lam)
        b = core.direction(dgx, dgy, rg, (rho, ux, uy), lam)
        assert a[2] == b[2]
        assert a[0] == pytest.approx(b[0], abs=1e-13) and a[1] == pytest.approx(b[1], abs=1e-13)
        if not a[2]:
            assert math.hypot(a[0], a[1]) == pytest.approx(1.0, abs=1e-12)


def test_controller_matches_step_direction():
    rng = np.random.default_rng(1)
    field = FieldConfig()
    ctrl = Controller(field)
    for _ in range(200):
        dgx, dgy, rg, rho, ux, uy = _random_inputs(rng, 3)
        lam = float(rng.uniform(0, 2))
        dx, dy, stuck = ctrl.direction(dgx, dgy, rg, (rho, ux, uy), lam)
        cf, cv = lambda_weights(np.array([lam]))
        d, s = step_direction(
            np.array([[dgx, dgy]]),
            np.array([rg]),
            np.array([rho]),
            np.stack((ux, uy), axis=-1)[None],
            cf,
            cv,
            field,
        )
        np.testing.assert_allclose([dx, dy], d[0], atol=1e-13)
        assert stuck == bool(s[0])


def test_controller_edge_cases():
    field = FieldConfig()
    for kernel in Controller.KERNELS:
        c = Controller(field, kernel=kernel)
        # no obstacles: straight at the goal, for any lam including 0
        for lam in (0.0, 0.5, 1.0, 3.0):
            dx, dy, stuck = c.direction(3.0, 4.0, 5.0, ([], [], []), lam)
            assert (dx, dy, stuck) == pytest.approx((0.6, 0.8, False))
        # lam = 0 with the virtual obstacle out of range (rho_vo > rho0): the plain field, no NaN
        dx, dy, stuck = c.direction(6.0, 0.0, 6.0, ([2.5], [0.0], [1.0]), 0.0)
        assert not stuck and math.isfinite(dx) and dx > 0
        # an exact zero of the force: attraction 6 against a repulsion of 6, virtual obstacle out of range
        dx, dy, stuck = c.direction(6.0, 0.0, 6.0, ([0.5], [-1.0], [0.0]), 0.5)
        assert stuck and (dx, dy) == (0.0, 0.0)
        # inside an obstacle (rho < 0): a large finite push
        dx, dy, stuck = c.direction(1.0, 0.0, 1.0, ([-0.1], [0.0], [1.0]), 0.5)
        assert not stuck and dy == pytest.approx(1.0, abs=1e-6)


def test_controller_weights_are_lambda_weights():
    c = Controller(FieldConfig())
    for lam in np.concatenate(([0.0, 1.0], np.random.default_rng(3).uniform(0, 5, 500))):
        cf, cv = lambda_weights(np.array([lam]))
        assert c.weights(float(lam)) == (float(cf[0]), float(cv[0]))


def test_controller_bad_kernel():
    with pytest.raises(ValueError, match="kernel"):
        Controller(FieldConfig(), kernel="gpu")


def test_direction_xy_reference_still_has_the_expected_signature():
    """The fast kernel mirrors direction_xy: the reference must stay callable the same way."""
    out = direction_xy(
        np.array([1.0]),
        np.array([0.0]),
        np.array([1.0]),
        np.zeros((0, 1)),
        np.zeros((0, 1)),
        np.zeros((0, 1)),
        np.array([1.0]),
        np.array([1.0]),
        FieldConfig(),
    )
    assert out[0][0] == pytest.approx(1.0)


def _reference_positions(m, t):
    """The closed-form motion with every quantity recomputed at each call (the formulation that
    ObstacleMotion.positions precomputes): the reference."""
    out = m.centers.copy()
    line = np.array([i for i in m.moving if i not in m._loops], dtype=np.intp)
    if line.size:
        p = m.centers[line] + m.velocities[line] * t
        if m.bounds is not None:
            xmin, ymin, xmax, ymax = m.bounds
            r = m.radii[line]
            lo = np.stack((xmin + r, ymin + r), axis=1)
            hi = np.stack((xmax - r, ymax - r), axis=1)
            span = hi - lo
            with np.errstate(invalid="ignore", divide="ignore"):
                u = np.mod(p - lo, 2.0 * span)
                folded = lo + np.where(u <= span, u, 2.0 * span - u)
            p = np.where(span > 0, folded, lo)
        out[line] = p
    for i, (ring, cum, speed) in m._loops.items():
        s = (speed * t) % cum[-1]
        k = min(int(np.searchsorted(cum, s, side="right")) - 1, len(cum) - 2)
        seg = cum[k + 1] - cum[k]
        f = 0.0 if seg == 0 else (s - cum[k]) / seg
        out[i] = ring[k] + f * (ring[k + 1] - ring[k])
    return out


def test_positions_are_bitwise_the_reference_formulation():
    """Bouncing lines (one with a zero span: it fills the arena's height), free lines, loops, static ones."""
    rng = np.random.default_rng(21)
    bounds = (-3.0, -2.0, 3.0, 2.0)
    centers = [[0.0, 0.0], [1.0, -1.0], [-2.0, 1.5], [0.5, 0.0], [2.0, 1.0], [-1.0, -1.0]]
    radii = [0.3, 0.2, 0.4, 2.0, 0.1, 0.25]  # obstacle 3: 4 m across in a 4 m tall arena
    vel = [[0.7, -0.4], [0.0, 0.0], [-1.3, 0.2], [0.3, 0.5], [0.0, 0.0], [0.1, 0.9]]
    loops = {4: [[2.5, -1.5], [0.0, -1.0]]}
    for kw in ({"bounds": bounds, "loops": loops}, {"bounds": None}, {"bounds": bounds}):
        m = ObstacleMotion(centers, radii, vel, **kw)
        for t in [0.0, 0.1, 1.0, 7.3, 123.456, *rng.uniform(0, 500, 200).tolist()]:
            assert m.positions(t).tobytes() == _reference_positions(m, t).tobytes()
    m = ObstacleMotion(centers, radii, vel, bounds=bounds)
    assert m.positions(3.7)[3, 1] == -2.0 + 2.0  # a zero span stays at lo


# -- many obstacles: the world with an index --------------------------------------------------------------


def _pushes(world, rng, n=250, drift=False):
    """Random moves of a step (some straight into the obstacles; with ``drift`` mostly along +x, into the
    obstacles there); the positions and contacts."""
    out = []
    for _ in range(n):
        ang = rng.normal(0.0, 0.8) if drift else rng.uniform(0, 2 * np.pi)
        hit = world.move_to(world.px + 0.1 * np.cos(ang), world.py + 0.1 * np.sin(ang))
        out.append((world.px, world.py, hit, world.contacts))
    return out


def test_an_indexed_world_moves_and_resolves_as_the_per_obstacle_world(monkeypatch, paper_robot):
    """A box of 300 circles (an index, INDEX_MIN_CIRCLES = 64) and the same world with the index switched off:
    the same positions, contacts and resolutions, move after move."""
    import vo_gym.sim.index as index_module

    rng = np.random.default_rng(0)
    centers = rng.uniform(-2.0, 2.0, (300, 2))
    keep = np.hypot(*centers.T) > 0.4
    sc = _scenario(centers[keep], rng.uniform(0.02, 0.12, keep.sum()), bounds=(-2.2, -2.2, 2.2, 2.2))
    runs = []
    for threshold in (64, 10**9):
        monkeypatch.setattr(index_module, "INDEX_MIN_CIRCLES", threshold)
        w = World(sc, paper_robot)
        assert (w.index is not None) == (threshold == 64)
        runs.append(_pushes(w, np.random.default_rng(1)))
    assert runs[0] == runs[1] and sum(h for _, _, h, _ in runs[0]) > 20


def test_an_indexed_world_resolves_a_squeeze_as_the_per_obstacle_world(monkeypatch, paper_robot):
    import vo_gym.sim.index as index_module

    centers = [[0.0, 0.2], [0.0, -0.2]] + [[5.0 + 0.1 * k, 5.0] for k in range(70)]
    sc = _scenario(centers, [0.1] * len(centers), start=(-0.5, 0.0), goal=(3.0, 0.0))
    got = []
    for threshold in (64, 10**9):
        monkeypatch.setattr(index_module, "INDEX_MIN_CIRCLES", threshold)
        w = World(sc, paper_robot)
        got.append((w._resolve(0.0, 0.0, 0.1, 0.0), w._overlaps(0.0, 0.0), w._nearest_free(0.01, 0.0)))
    assert got[0] == got[1] and got[0][0][0] == pytest.approx(0.15, abs=1e-8)


def test_a_restarted_world_steps_as_a_new_one(paper_robot):
    from vo_gym.core.scenarios import get_scenario

    sc = get_scenario("barn:5")
    rng = np.random.default_rng(2)
    used = World(sc, paper_robot)
    assert sum(h for _, _, h, _ in _pushes(used, rng, 100, drift=True)) > 5  # contacts, arbiters: a restart
    used.restart(-2.25, 3.0)
    assert used.time == 0.0 and used.contacts == 0 and used.position == (-2.25, 3.0)
    again = _pushes(used, np.random.default_rng(3), 200, drift=True)
    new = _pushes(World(sc, paper_robot), np.random.default_rng(3), 200, drift=True)
    assert again == new and sum(h for _, _, h, _ in new) > 5
    with pytest.raises(ValueError, match="do not move"):
        World(_scenario([[1.0, 1.0]], [0.1], velocities=[[0.1, 0.0]]), paper_robot).restart(0.0, 0.0)
