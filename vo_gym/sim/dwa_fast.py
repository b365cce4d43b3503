"""The Dynamic Window Approach compiled for the envs: :func:`vo_gym.core.dwa.dwa_command`'s decision on a
:class:`vo_gym.core.clearance.ScenarioClearance`, in one compiled loop over robots, samples and trajectory
points (numba, :func:`vo_gym.sim.jit.njit`).

The decision is the core kernel's, written in the same floating-point operations (its sines and cosines are
libm's, numpy's may differ by an ulp): the window, the samples in their tie-break order, the exact arcs at
``K`` time steps, admissibility, the cost (goal and path distances, the inflation cost of the closest
approach, the speed), the choice with the rotations in place, the fallback. Two things make it fast, neither
of which changes a decision:

- **A trajectory stops at its first inadmissible point** (closer than ``robot_radius``): its cost is
  infinite whatever the rest.
- **Points that cannot matter are skipped.** The clearance is Lipschitz: the distance to circles and walls
  by 1, a bilinear distance field by at most sqrt(2) (a cell's neighbours differ by at most a cell), so
  with ``L = 1.5`` (and 1e-6 m for the float32 rounding of the field) a point ``j`` steps after one of
  clearance ``c`` has a clearance above ``c - L j |v| dt``. A point that is thus certainly farther than the
  cost's threshold (the inflation radius, or ``robot_radius`` without an inflation cost) and than the
  trajectory's closest point so far can change neither its admissibility nor its cost, and is not read.
  A trajectory whose points all lie beyond the threshold costs no inflation and is admissible, as in the
  full evaluation; its closest approach (``info["min_clearance"]``) is then read in full for the chosen
  sample only.

:func:`dwa_fast` takes the arguments of ``dwa_command(..., indexed=True)`` with the clearance's robots set
(``ScenarioClearance.set``; robot ``i`` of the call reads row ``i``) and returns the same ``(v, w, info)``;
the tests compare the two on random states and scenes. With a global path it needs the local goals
(``local_goal=``: the envs' lookahead points).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vo_gym.core.clearance import ScenarioClearance
from vo_gym.core.diffdrive import check_state
from vo_gym.core.dwa import DWAConfig
from vo_gym.sim.jit import njit

__all__ = ["dwa_fast", "LIPSCHITZ"]

#: The bound on how fast the clearance changes along a trajectory, per metre (see the module's docstring).
LIPSCHITZ: float = 1.5
#: Metres: the float32 rounding of a distance field's values, and more.
_SLACK = 1e-6
_TINY = float(np.finfo(np.float64).tiny)


@njit()
def _sinc(half: float) -> float:
    """numpy's ``np.sinc(half / pi)``, in its operations."""
    x = half / np.pi
    if x == 0.0:
        x = 1.0e-20
    y = np.pi * x
    return math.sin(y) / y


@njit()
def _clear(i, x, y, vals, fpar, ipar, slot, field, cx, cy, cr, bounds, walls):
    """Robot ``i``'s clearance at ``(x, y)``: :class:`ScenarioClearance`'s, in its operations."""
    if field[i]:
        s = slot[i]
        ox, oy, inv = fpar[s, 0], fpar[s, 1], fpar[s, 2]
        nx, ny, off = ipar[s, 0], ipar[s, 1], ipar[s, 2]
        gx = (x - ox) * inv
        gx -= 0.5
        gy = (y - oy) * inv
        gy -= 0.5
        gx = min(max(gx, 0.0), nx - 1.0)
        gy = min(max(gy, 0.0), ny - 1.0)
        i0 = min(int(gx), max(nx - 2, 0))
        j0 = min(int(gy), max(ny - 2, 0))
        fx = gx - i0
        fy = gy - j0
        k = j0 * nx + i0 + off
        dx = min(nx - 1, 1)
        dy = nx if ny > 1 else 0
        v00 = np.float64(vals[k])
        v10 = np.float64(vals[k + dx])
        v01 = np.float64(vals[k + dy])
        v11 = np.float64(vals[k + dy + dx])
        a = v10 - v00
        a *= fx
        a += v00
        b = v11 - v01
        b *= fx
        b += v01
        b -= a
        b *= fy
        b += a
        out = b
    else:
        out = np.inf
        for j in range(cx.shape[1]):
            d = math.hypot(x - cx[i, j], y - cy[i, j])
            d -= cr[i, j]
            if d < out:
                out = d
    if walls:
        w = x - bounds[i, 0]
        w = min(w, bounds[i, 2] - x)
        w = min(w, y - bounds[i, 1])
        w = min(w, bounds[i, 3] - y)
        if w < out:
            out = w
    return out


@njit()
def _seg_d2(ax, ay, bx, by, px, py):
    """:func:`vo_gym.core.geometry.segment_distance_sq` for one point and segment, in its operations."""
    wx, wy = bx - ax, by - ay
    ex, ey = ax - px, ay - py
    ww = wx * wx + wy * wy
    s = ex * wx + ey * wy
    s /= -max(ww, _TINY)
    s = min(max(s, 0.0), 1.0)
    qx = ex + s * wx
    qx *= qx
    qy = ey + s * wy
    qy *= qy
    return qx + qy


@njit()
def _kernel(
    S, goal, local, pts, poff, has_path, p, ints, vals, fpar, ipar, slot, field, cx, cy, cr, bounds, walls,
    v_out, w_out, cost_out, adm_out, fb_out, esc_out, cmin_out,
):  # fmt: skip
    max_vel_x, min_vel_x, max_vel_theta, min_ip, acc_x, acc_th = p[0], p[1], p[2], p[3], p[4], p[5]
    period, sim_time, pdist, gdist, occ, hl = p[6], p[7], p[8], p[9], p[10], p[11]
    speed_scale, R, infl, csf, escape_vel = p[12], p[13], p[14], p[15], p[16]
    NV, NW, K, rotations = ints[0], ints[1], ints[2], ints[3] != 0
    C = 1 + NW
    rows = NV + (1 if rotations else 0)
    dt = sim_time / K
    t_end = K * dt
    thr = R if occ == 0.0 else max(R, infl)
    n = S.shape[0]
    vs = np.empty(rows)
    ws = np.empty((rows, C))
    cost = np.empty((rows, C))
    cm = np.empty((rows, C))
    ok = np.empty((rows, C), dtype=np.bool_)
    settled = np.empty((rows, C), dtype=np.bool_)
    ex = np.empty((rows, C))
    ey = np.empty((rows, C))
    segs = np.empty((max(1, pts.shape[0] + 1), 4))
    sd = np.empty(max(1, pts.shape[0] + 1))
    # a forward arc's points without its speed, (chord cos, chord sin) at each time, cached per turn rate
    fcos = np.empty((C, K + 1))
    fsin = np.empty((C, K + 1))
    have = np.empty((C, K + 1), dtype=np.bool_)
    for i in range(n):
        x0, y0, th0, v0, w0 = S[i, 0], S[i, 1], S[i, 2], S[i, 3], S[i, 4]
        lx, ly = local[i, 0], local[i, 1]
        # the window (vo_gym.core.diffdrive.reachable)
        reach_v = acc_x * period
        lo = max(min_vel_x, v0 - reach_v)
        hi = min(max_vel_x, v0 + reach_v)
        v_lo, v_hi = min(lo, v0 + reach_v), max(hi, v0 - reach_v)
        reach_w = acc_th * period
        lo = max(-max_vel_theta, w0 - reach_w)
        hi = min(max_vel_theta, w0 + reach_w)
        w_lo, w_hi = min(lo, w0 + reach_w), max(hi, w0 - reach_w)
        # the samples, in the tie-break order
        for r in range(NV):
            f = 0.0 if NV == 1 else r / (NV - 1)
            vs[r] = v_hi - (v_hi - v_lo) * f
        ws[0, 0] = min(max(0.0, w_lo), w_hi)
        for c in range(1, C):
            f = 0.5 if NW == 1 else (c - 1) / (NW - 1)
            ws[0, c] = w_lo + (w_hi - w_lo) * f
        for r in range(1, NV):
            for c in range(C):
                ws[r, c] = ws[0, c]
        if rotations:
            vs[NV] = min(max(0.0, v0 - reach_v), v0 + reach_v)
            for c in range(C):
                wf = ws[0, c]
                sg = 1.0 if wf > 0 else (-1.0 if wf < 0 else 0.0)
                ws[NV, c] = min(max(sg * max(abs(wf), min_ip), w_lo), w_hi)
        vmax = 0.0
        for r in range(rows):
            vmax = max(vmax, abs(vs[r]))
        # the path's segments that can be nearest to a trajectory's end (vo_gym.core.dwa._path_window)
        nseg = 0
        if has_path and pdist != 0.0:
            a0, a1 = poff[i], poff[i + 1]
            npt = a1 - a0
            dmin = np.inf
            for k in range(npt):
                ax, ay = pts[a0 + k, 0], pts[a0 + k, 1]
                if k + 1 < npt:
                    bx, by = pts[a0 + k + 1, 0], pts[a0 + k + 1, 1]
                else:
                    bx, by = goal[i, 0], goal[i, 1]
                segs[k, 0], segs[k, 1], segs[k, 2], segs[k, 3] = ax, ay, bx, by
                dmin = min(dmin, math.sqrt(_seg_d2(ax, ay, bx, by, x0, y0)))
            lim = dmin + 2.0 * vmax * t_end + 1e-9
            for k in range(npt):
                d = math.sqrt(_seg_d2(segs[k, 0], segs[k, 1], segs[k, 2], segs[k, 3], x0, y0))
                if d <= lim:
                    segs[nseg, 0], segs[nseg, 1] = segs[k, 0], segs[k, 1]
                    segs[nseg, 2], segs[nseg, 3] = segs[k, 2], segs[k, 3]
                    sd[nseg] = d
                    nseg += 1
            # nearest first (to the robot), so that a search from an end point can stop early
            order = np.argsort(sd[:nseg])
            tmp = segs[:nseg][order].copy()
            segs[:nseg] = tmp
            tmp_d = sd[:nseg][order].copy()
            sd[:nseg] = tmp_d
        have[:, :] = False
        adm = 0
        for r in range(rows):
            rot = rotations and r == NV
            v = vs[r]
            step = LIPSCHITZ * abs(v) * dt
            for c in range(C):
                w = ws[r, c]
                usable = not (rot and w == 0.0)
                # the trajectory's end (for a rotation in place, with its own arithmetic)
                if rot:
                    he = w * (0.5 * t_end)
                    ce = t_end * _sinc(he)
                    he += th0
                    ex[r, c] = x0 + v * (ce * math.cos(he))
                    ey[r, c] = y0 + v * (ce * math.sin(he))
                else:
                    half = w * (0.5 * t_end)
                    chord = t_end * _sinc(half)
                    half += th0
                    ex[r, c] = v * (chord * math.cos(half)) + x0
                    ey[r, c] = v * (chord * math.sin(half)) + y0
                # the closest approach: exact where it is at most the threshold
                settled[r, c] = False
                if not usable:
                    cm[r, c] = np.inf
                elif rot and v == 0.0:
                    cm[r, c] = _clear(i, x0, y0, vals, fpar, ipar, slot, field, cx, cy, cr, bounds, walls)
                else:
                    m = np.inf
                    k = 1
                    while k <= K:
                        t = k * dt
                        if rot:
                            hm = w * (0.5 * t)
                            ch = t * _sinc(hm)
                            hm += th0
                            px = x0 + v * (ch * math.cos(hm))
                            py = y0 + v * (ch * math.sin(hm))
                        else:
                            if not have[c, k]:
                                hm = w * (0.5 * t)
                                ch = t * _sinc(hm)
                                hm += th0
                                fcos[c, k] = ch * math.cos(hm)
                                fsin[c, k] = ch * math.sin(hm)
                                have[c, k] = True
                            px = v * fcos[c, k] + x0
                            py = v * fsin[c, k] + y0
                        cl = _clear(i, px, py, vals, fpar, ipar, slot, field, cx, cy, cr, bounds, walls)
                        if cl < m:
                            m = cl
                        if cl < R:
                            break  # inadmissible: the rest cannot change that
                        tau = min(thr, m)
                        gap = cl - _SLACK - tau
                        if step > 0.0:
                            q = gap / step
                            k += max(1, int(math.ceil(q))) if q < K else K + 1
                        else:
                            k = K + 1 if gap > 0.0 else k + 1
                    cm[r, c] = m
                    settled[r, c] = m > thr
                ok[r, c] = usable and cm[r, c] >= R
                if ok[r, c]:
                    adm += 1
                if not ok[r, c]:
                    cost[r, c] = np.inf
                    continue
                # the cost
                cc = gdist * math.hypot(ex[r, c] - lx, ey[r, c] - ly)
                if nseg:
                    # the nearest segment to the end point: a segment at distance sd from the robot lies at
                    # least sd - |end - robot| (less 1e-9 for the rounding) from the end point
                    er = math.hypot(ex[r, c] - x0, ey[r, c] - y0) + 1e-9
                    d2 = np.inf
                    for k in range(nseg):
                        lb = sd[k] - er
                        if lb > 0.0 and lb * lb > d2:
                            break
                        d2 = min(
                            d2, _seg_d2(segs[k, 0], segs[k, 1], segs[k, 2], segs[k, 3], ex[r, c], ey[r, c])
                        )
                    cc += pdist * math.sqrt(d2)
                if occ != 0.0:
                    cv = cm[r, c]
                    cc += occ * (252.0 * math.exp(-csf * (cv - R)) if cv <= infl else 0.0)
                if speed_scale != 0.0:
                    cc -= speed_scale * (v / max_vel_x)
                cost[r, c] = cc
        # the choice: the first of the lowest forward costs; a rotation that costs no more replaces it
        best = 0
        for f in range(1, NV * C):
            if cost[f // C, f % C] < cost[best // C, best % C]:
                best = f
        if rotations:
            turn = -1
            look_best = np.inf
            any_ok = False
            for c in range(C):
                if ok[NV, c]:
                    any_ok = True
                    heading = th0 + ws[NV, c] * t_end
                    look = math.hypot(
                        ex[NV, c] + hl * math.cos(heading) - lx, ey[NV, c] + hl * math.sin(heading) - ly
                    )
                else:
                    look = np.inf
                if turn < 0 or look < look_best:
                    turn, look_best = c, look
            if any_ok and cost[NV, turn] <= cost[best // C, best % C]:
                best = NV * C + turn
        br, bc = best // C, best % C
        adm_out[i] = adm
        if adm:
            v_out[i], w_out[i], cost_out[i] = vs[br], ws[br, bc], cost[br, bc]
            fb_out[i], esc_out[i] = False, False
            if settled[br, bc]:  # its closest approach in full, for the info
                v, w, m = vs[br], ws[br, bc], np.inf
                rot = rotations and br == NV
                for k in range(1, K + 1):
                    t = k * dt
                    hm = w * (0.5 * t)
                    ch = t * _sinc(hm)
                    hm += th0
                    if rot:
                        px, py = x0 + v * (ch * math.cos(hm)), y0 + v * (ch * math.sin(hm))
                    else:
                        px, py = v * (ch * math.cos(hm)) + x0, v * (ch * math.sin(hm)) + y0
                    m = min(m, _clear(i, px, py, vals, fpar, ipar, slot, field, cx, cy, cr, bounds, walls))
                cmin_out[i] = m
            else:
                cmin_out[i] = cm[br, bc]
            continue
        # no admissible sample: back up straight if allowed and admissible, else stop
        fb_out[i] = True
        cost_out[i] = np.inf
        w_stop = min(max(0.0, w_lo), w_hi)
        v_stop = min(max(0.0, v0 - reach_v), v0 + reach_v)
        c_here = _clear(i, x0, y0, vals, fpar, ipar, slot, field, cx, cy, cr, bounds, walls)
        v_f, c_f, esc = v_stop, c_here, False
        if escape_vel < 0.0:
            v_e = min(max(escape_vel, v0 - reach_v), v0 + reach_v)
            m = np.inf
            for k in range(1, K + 1):  # vo_gym.core.diffdrive.arc_pose's arithmetic
                t = k * dt
                half = 0.5 * w_stop * t
                chord = v_e * t * _sinc(half)
                mid = th0 + half
                m = min(m, _clear(i, x0 + chord * math.cos(mid), y0 + chord * math.sin(mid), vals, fpar, ipar,
                                  slot, field, cx, cy, cr, bounds, walls))  # fmt: skip
            if m >= R:
                v_f, c_f, esc = v_e, m, True
        v_out[i], w_out[i], cmin_out[i], esc_out[i] = v_f, w_stop, c_f, esc


def dwa_fast(
    state: Any,
    cfg: DWAConfig,
    goal: Any,
    path: Any,
    clearance: ScenarioClearance,
    *,
    local_goal: Any = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """DWA's commands of the robots ``state`` (``(N, 5)``), as ``vo_gym.core.dwa.dwa_command(state, cfg, goal,
    path, clearance, indexed=True, local_goal=local_goal)`` decides them (see the module's docstring).

    ``clearance``: a :class:`~vo_gym.core.clearance.ScenarioClearance` whose rows are the robots (``set``;
    without moving circles: give the circles where they are now as its circles); ``path``: ``None`` or one
    ``(M, 2)`` array per robot; ``local_goal``: ``(N, 2)``, needed with a path (else the goal)."""
    if not isinstance(cfg, DWAConfig):
        raise ValueError(f"cfg must be a DWAConfig, got {type(cfg).__name__}")
    if not isinstance(clearance, ScenarioClearance) or clearance.moving is not None:
        raise ValueError("clearance must be a ScenarioClearance without moving circles")
    S = np.ascontiguousarray(check_state(state).reshape(-1, 5))
    n = S.shape[0]
    goals = np.ascontiguousarray(np.broadcast_to(np.asarray(goal, dtype=np.float64), (n, 2)))
    if path is not None:
        if local_goal is None:
            raise ValueError("dwa_fast needs local_goal with a path (the lookahead points)")
        if len(path) != n:
            raise ValueError(f"path must hold one (M, 2) array per robot ({n}), got {len(path)}")
        lens = np.array([len(q) for q in path], dtype=np.int64)
        pts = np.ascontiguousarray(np.concatenate(path).reshape(-1, 2), dtype=np.float64)
        poff = np.concatenate(([0], np.cumsum(lens))).astype(np.int64)
    else:
        pts, poff = np.zeros((0, 2)), np.zeros(n + 1, dtype=np.int64)
    local = goals if local_goal is None else np.broadcast_to(np.asarray(local_goal, dtype=np.float64), (n, 2))
    local = np.ascontiguousarray(local)
    p = np.array([
        cfg.max_vel_x, cfg.min_vel_x, cfg.max_vel_theta, cfg.min_in_place_vel_theta, cfg.acc_lim_x,
        cfg.acc_lim_theta, cfg.period, cfg.sim_time, cfg.pdist_scale, cfg.gdist_scale, cfg.occdist_scale,
        cfg.heading_lookahead, cfg.speed_scale, cfg.robot_radius, cfg.inflation_radius,
        cfg.cost_scaling_factor, cfg.escape_vel,
    ], dtype=np.float64)  # fmt: skip
    ints = np.array(
        [cfg.vx_samples, cfg.vtheta_samples, cfg.points, int(cfg.in_place_rotations)], dtype=np.int64
    )
    cl = clearance
    atlas = cl.atlas
    vals = atlas._values if atlas._values.size else np.zeros(1, dtype=np.float32)
    circles = cl.circles
    bounds = cl.bounds if cl.bounds is not None else np.full((n, 4), np.inf)
    if len(cl.slot) != n:
        raise ValueError(f"the clearance's rows ({len(cl.slot)}) must be the {n} robots of the call")
    v, w = np.empty(n), np.empty(n)
    cost, cmin = np.empty(n), np.empty(n)
    adm = np.empty(n, dtype=np.int64)
    fb, esc = np.empty(n, dtype=np.bool_), np.empty(n, dtype=np.bool_)
    _kernel(
        S, goals, local, pts, poff, path is not None, p, ints, vals, np.ascontiguousarray(atlas._f),
        np.ascontiguousarray(atlas._i), np.ascontiguousarray(cl.slot, dtype=np.int64),
        np.ascontiguousarray(cl.field, dtype=np.bool_), np.ascontiguousarray(circles[0]),
        np.ascontiguousarray(circles[1]), np.ascontiguousarray(circles[2]), np.ascontiguousarray(bounds),
        bool(cl._walls), v, w, cost, adm, fb, esc, cmin,
    )  # fmt: skip
    info = {
        "cost": cost,
        "admissible": adm,
        "fallback": fb,
        "escape": esc,
        "min_clearance": cmin,
        "local_goal": local,
    }
    return v, w, info
