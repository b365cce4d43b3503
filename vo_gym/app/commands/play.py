"""``vo-gym play``: run one episode of ``vo_gym/VirtualObstacle-v0`` and record it (the ``render`` extra).

``vo-gym play --scenario paper-a3 --lam 0.48 --out a3.gif`` writes an animated GIF (or an MP4 for
``.mp4``); without ``--out`` the episode is shown in a window (an error where there is no display).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.app.commands import add_command
from vo_gym.core.config import shown
from vo_gym.core.extras import require
from vo_gym.core.io import check_writable
from vo_gym.core.paper import DEFAULT_ROBOT, PAPER_LAMBDA, TEST_SCENARIO
from vo_gym.core.scenarios import SCENARIO_SETS, scenario_names

#: the scenarios --scenario accepts besides barn:<i>, map:<name> and a file (as the env's
#: ``scenario_choices()``; the env module itself, which imports gymnasium and pymunk, is imported only when
#: the command runs)
SCENARIOS = [*scenario_names(), "random", "moving", *SCENARIO_SETS]


#: the line of ``vo-gym -h`` and the head of ``vo-gym play -h``
HELP = "run one episode of VirtualObstacle-v0 with a fixed lam and record it (GIF or MP4)"
DESCRIPTION = """Run one episode of vo_gym/VirtualObstacle-v0 with a fixed lam and write its frames to
FILE.gif or FILE.mp4 (or show them in a window without --out)."""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "play", run, help=HELP, description=DESCRIPTION)
    p.add_argument(
        "--scenario",
        default=TEST_SCENARIO,
        help=f"{', '.join(SCENARIOS)}, barn:<0..299>, map:<name>, or a .toml/.json/.yaml file "
        f"(default {TEST_SCENARIO})",
    )
    p.add_argument(
        "--lam",
        type=float,
        default=PAPER_LAMBDA,
        help=f"the robot size factor (>= 0; default {PAPER_LAMBDA:g})",
    )
    p.add_argument("--out", help="FILE.gif or FILE.mp4 (default: show in a window)")
    p.add_argument("--seed", type=int, default=0, help="seed of the episode (random scenarios; default 0)")
    p.add_argument("--sensing", choices=("lidar", "exact"), default="lidar", help="default lidar")
    r = DEFAULT_ROBOT
    p.add_argument(
        "--diameter", type=float, default=r.diameter, help=f"robot diameter, metres (default {r.diameter})"
    )
    p.add_argument("--step", type=float, default=r.step, help=f"step size, metres (default {r.step})")
    p.add_argument(
        "--margin", type=float, default=r.margin, help=f"safety margin, metres (default {r.margin})"
    )
    p.add_argument("--fps", type=int, default=10, help="frames per second of the recording (default 10)")
    p.add_argument("--size", type=int, default=600, help="frame size in pixels (default 600)")
    p.add_argument("--max-steps", type=int, help="step budget (default: the planner's)")


def run(args: argparse.Namespace) -> int:
    import gymnasium as gym

    out = check_writable(args.out) if args.out is not None else None
    if out is not None and out.suffix.lower() not in (".gif", ".mp4"):
        raise ValueError(f"--out must end in .gif or .mp4, got {str(out)!r}")
    if args.fps < 1:
        raise ValueError(f"--fps must be >= 1, got {args.fps}")
    if args.seed is not None and not 0 <= args.seed < 2**63:  # gymnasium's reset(seed=-1) is a traceback
        raise ValueError(f"--seed must be a whole number in [0, 2**63), got {shown(args.seed)}")
    require("pygame", "render", "vo-gym play")
    if out is not None:
        require("imageio", "render", "recording a GIF or MP4")
    kwargs: dict[str, Any] = dict(
        scenario=args.scenario,
        lam=args.lam,
        sensing=args.sensing,
        diameter=args.diameter,
        step=args.step,
        margin=args.margin,
        render_size=args.size,
        render_mode="rgb_array" if out is not None else "human",
    )
    if args.max_steps is not None:
        kwargs["max_steps"] = args.max_steps
    env = gym.make("vo_gym/VirtualObstacle-v0", **kwargs)  # checks the arguments
    if out is not None:
        try:
            check_frames(env.unwrapped.config.max_budget() + 1, args.size)
        except ValueError:
            env.close()
            raise
    no_display = None if out is not None else why_no_display()
    if no_display is not None:
        env.close()
        raise ValueError(
            f"cannot show the episode in a window ({no_display}): pass --out FILE.gif or --out FILE.mp4"
        )
    try:
        frames, info = play_episode(env, seed=args.seed, record=out is not None)
    finally:
        env.close()
    if out is not None:
        write_video(frames, out, args.fps)
    status = (
        "reached the goal"
        if info["reached"]
        else "collided"
        if info["collided"]
        else "stuck"
        if info["stuck"]
        else "did not reach the goal"
    )
    print(
        f"{args.scenario}, lam={args.lam}: {status} after {info['steps']} steps; fitness "
        f"{info['fitness']:.6g} (alphapath {info['alphapath']:.6g}, d {info['d']:.6g}), min safe "
        f"{info['min_safe']:.4g} m" + (f"; wrote {len(frames)} frames to {out}" if out is not None else "")
    )
    return 0


#: The most memory the frames of a recorded episode may take (``--out``): they are kept until the video
#: is written, one ``--size``² × 3 bytes frame per step, up to the episode's step budget.
MAX_FRAME_BYTES: int = 2 * 2**30


def check_frames(frames: int, size: int) -> None:
    """Refuse a recording of up to ``frames`` frames of ``size``² pixels beyond :data:`MAX_FRAME_BYTES`."""
    need = frames * size * size * 3
    if need > MAX_FRAME_BYTES:
        raise ValueError(
            f"--out records up to {frames} frames (the episode's step budget) of {size}x{size} pixels, "
            f"{need / 2**30:.3g} GiB, beyond the cap of {MAX_FRAME_BYTES / 2**30:g} GiB "
            "(vo_gym.app.commands.play.MAX_FRAME_BYTES): a smaller --size or --max-steps; to go beyond, "
            "raise vo_gym.app.commands.play.MAX_FRAME_BYTES"
        )


def why_no_display() -> str | None:
    """Why pygame cannot open a window here (SDL's dummy or offscreen video driver; on Linux, no X11 or
    Wayland display), or None if it can."""
    driver = os.environ.get("SDL_VIDEODRIVER", "")
    if driver.lower() in ("dummy", "offscreen"):
        return f"SDL_VIDEODRIVER={driver}"
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        return "neither DISPLAY nor WAYLAND_DISPLAY is set"
    return None


def play_episode(
    env: Any, seed: int | None = 0, record: bool = True
) -> tuple[list[np.ndarray], dict[str, Any]]:
    """Run one episode (the action is ignored: lam is fixed); return its frames and the last info."""
    _, info = env.reset(seed=seed)
    frames = [env.render()] if record else []
    action = np.zeros(1, dtype=np.float32)
    while True:
        _, _, terminated, truncated, info = env.step(action)
        if record:
            frames.append(env.render())
        if terminated or truncated:
            return frames, info


def write_video(frames: list[np.ndarray], path: Path, fps: int) -> None:
    """Write ``frames`` (uint8 H x W x 3) to a GIF (imageio) or an MP4 (imageio-ffmpeg)."""
    imageio = require("imageio.v2", "render", "recording a GIF or MP4", package="imageio")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        imageio.mimsave(path, frames, duration=1000.0 / fps, loop=0)
    else:
        try:
            with imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=1) as writer:
                for f in frames:
                    writer.append_data(f)
        except (ImportError, ValueError, RuntimeError) as exc:
            raise ValueError(f"could not write {str(path)!r} (MP4 needs imageio-ffmpeg): {exc}") from exc
