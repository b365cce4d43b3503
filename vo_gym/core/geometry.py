"""Contact tests of a disc robot's straight move, shared by the core planner and the pymunk world.

A robot of radius ``R_r`` that moves in a straight line from ``a`` to ``b`` overlaps a circular
obstacle of radius ``r`` at centre ``c`` somewhere on the way exactly when the segment ``a b`` comes
closer to ``c`` than ``r + R_r`` (the obstacle inflated by the robot's radius). Overlap is strict: a
robot that only touches (distance equal to ``r + R_r``) is not in contact, as with ``rho_i < R_r`` at
a point. The arena is convex, so a move between two points inside it stays inside: a wall is hit
exactly when an end point lies outside the box shrunk by ``R_r``.

Units: metres.
"""

from __future__ import annotations

import numpy as np

__all__ = ["segment_distance_sq", "segment_hits_circle", "outside_box"]

_TINY = np.finfo(np.float64).tiny


def segment_distance_sq(ax, ay, bx, by, cx, cy):
    """Squared distance from the point ``c`` to the segment ``a b`` (arrays broadcast, or floats).

    The closest point is ``a + s (b - a)`` with ``s`` the projection of ``c - a`` clipped to
    ``[0, 1]``; a zero-length segment is its point ``a``.
    """
    wx, wy = bx - ax, by - ay
    ex, ey = ax - cx, ay - cy
    ww = wx * wx + wy * wy
    # ww = 0 (a point): then e.w = 0 too and s = 0; the floor only avoids 0 / 0
    s = ex * wx + ey * wy
    s /= -np.maximum(ww, _TINY)
    s = np.minimum(np.maximum(s, 0.0), 1.0)
    qx = ex + s * wx
    qx *= qx
    qy = ey + s * wy
    qy *= qy
    return qx + qy


def segment_hits_circle(ax, ay, bx, by, cx, cy, reach):
    """Whether the segment ``a b`` passes strictly closer than ``reach`` to the centre ``c``.

    With ``reach = r + R_r`` this is the swept contact of a disc robot moving from ``a`` to ``b``
    with a circle of radius ``r`` at ``c`` (end points included). Arrays broadcast: for example
    positions of shape ``(m,)`` against centres of shape ``(n, 1)`` give ``(n, m)``.
    """
    return segment_distance_sq(ax, ay, bx, by, cx, cy) < reach * reach


def outside_box(x, y, box):
    """Whether the point ``(x, y)`` lies strictly outside ``box = (xmin, ymin, xmax, ymax)``.

    With the arena's bounds shrunk by the robot's radius this is a wall contact at that point.
    """
    return (x < box[0]) | (x > box[2]) | (y < box[1]) | (y > box[3])
