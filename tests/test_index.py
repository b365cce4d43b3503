"""vo_gym.sim.index (the bucket grid over a scenario's circles) and vo_gym.sim.sensing.sense_indexed (sensing
through it, per obstacle group), against the per-circle functions over every circle."""

import math

import numpy as np
import pytest

from vo_gym.core.geometry import segment_hits_circle
from vo_gym.core.scenarios import Scenario, get_scenario
from vo_gym.sim import index as index_module
from vo_gym.sim.index import IndexAtlas, ObstacleIndex, index_for, swept_hits, uses_index
from vo_gym.sim.sensing import (
    Lidar,
    _poly_atan2,
    exact_directions_batch,
    exact_geometry_batch,
    sense_indexed,
)

NO_WALLS = (-math.inf, -math.inf, math.inf, math.inf)


def _scene(rng, n, groups=False, radius=(0.0, 0.3), box=4.0):
    centers = rng.uniform(-box, box, (n, 2))
    radii = rng.uniform(*radius, n)
    g = rng.integers(0, max(1, n // 5), n) * 7 + 3 if groups else None  # sparse, unordered ids
    return centers, radii, g


# -- the grid -----------------------------------------------------------------------------------------


def test_every_circle_is_in_the_cell_of_its_centre_once_in_index_order():
    rng = np.random.default_rng(0)
    for n in (1, 5, 64, 700):
        c, r, _ = _scene(rng, n)
        ix = ObstacleIndex(c, r)
        assert sorted(ix.items.tolist()) == list(range(n))
        assert ix.cell_start[0] == 0 and ix.cell_start[-1] == n and len(ix.cell_start) == ix.nx * ix.ny + 1
        assert ix.cell >= 2 * ix.rmax and ix.nx * ix.ny <= 4 * n + 16
        for cell in range(ix.nx * ix.ny):
            members = ix.items[ix.cell_start[cell] : ix.cell_start[cell + 1]]
            assert np.all(np.diff(members) > 0)  # increasing within a cell
            i, j = cell % ix.nx, cell // ix.nx
            ci = np.clip(np.floor((c[members, 0] - ix.x0) / ix.cell), 0, ix.nx - 1)
            cj = np.clip(np.floor((c[members, 1] - ix.y0) / ix.cell), 0, ix.ny - 1)
            assert np.all(ci == i) and np.all(cj == j)


def test_groups_become_dense_ranks_in_the_order_of_the_ids():
    ix = ObstacleIndex([[0, 0], [1, 0], [2, 0], [3, 0]], [0.1] * 4, groups=[40, 3, 40, 17])
    assert ix.gid.tolist() == [2, 0, 2, 1] and ix.group_ids.tolist() == [3, 17, 40] and ix.n_groups == 3
    plain = ObstacleIndex([[0, 0], [1, 0]], [0.1, 0.2])
    assert plain.gid.tolist() == [0, 1] and plain.n_groups == 2


def test_near_lists_exactly_the_circles_within_the_distance_in_index_order():
    rng = np.random.default_rng(1)
    for _ in range(40):
        c, r, _ = _scene(rng, int(rng.integers(1, 300)))
        ix = ObstacleIndex(c, r)
        for _ in range(10):
            x, y = rng.uniform(-6, 6, 2)
            d = float(rng.choice([0.0, 0.05, 0.5, 2.0, 20.0]))
            a, b = x - c[:, 0], y - c[:, 1]
            expected = np.flatnonzero(np.sqrt(a * a + b * b) - r < d)
            np.testing.assert_array_equal(ix.near(x, y, d), expected)


def test_one_circle_and_a_line_of_circles():
    one = ObstacleIndex([[1.0, 2.0]], [0.0])
    assert (
        one.nx == one.ny == 1 and one.near(1.0, 2.5, 0.6).tolist() == [0] and not one.near(1, 2.5, 0.5).size
    )
    line = ObstacleIndex(np.column_stack((np.arange(1000) * 0.01, np.zeros(1000))), np.full(1000, 0.001))
    assert line.ny == 1 and line.nx * line.ny <= 4 * 1000 + 16
    assert line.near(5.0, 0.0, 0.0105).tolist() == [499, 500, 501]


def test_index_for_is_cached_by_content():
    sc = get_scenario("barn:3")
    copy = Scenario(
        name="copy", start=(0.0, 1.0), goal=(1.0, 1.0), centers=sc.centers, radii=sc.radii, groups=sc.groups
    )
    assert index_for(sc) is index_for(copy) is index_for(sc)
    plain = Scenario(name="plain", start=(0.0, 1.0), goal=(1.0, 1.0), centers=sc.centers, radii=sc.radii)
    assert index_for(plain) is not index_for(sc) and index_for(plain).n_groups == sc.n_obstacles
    assert index_for(sc).n_groups == len(np.unique(sc.groups)) < sc.n_obstacles  # BARN's touching cylinders


def test_the_cache_is_bounded(monkeypatch):
    monkeypatch.setattr(index_module, "CACHE_SIZE", 3)
    monkeypatch.setattr(index_module, "_cache", index_module.OrderedDict())
    scs = [Scenario(name="s", start=(0, 0), goal=(5, 5), centers=[(1.0, k)], radii=[0.1]) for k in range(5)]
    for sc in scs:
        index_for(sc)
    assert len(index_module._cache) == 3


def test_which_scenarios_use_an_index():
    assert not uses_index(get_scenario("paper-a3"))
    assert uses_index(get_scenario("barn:0")) and uses_index(get_scenario("map:tb3_sandbox"))
    few = Scenario(
        name="g", start=(0, 0), goal=(3, 0), centers=[(1, 1), (2, 1)], radii=[0.1, 0.1], groups=[0, 0]
    )
    assert uses_index(few)
    moving = Scenario(
        name="m", start=(0, 0), goal=(3, 0), centers=[(1, 1), (2, 1)], radii=[0.1, 0.1], groups=[0, 0],
        velocities=[(0.1, 0), (0, 0)],
    )  # fmt: skip
    assert not uses_index(moving)
    assert not uses_index(Scenario(name="e", start=(0, 0), goal=(1, 0)))


def test_bad_index_input():
    with pytest.raises(ValueError, match="n >= 1"):
        ObstacleIndex(np.zeros((0, 2)), np.zeros(0))


def test_swept_hits_is_the_cores_swept_test_among_the_circles_within_reach():
    rng = np.random.default_rng(2)
    scs = [_scene(rng, n, radius=(0.0, 0.2)) for n in (30, 200)]
    atlas = IndexAtlas()
    rows = [atlas.slot(ObstacleIndex(c, r)) for c, r, _ in scs]
    m = 400
    k = rng.integers(0, 2, m)
    px, py = rng.uniform(-4, 4, m), rng.uniform(-4, 4, m)
    ang = rng.uniform(0, 2 * np.pi, m)
    tx, ty = px + 0.1 * np.cos(ang), py + 0.1 * np.sin(ang)
    grow = 0.15 + 1e-7
    got = swept_hits(atlas, np.array(rows)[k], px, py, tx, ty, grow, grow + 0.1 + 1e-6)
    for q in range(m):
        c, r, _ = scs[k[q]]
        expected = segment_hits_circle(px[q], py[q], tx[q], ty[q], c[:, 0], c[:, 1], r + grow).any()
        assert got[q] == expected
    assert 0 < got.sum() < m


# -- sensing through the index ------------------------------------------------------------------------


def _reference(c, r, groups, x, y, rho0, exact, lidar, bounds):
    """The per-circle functions over every circle, then the group rules of sense_indexed's docstring."""
    n = len(r)
    ex, ey, dist, rho = exact_geometry_batch(
        np.array([x]), np.array([y]), c[None, :, 0], c[None, :, 1], r[None]
    )
    ids, gid = np.unique(np.arange(n) if groups is None else groups, return_inverse=True)
    G = len(ids)
    out = {"safe": rho.min()}
    if lidar is not None:
        walls = lidar.wall_ranges_batch(np.array([x]), np.array([y]), np.array([bounds], dtype=float))
        scan, obr, obb = lidar.scan_batch(ex, ey, dist, rho, r[None], walls)
        out["scan"] = scan[0]
        gr, gb = np.full(G, np.inf), np.full(G, -1)
        for i in range(n):  # in index order: the first circle wins a tie
            if obb[0, i] >= 0 and obr[0, i] < gr[gid[i]]:
                gr[gid[i]], gb[gid[i]] = obr[0, i], obb[0, i]
        out["group_range"], out["group_beam"] = gr, gb
    rows = []
    if exact:
        ux, uy = exact_directions_batch(ex, ey, dist)
        for g in range(G):
            members = np.flatnonzero(gid == g)
            k = members[np.argmin(rho[0, members])]
            if rho[0, k] <= rho0:
                rows.append((rho[0, k], ux[0, k], uy[0, k]))
        if out["safe"] > rho0:
            k = int(np.argmin(rho[0]))
            rows.append((rho[0, k], ux[0, k], uy[0, k]))
    else:
        gr, gb = out["group_range"], out["group_beam"]
        rows = [
            (gr[g], -lidar.cos[gb[g]], -lidar.sin[gb[g]]) for g in range(G) if gb[g] >= 0 and gr[g] <= rho0
        ]
        seen = np.flatnonzero(gb >= 0)
        if seen.size and gr[seen].min() > rho0:
            g = seen[np.argmin(gr[seen])]
            rows.append((gr[g], -lidar.cos[gb[g]], -lidar.sin[gb[g]]))
    out["rows"] = rows
    return out


def _indexed(atlas, slot, x, y, rho0, exact, lidar, bounds, n_groups, K=600):
    scan = np.empty((1, lidar.n_beams if lidar else 0))
    safe, counts = np.empty(1), np.empty(1, dtype=np.int64)
    rows = [np.empty((1, K)) for _ in range(3)]
    gr, gb = np.empty(n_groups), np.empty(n_groups, dtype=np.intp)
    sense_indexed(
        atlas, np.zeros(1, dtype=np.int64), np.array([slot]), np.array([x]), np.array([y]),
        np.array([bounds], dtype=float), np.array([rho0]), exact, lidar, scan, safe, *rows, counts,
        gr if lidar else None, gb if lidar else None,
    )  # fmt: skip
    k = int(counts[0])
    return scan[0], safe[0], list(zip(rows[0][0, :k], rows[1][0, :k], rows[2][0, :k])), gr, gb


def _check(c, r, groups, bounds, points, rho0=2.0, lidars=(Lidar(90, 4.0),)):
    ix = ObstacleIndex(c, r, groups)
    atlas = IndexAtlas()
    atlas.slot(ObstacleIndex([[50.0, 50.0]], [1.0]))  # another scenario first: offsets are exercised
    slot = atlas.slot(ix)
    for x, y in points:
        for lidar in (*lidars, None):
            for exact in (True, False) if lidar is not None else (True,):
                ref = _reference(c, r, groups, x, y, rho0, exact, lidar, bounds)
                scan, safe, rows, gr, gb = _indexed(
                    atlas, slot, x, y, rho0, exact, lidar, bounds, ix.n_groups
                )
                assert safe == ref["safe"]
                assert rows == ref["rows"], (x, y, exact)
                if lidar is not None:
                    np.testing.assert_array_equal(scan, ref["scan"])
                    np.testing.assert_array_equal(gr, ref["group_range"])
                    np.testing.assert_array_equal(gb, ref["group_beam"])


@pytest.mark.parametrize("groups", [False, True])
def test_sense_indexed_is_bitwise_the_per_circle_functions_on_random_scenes(groups):
    rng = np.random.default_rng(3 + groups)
    for _ in range(12):
        c, r, g = _scene(rng, int(rng.integers(1, 250)), groups)
        box = (-4.5, -4.5, 4.5, 4.5) if rng.uniform() < 0.5 else NO_WALLS
        points = rng.uniform(-4.4, 4.4, (6, 2))
        points[0] = c[0] + rng.normal(0, 0.02, 2)  # on or inside a circle: every beam reads 0
        _check(
            c, r, g, box, points, rho0=float(rng.choice([0.5, 2.0])), lidars=(Lidar(90, 4.0), Lidar(36, 1.5))
        )


@pytest.mark.parametrize("groups", [False, True])
@pytest.mark.parametrize(
    "pair", [((0.0, 1.5), (0.0, -1.5)), ((1.5, 0.0), (-1.5, 0.0)), ((0.0, 3.0), (0.0, -3.0))]
)
def test_sense_indexed_breaks_ties_as_the_per_circle_functions(pair, groups):
    """Two circles at exactly the same distance, the nearest beyond rho0: the nearest is the lowest circle
    (exact) and the lowest obstacle (laser), whatever order the cells are walked in (1,500 far circles make
    the cells small, so that the two lie in different cells)."""
    rng = np.random.default_rng(0)
    far = rng.uniform(-9, 9, (4000, 2))
    far = far[np.abs(far).max(axis=1) > 5][:1500]
    c = np.array([*pair, *far])
    r = np.array([0.2, 0.2] + [0.05] * len(far))
    g = np.arange(len(c)) if groups else None
    assert ObstacleIndex(c, r, g).cell < 1.0
    _check(c, r, g, NO_WALLS, [(0.0, 0.0)], rho0=0.5)


@pytest.mark.parametrize("name", ["barn:0", "barn:150", "map:tb3_sandbox"])
def test_sense_indexed_is_bitwise_the_per_circle_functions_on_barn_and_maps(name):
    sc = get_scenario(name)
    rng = np.random.default_rng(5)
    lo, hi = sc.centers.min(axis=0) - 1.0, sc.centers.max(axis=0) + 1.0
    points = rng.uniform(lo, hi, (25, 2))
    _check(sc.centers, sc.radii, sc.groups, sc.bounds or NO_WALLS, points)


@pytest.mark.parametrize("spot", [(0.0, 0.0), (0.3, -0.2), (9.5, 9.5)])
def test_sense_indexed_finds_the_nearest_circle_in_the_cells_it_cuts_off(spot):
    """The laser's square of cells is cut to a disc around the robot; with no circle within the range, the
    nearest lies in a cut-off corner (four circles on the diagonals, the others far) and is still found (with
    the rows and the empty scan it gives), as where the robot is off the grid."""
    rng = np.random.default_rng(2)
    far = rng.uniform(-9, 9, (6000, 2))
    far = far[np.abs(far).max(axis=1) > 6][:3000]
    x, y = spot
    diag = np.array([(x + 1.3, y + 1.3), (x - 1.3, y + 1.3), (x + 1.3, y - 1.3), (x - 1.3, y - 1.4)])
    c = np.array([*diag, *far])
    r = np.full(len(c), 0.05)
    assert ObstacleIndex(c, r).cell < 0.6  # (cells small enough for the square to reach past its disc)
    _check(c, r, None, NO_WALLS, [spot], rho0=0.4, lidars=(Lidar(36, 1.0), Lidar(90, 1.2)))


def test_sense_indexed_with_many_beams_culls_exactly():
    """The culling's margins scale with the beams: 3600 beams (the cap) give the per-circle scan exactly."""
    sc = get_scenario("barn:40")
    rng = np.random.default_rng(6)
    _check(
        sc.centers,
        sc.radii,
        None,
        NO_WALLS,
        rng.uniform((-4, 3), (-0.5, 9), (4, 2)),
        lidars=(Lidar(3600, 4.0),),
    )


def test_sense_indexed_says_how_many_rows_it_needs_and_leaves_other_robots_alone():
    sc = get_scenario("barn:9")
    atlas = IndexAtlas()
    atlas.slot(index_for(sc))
    m, K = 3, 2
    px, py = np.array([-2.25, -2.0, -3.0]), np.array([3.0, 6.5, 8.0])
    scan = np.full((m, 90), -1.0)
    safe = np.full(m, -1.0)
    rows = [np.full((m, K), -1.0) for _ in range(3)]
    counts = np.full(m, -1, dtype=np.int64)
    args = (np.zeros(m, dtype=np.int64), px, py, np.array([NO_WALLS] * m), np.full(m, 2.0), True, Lidar())
    need = sense_indexed(atlas, np.array([0, 2]), *args, scan, safe, *rows, counts)
    assert need == max(counts[0], counts[2]) > K  # the rows did not fit: the caller grows them
    assert np.all(scan[1] == -1.0) and safe[1] == -1.0 and counts[1] == -1 and np.all(rows[0][1] == -1.0)
    big = [np.empty((m, need)) for _ in range(3)]
    assert sense_indexed(atlas, np.array([0, 2]), *args, scan, safe, *big, counts) == need


def test_the_polynomial_atan2_is_within_its_stated_error():
    from vo_gym.sim.sensing import _ATAN_ERROR

    rng = np.random.default_rng(7)
    xy = rng.normal(size=(20000, 2)) * rng.choice([1e-3, 1.0, 1e3], (20000, 1))
    xy[:4] = [(1, 0), (0, 1), (-1, 0), (0, -1)]
    got = np.array([_poly_atan2(y, x) for x, y in xy])
    assert np.abs(got - np.arctan2(xy[:, 1], xy[:, 0])).max() < _ATAN_ERROR


def test_the_asin_series_is_within_its_stated_error():
    from vo_gym.sim.sensing import _ASIN_ERROR, _asin_series

    x = np.linspace(0.0, 0.5, 20001)
    got = np.array([_asin_series(v) for v in x])
    assert np.abs(got - np.arcsin(x)).max() < _ASIN_ERROR
    assert _asin_series(0.0) == 0.0


def test_the_fast_span_is_the_exact_span():
    """_span_fast rounds the polynomial's angles only where the rounding is decided: where it says it is sure,
    always _span's values; it is sure for most circles with r <= d / 2 (the others: _span itself)."""
    from vo_gym.sim.sensing import _span, _span_fast

    rng = np.random.default_rng(8)
    for n_beams in (4, 90, 360, 3600):
        per_rad, half = n_beams / (2 * np.pi), np.pi / n_beams
        margin = 3.0 * 1.2e-5 * per_rad + 1e-9
        sure_small = small = 0
        for _ in range(4000):
            g = rng.normal(size=2) * rng.choice([0.1, 1.0, 5.0])
            d = float(np.hypot(*g))
            r = float(rng.uniform(0.0, 0.999) * d)
            u = _poly_atan2(g[1], g[0]) * per_rad
            kc, k0, k1, sure = _span_fast(u, r, d, per_rad, half, margin)
            if sure:
                assert (kc, k0, k1) == _span(g[0], g[1], r, d, per_rad, half)
            if r <= 0.5 * d:
                small += 1
                sure_small += bool(sure)
        assert sure_small >= 0.8 * small > 0  # (the margin grows with the beams: 88 % sure at 3,600)
