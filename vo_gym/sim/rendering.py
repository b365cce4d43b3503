"""Drawing the world with pygame (the ``render`` extra), for ``render_mode="rgb_array"`` and ``"human"``.

pygame is imported when a :class:`Renderer` is made, never when ``vo_gym`` is imported. A frame is
described by a :class:`SceneView` (plain numbers, built by :func:`view_of` from an env), drawn on an
offscreen surface, then either shown in a window (``human``) or returned as a ``uint8`` array of
shape ``(height, width, 3)`` (``rgb_array``; what ``gymnasium.wrappers.RecordVideo`` writes).

What is drawn: the arena's walls, each obstacle (a filled disc; a point obstacle as a small filled square, as
in the paper's figures) and its safety circle (radius ``r + R_r + margin``: the robot's centre inside it means
the margin is violated), the lidar beams that return from an obstacle (light blue lines; the returns from
walls as dots), the path so far, the start, the goal (a triangle), the virtual obstacle (a hollow square), the
robot (a disc with a line along its heading; the differential-drive robot also a nose on its front, the way it
drives) and a line of text (with its speed and turn rate) in a panel above the arena (never over it: the arena
is scaled into the frame below the panel). A scenario made from a map
(``Scenario.occupancy``) shows its occupied cells as an image instead of its thousands of circles; with
``guide="global-path"`` the global path is a thin green line and the point the robot aims at a green ring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vo_gym.core.extras import require

__all__ = ["SceneView", "Renderer", "view_of", "palette"]

_BACKGROUND = (255, 255, 255)
_WALL = (90, 90, 90)
_OBSTACLE = (60, 60, 60)
_SAFETY = (220, 60, 60)
_BEAM = (150, 190, 240)
_BEAM_WALL = (120, 160, 220)
_PATH = (30, 90, 200)
_ROBOT = (40, 120, 220)
_ROBOT_EDGE = (10, 40, 110)
_GOAL = (20, 160, 60)
_START = (120, 120, 120)
_VIRTUAL = (240, 140, 0)
_TEXT = (20, 20, 20)
_COLLIDED = (200, 30, 30)
_GLOBAL_PATH = (120, 190, 120)
_AIM = (20, 140, 40)
_PANEL = (236, 236, 236)
_COLOURS = (
    _BACKGROUND, _WALL, _OBSTACLE, _SAFETY, _BEAM, _BEAM_WALL, _PATH, _ROBOT, _ROBOT_EDGE, _GOAL, _START,
    _VIRTUAL, _TEXT, _COLLIDED, _GLOBAL_PATH, _AIM, _PANEL,
)  # fmt: skip


def palette() -> list[tuple[int, int, int]]:
    """Every colour a frame can hold (at most 256): the drawing's colours, and a grey ramp for the text's
    smoothed edges. A GIF quantized to it (``vo-gym play``) keeps each colour of every frame."""
    greys = [(v, v, v) for v in range(0, 256, 17)]
    return list(dict.fromkeys([*_COLOURS, *greys]))


@dataclass
class SceneView:
    """Everything a frame shows, in metres (world frame, y up)."""

    view: tuple[float, float, float, float]
    centers: np.ndarray
    radii: np.ndarray
    safety: float
    robot: tuple[float, float]
    robot_radius: float
    heading: float
    goal: tuple[float, float]
    start: tuple[float, float]
    path: np.ndarray
    bounds: tuple[float, float, float, float] | None = None
    virtual_obstacle: tuple[float, float] | None = None
    beam_ends: np.ndarray | None = None
    wall_ends: np.ndarray | None = None
    collided: bool = False
    text: list[str] = field(default_factory=list)
    #: the occupied cells of a map, bool ``(rows, cols)`` with row 0 at the bottom, and their extent
    #: ``(xmin, ymin, xmax, ymax)``; the circles are then not drawn
    occupancy: tuple[np.ndarray, tuple[float, float, float, float]] | None = None
    #: the global path's points ``(n, 2)`` and the point the robot aims at (``guide="global-path"``)
    global_path: np.ndarray | None = None
    aim: tuple[float, float] | None = None
    #: the robot is the differential-drive one: it drives along its heading (drawn as a nose)
    wheeled: bool = False


def scenario_view(scenario: Any, pad: float) -> tuple[float, float, float, float]:
    """A square box around the scenario (its bounds, or its start, goal and obstacles), padded."""
    if scenario.bounds is not None:
        xmin, ymin, xmax, ymax = scenario.bounds
        xmin, ymin, xmax, ymax = xmin - 0.1, ymin - 0.1, xmax + 0.1, ymax + 0.1
    else:
        pts = [scenario.start, scenario.goal]
        if scenario.n_obstacles:
            r = scenario.radii[:, None]
            pts += [scenario.centers - r, scenario.centers + r]
        allp = np.vstack([np.atleast_2d(p) for p in pts])
        xmin, ymin = allp.min(axis=0) - pad
        xmax, ymax = allp.max(axis=0) + pad
    cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    half = 0.5 * max(xmax - xmin, ymax - ymin)
    return (cx - half, cy - half, cx + half, cy + half)


def view_of(env: Any) -> SceneView:
    """The :class:`SceneView` of a :class:`vo_gym.sim.envs.virtual_obstacle.VirtualObstacleEnv` now."""
    env = getattr(env, "unwrapped", env)
    world = env.world
    sc = env.scenario
    robot = env.robot
    px, py = world.position
    beam_ends = None
    reading = env.reading
    lidar = env.lidar
    wall_ends = None
    if reading is not None and lidar is not None and env.config.sensing == "lidar":
        ranges = reading.ranges
        walls = lidar.wall_ranges(px, py)
        hit = ranges < walls  # the beams whose first return is an obstacle
        r = ranges[hit]
        beam_ends = np.stack((px + r * lidar.cos[hit], py + r * lidar.sin[hit]), axis=1)
        on_wall = ~hit & (ranges < lidar.max_range)
        r = ranges[on_wall]
        wall_ends = np.stack((px + r * lidar.cos[on_wall], py + r * lidar.sin[on_wall]), axis=1)
    vo = env.virtual_obstacle()
    lam = env.last_lam
    occupancy = None
    if sc.occupancy is not None:
        grid = sc.occupancy
        occupancy = (grid.data >= 100, grid.extent)
    gp = getattr(env, "global_path", None)
    cfg = env.config
    if getattr(cfg, "controller", "apf") == "dwa":
        info = [f"step {env.steps}", "DWA"]
    else:
        info = [f"step {env.steps}", f"lam {lam:.3f}" + (" (fixed)" if cfg.fixed_lam is not None else "")]
    wheeled = bool(getattr(cfg, "diff_drive", False)) and getattr(env, "state", None) is not None
    if wheeled:
        info.append(f"v {env.state[3]:.2f} m/s  w {env.state[4]:+.2f} rad/s")
    if env.reached:
        info.append("goal reached")
    if world.contacts:
        info.append(f"contacts {world.contacts}")
    return SceneView(
        view=scenario_view(sc, pad=max(0.5, robot.radius + robot.margin + 0.2)),
        centers=np.asarray(world.centers),
        radii=np.asarray(sc.radii),
        safety=robot.radius + robot.margin,
        robot=(px, py),
        robot_radius=robot.radius,
        heading=env.heading,
        goal=(float(sc.goal[0]), float(sc.goal[1])),
        start=(float(sc.start[0]), float(sc.start[1])),
        path=env.path,
        bounds=sc.bounds,
        virtual_obstacle=None if vo is None else (float(vo[0]), float(vo[1])),
        beam_ends=beam_ends,
        wall_ends=wall_ends,
        collided=bool(world.contacts),
        text=info,
        occupancy=occupancy,
        global_path=None if gp is None else np.asarray(gp.points),
        aim=None if gp is None else (float(env._lx), float(env._ly)),
        wheeled=wheeled,
    )


class Renderer:
    """Draws :class:`SceneView` frames onto a ``width x height`` pixel surface.

    Args:
        width, height: pixels.
        human: open a window (pygame's display) to show the frames.
    """

    def __init__(self, width: int = 600, height: int = 600, human: bool = False) -> None:
        pygame = require("pygame", "render", "rendering")
        self.pygame = pygame
        self.width = int(width)
        self.height = int(height)
        self.human = bool(human)
        self.surface = pygame.Surface((self.width, self.height))
        self.window = None
        self.clock = None
        self.font = None
        try:
            pygame.font.init()
            self.font = pygame.font.Font(None, max(14, self.height // 32))
        except Exception:  # pragma: no cover - fonts are optional
            self.font = None
        if self.human:
            pygame.display.init()
            pygame.display.set_caption("vo-gym: VirtualObstacle-v0")
            self.window = pygame.display.set_mode((self.width, self.height))
            self.clock = pygame.time.Clock()

    # -- coordinates -------------------------------------------------------------------------------
    @property
    def panel(self) -> int:
        """Height in pixels of the text panel at the top of the frame (0 without a font)."""
        return 0 if self.font is None else self.font.get_linesize() + 8

    def _setup(self, view: tuple[float, float, float, float]) -> None:
        xmin, ymin, xmax, ymax = view
        top = self.panel
        self._scale = min(self.width / (xmax - xmin), (self.height - top) / (ymax - ymin))
        # the arena centred in the frame below the panel
        self._ox = 0.5 * (self.width - (xmax - xmin) * self._scale)
        self._oy = top + 0.5 * (self.height - top - (ymax - ymin) * self._scale)
        self._x0, self._y1 = xmin, ymax

    def pixel(self, view: tuple[float, float, float, float], x: float, y: float) -> tuple[int, int]:
        """The pixel ``(column, row)`` of the point ``(x, y)`` (metres) in a frame of ``view``."""
        self._setup(view)
        return self._px(x, y)

    def _px(self, x: float, y: float) -> tuple[int, int]:
        return (
            int(round(self._ox + (x - self._x0) * self._scale)),
            int(round(self._oy + (self._y1 - y) * self._scale)),
        )

    def _len(self, d: float) -> int:
        return max(1, int(round(d * self._scale)))

    # -- drawing -----------------------------------------------------------------------------------
    def draw(self, frame: SceneView):
        """Draw ``frame`` on the offscreen surface and return the surface."""
        pg = self.pygame
        s = self.surface
        self._setup(frame.view)
        s.fill(_BACKGROUND)
        if frame.occupancy is not None:
            self._draw_grid(*frame.occupancy)
        if frame.bounds is not None:
            xmin, ymin, xmax, ymax = frame.bounds
            a, b = self._px(xmin, ymax), self._px(xmax, ymin)
            pg.draw.rect(s, _WALL, pg.Rect(a[0], a[1], b[0] - a[0], b[1] - a[1]), 2)
        if frame.beam_ends is not None and len(frame.beam_ends):
            o = self._px(*frame.robot)
            for x, y in frame.beam_ends:
                pg.draw.line(s, _BEAM, o, self._px(x, y), 1)
        if frame.wall_ends is not None:
            for x, y in frame.wall_ends:
                pg.draw.circle(s, _BEAM_WALL, self._px(x, y), 2)
        circles = zip(frame.centers, frame.radii) if frame.occupancy is None else ()
        for (x, y), r in circles:
            c = self._px(x, y)
            pg.draw.circle(s, _SAFETY, c, self._len(r + frame.safety), 1)
            if r > 0:
                pg.draw.circle(s, _OBSTACLE, c, self._len(r))
            else:
                h = max(3, self._len(0.03))
                pg.draw.rect(s, _OBSTACLE, pg.Rect(c[0] - h, c[1] - h, 2 * h, 2 * h))
        if frame.global_path is not None and len(frame.global_path) > 1:
            pg.draw.lines(s, _GLOBAL_PATH, False, [self._px(x, y) for x, y in frame.global_path], 1)
        if len(frame.path) > 1:
            pg.draw.lines(s, _PATH, False, [self._px(x, y) for x, y in frame.path], 2)
        if frame.aim is not None:
            pg.draw.circle(s, _AIM, self._px(*frame.aim), max(4, self._len(0.05)), 2)
        sx, sy = self._px(*frame.start)
        pg.draw.circle(s, _START, (sx, sy), 4, 1)
        if frame.virtual_obstacle is not None:
            vx, vy = self._px(*frame.virtual_obstacle)
            h = max(4, self._len(0.06))
            pg.draw.rect(s, _VIRTUAL, pg.Rect(vx - h, vy - h, 2 * h, 2 * h), 2)
        rx, ry = self._px(*frame.robot)
        rr = self._len(frame.robot_radius)
        pg.draw.circle(s, _ROBOT, (rx, ry), rr)
        pg.draw.circle(s, _COLLIDED if frame.collided else _ROBOT_EDGE, (rx, ry), rr, 2)
        hx = frame.robot[0] + frame.robot_radius * math.cos(frame.heading)
        hy = frame.robot[1] + frame.robot_radius * math.sin(frame.heading)
        pg.draw.line(s, _ROBOT_EDGE, (rx, ry), self._px(hx, hy), 2)
        if frame.wheeled:  # the nose: a triangle on the front of the disc, along the heading
            c, sn, r = math.cos(frame.heading), math.sin(frame.heading), frame.robot_radius
            tip = self._px(frame.robot[0] + 1.35 * r * c, frame.robot[1] + 1.35 * r * sn)
            left = self._px(
                frame.robot[0] + 0.8 * r * c - 0.45 * r * sn, frame.robot[1] + 0.8 * r * sn + 0.45 * r * c
            )
            right = self._px(
                frame.robot[0] + 0.8 * r * c + 0.45 * r * sn, frame.robot[1] + 0.8 * r * sn - 0.45 * r * c
            )
            pg.draw.polygon(s, _ROBOT_EDGE, [tip, left, right])
        gx, gy = self._px(*frame.goal)  # on top of the robot, so that it stays visible at the end
        g = max(6, self._len(0.08))
        tri = [(gx, gy - g), (gx - g, gy + g), (gx + g, gy + g)]
        pg.draw.polygon(s, _GOAL, tri)
        pg.draw.polygon(s, _TEXT, tri, 1)
        if self.font is not None:  # the panel last, so that nothing of the arena covers it
            pg.draw.rect(s, _PANEL, pg.Rect(0, 0, self.width, self.panel))
            pg.draw.line(s, _WALL, (0, self.panel - 1), (self.width, self.panel - 1), 1)
            if frame.text:
                img = self.font.render("   ".join(frame.text), True, _TEXT)
                room = self.width - 16
                if img.get_width() > room:  # a small frame: the line shrunk to fit, never cut off
                    h = max(1, round(img.get_height() * room / img.get_width()))
                    img = pg.transform.smoothscale(img, (room, h))
                s.blit(img, (8, 4 + (self.panel - 8 - img.get_height()) // 2))
        return s

    def _draw_grid(self, cells: np.ndarray, extent: tuple[float, float, float, float]) -> None:
        """Occupied cells (bool, row 0 at the bottom) over ``extent``, as one scaled image."""
        pg = self.pygame
        xmin, ymin, xmax, ymax = extent
        a, b = self._px(xmin, ymax), self._px(xmax, ymin)
        w, h = b[0] - a[0], b[1] - a[1]
        if w <= 0 or h <= 0:
            return
        rgb = np.where(
            cells[::-1].T[..., None], np.array(_OBSTACLE, np.uint8), np.array(_BACKGROUND, np.uint8)
        )
        image = pg.surfarray.make_surface(np.ascontiguousarray(rgb, dtype=np.uint8))  # (columns, rows, 3)
        self.surface.blit(pg.transform.scale(image, (w, h)), a)

    def rgb_array(self, frame: SceneView) -> np.ndarray:
        """The frame as a ``uint8`` array of shape ``(height, width, 3)``."""
        self.draw(frame)
        arr = self.pygame.surfarray.array3d(self.surface)  # (width, height, 3)
        return np.ascontiguousarray(np.transpose(arr, (1, 0, 2)), dtype=np.uint8)

    def show(self, frame: SceneView, fps: int) -> None:
        """Draw ``frame`` in the window, at most ``fps`` frames per second."""
        pg = self.pygame
        self.draw(frame)
        if self.window is None:  # pragma: no cover - made with human=False
            return
        pg.event.pump()
        self.window.blit(self.surface, (0, 0))
        pg.display.flip()
        if self.clock is not None:
            self.clock.tick(fps)

    def close(self) -> None:
        if self.window is not None:
            self.pygame.display.quit()
            self.window = None
