"""``vo-gym play``: watch episodes of ``vo_gym/VirtualObstacle-v0``, with a fixed lam or a trained policy
(the ``render`` extra; ``--run`` also needs the ``rl`` extra).

``vo-gym play --scenario paper-a3 --lam 0.48 --out a3.gif`` writes an animated GIF (or an MP4 for
``.mp4``); without ``--out`` the episodes are shown in a window (an error where there is no display).
``vo-gym play --run RUN`` plays the policy of a ``vo-gym train`` run on its env with its config, wrappers
included, deterministically (like rl-baselines3-zoo's ``enjoy``; :class:`vo_gym.agents.rl.watch.RunWatcher`):
λ at every step for a run on ``VirtualObstacle-v0``, and for a run on the one-step ``LambdaTuning-v0``
the path of the λ the policy chose for the episode's robot.

The recording goes through the atomic writer (:func:`vo_gym.core.io.save_atomic`): its temporary file
is made before the first episode and renamed onto ``--out`` after the last, so an interrupt (Ctrl-C,
SIGTERM) leaves the old file as it was and no temporary behind. An existing ``--out`` is replaced only
with ``--overwrite``. A GIF is written by Pillow with one palette for all frames; an MP4 is streamed
to ffmpeg (imageio-ffmpeg) frame by frame.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.app.commands import add_command, add_overwrite_argument, add_progress_argument, progress_from_args
from vo_gym.core.config import shown
from vo_gym.core.extras import require
from vo_gym.core.io import check_new_files, check_writable, remove_stale_temporaries, save_atomic
from vo_gym.core.paper import DEFAULT_ROBOT, PAPER_LAMBDA, TEST_SCENARIO
from vo_gym.core.scenarios import SCENARIO_SETS, scenario_names

#: the scenarios --scenario accepts besides barn:<i>, map:<name> and a file (as the env's
#: ``scenario_choices()``; the env module itself, which imports gymnasium and pymunk, is imported only when
#: the command runs)
SCENARIOS = [*scenario_names(), "random", "moving", *SCENARIO_SETS]
#: the env's ``guide`` values (``vo_gym.sim.guide.GUIDES``, not imported here for the same reason)
GUIDES = ("direct", "global-path")
#: a GIF's frames are kept (one byte a pixel) until it is written: at most this many bytes of them
MAX_GIF_BYTES = 1 << 30
#: how long the last frame of an episode is shown, seconds
HOLD = 1.0

#: the line of ``vo-gym -h`` and the head of ``vo-gym play -h``
HELP = "watch episodes of VirtualObstacle-v0 (a fixed lam or a trained policy) in a window, a GIF or an MP4"
DESCRIPTION = """Play episodes of vo_gym/VirtualObstacle-v0 with a fixed lam, or with the policy of a vo-gym
train run (--run: its env, config and wrappers, deterministic actions), and write the frames to FILE.gif
or FILE.mp4 (or show them in a window without --out)."""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "play", run, help=HELP, description=DESCRIPTION)
    p.add_argument(
        "--run",
        help="a vo-gym train run directory (or a policy .safetensors inside one): play its policy on its env "
        "(VirtualObstacle-v0: lam at every step; LambdaTuning-v0: the path of the lam it chose)",
    )
    p.add_argument(
        "--which",
        default="final",
        choices=("final", "best", "latest"),
        help="with --run: policy.safetensors, eval/best_policy.safetensors or the newest checkpoint "
        "(default final)",
    )
    p.add_argument(
        "--scenario",
        help=f"{', '.join(SCENARIOS)}, barn:<0..299>, map:<name>, or a .toml/.json/.yaml file "
        f"(default {TEST_SCENARIO}; with --run, the run's)",
    )
    p.add_argument(
        "--lam",
        type=float,
        help=f"the fixed robot size factor (>= 0; default {PAPER_LAMBDA:g}; not with --run)",
    )
    p.add_argument(
        "--episodes", type=int, default=1, help="episodes, seeded --seed, --seed + 1, ... (default 1)"
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the first episode (random scenarios, drawn robots; default 0)",
    )
    p.add_argument("--out", help="FILE.gif or FILE.mp4 (default: show in a window)")
    add_overwrite_argument(p, "--out")
    p.add_argument("--sensing", choices=("lidar", "exact"), help="default lidar (not with --run)")
    p.add_argument(
        "--guide",
        choices=GUIDES,
        help="direct: attracted by the goal; global-path: by a point ahead on a global path (default direct; "
        "with --run, the run's)",
    )
    r = DEFAULT_ROBOT
    p.add_argument(
        "--diameter",
        type=float,
        help=f"robot diameter, metres (default {r.diameter}; with a LambdaTuning-v0 run: drawn per episode)",
    )
    p.add_argument("--step", type=float, help=f"step size, metres (default {r.step})")
    p.add_argument("--margin", type=float, help=f"safety margin, metres (default {r.margin})")
    p.add_argument("--fps", type=int, default=10, help="frames per second of the recording (default 10)")
    p.add_argument(
        "--every", type=int, default=1, help="record every N-th step (and each episode's last; default 1)"
    )
    p.add_argument("--size", type=int, default=600, help="frame size in pixels (default 600)")
    p.add_argument("--max-steps", type=int, help="step budget (default: the planner's)")
    add_progress_argument(p)


# -- the recordings ------------------------------------------------------------------------------------


def check_gif_frames(frames: int, size: int) -> None:
    """Refuse, before the episode, a GIF of up to ``frames`` frames of ``size``² pixels (one byte each, as
    :class:`_Gif` keeps them) beyond :data:`MAX_GIF_BYTES`."""
    need = frames * size * size
    if need > MAX_GIF_BYTES:
        raise ValueError(
            f"--out records up to {frames} frames (the episodes' step budgets) of {size}x{size} pixels, "
            f"{need / 2**30:.3g} GiB, beyond the cap of {MAX_GIF_BYTES / 2**30:g} GiB "
            "(vo_gym.app.commands.play.MAX_GIF_BYTES): record fewer frames (--every, --episodes, "
            "--max-steps), smaller ones (--size), or an .mp4, which is streamed"
        )


class _Window:
    """No recording: the env shows its frames itself (``render_mode="human"``)."""

    frames = 0

    def add(self, frame: np.ndarray) -> None:  # pragma: no cover - never called
        raise AssertionError("a window records nothing")

    def hold(self) -> None:
        pass


class _Gif:
    """Frames as palette images: one palette for all, the renderer's colours
    (:func:`vo_gym.sim.rendering.palette`), without dithering, so that the flat colours of the drawing
    stay flat and Pillow stores each frame as its change from the one before."""

    def __init__(self, fps: int) -> None:
        from vo_gym.sim.rendering import palette

        self.Image = Image = require("PIL.Image", "render", "writing a GIF", package="Pillow")
        self.ms = 1000.0 / fps
        self.images: list[Any] = []
        self.durations: list[float] = []
        colours = palette()
        flat = [c for rgb in colours for c in rgb]
        self.palette = Image.new("P", (1, 1))
        self.palette.putpalette(flat + flat[:3] * (256 - len(colours)))
        self.bytes = 0

    @property
    def frames(self) -> int:
        return len(self.images)

    def add(self, frame: np.ndarray) -> None:
        Image = self.Image
        rgb = Image.fromarray(np.ascontiguousarray(frame, dtype=np.uint8))
        image = rgb.quantize(palette=self.palette, dither=Image.Dither.NONE)
        self.bytes += image.width * image.height
        if self.bytes > MAX_GIF_BYTES:
            raise ValueError(
                f"the GIF's frames would take more than {MAX_GIF_BYTES >> 20} MiB before it is written "
                "(vo_gym.app.commands.play.MAX_GIF_BYTES): record fewer frames (--every, --episodes, "
                "--max-steps), smaller ones (--size), or an .mp4, which is streamed"
            )
        self.images.append(image)
        self.durations.append(self.ms)

    def hold(self) -> None:
        if self.durations:
            self.durations[-1] += HOLD * 1000.0

    def save(self, path: str) -> None:
        if not self.images:  # pragma: no cover - every episode records its first frame
            raise ValueError("no frame to write")
        first, *rest = self.images
        first.save(
            path,
            format="GIF",
            save_all=True,
            append_images=rest,
            duration=[int(round(d)) for d in self.durations],
            loop=0,
            optimize=False,
        )


class _Mp4:
    """Frames streamed to ffmpeg (libx264) as they come."""

    def __init__(self, writer: Any, fps: int) -> None:
        self.writer = writer
        self.fps = fps
        self.frames = 0
        self.last: np.ndarray | None = None

    def add(self, frame: np.ndarray) -> None:
        self.writer.append_data(frame)
        self.last = frame
        self.frames += 1

    def hold(self) -> None:
        for _ in range(int(round(HOLD * self.fps))):
            if self.last is not None:
                self.writer.append_data(self.last)


# -- the command ---------------------------------------------------------------------------------------


def _check(args: argparse.Namespace) -> Path | None:
    out = check_writable(args.out) if args.out is not None else None
    if out is not None and out.suffix.lower() not in (".gif", ".mp4"):
        raise ValueError(f"--out must end in .gif or .mp4, got {str(out)!r}")
    for name in ("fps", "episodes", "every"):
        v = getattr(args, name)
        if v < 1:
            raise ValueError(f"--{name} must be a whole number >= 1, got {v}")
    if not 0 <= args.seed <= 2**63 - args.episodes:  # gymnasium's reset(seed=-1) is a traceback
        raise ValueError(
            f"--seed must be a whole number in [0, 2**63) (each episode's seed, --seed + k for k < "
            f"--episodes {args.episodes}), got {shown(args.seed)}"
        )
    if args.run is not None:
        fixed = [f"--{n}" for n in ("lam", "sensing") if getattr(args, n) is not None]
        if fixed:
            raise ValueError(
                f"{' and '.join(fixed)} cannot be used with --run: the policy chooses lam and senses as it "
                "was trained"
            )
    return out


def _fixed_env(args: argparse.Namespace, render_mode: str) -> Any:
    import gymnasium as gym

    r = DEFAULT_ROBOT
    kwargs: dict[str, Any] = dict(
        scenario=args.scenario or TEST_SCENARIO,
        lam=PAPER_LAMBDA if args.lam is None else args.lam,
        sensing=args.sensing or "lidar",
        diameter=r.diameter if args.diameter is None else args.diameter,
        step=r.step if args.step is None else args.step,
        margin=r.margin if args.margin is None else args.margin,
        render_size=args.size,
        render_mode=render_mode,
    )
    for key in ("guide", "max_steps"):
        if getattr(args, key) is not None:
            kwargs[key] = getattr(args, key)
    return gym.make("vo_gym/VirtualObstacle-v0", **kwargs)  # checks the arguments


def run(args: argparse.Namespace) -> int:
    out = _check(args)
    require("pygame", "render", "vo-gym play")
    if out is not None:
        check_new_files([out], overwrite=args.overwrite)
        if out.suffix.lower() == ".mp4":
            require("imageio.v2", "render", "recording an MP4", package="imageio")
    render_mode = "rgb_array" if out is not None else "human"
    if args.run is not None:
        from vo_gym.agents.rl.watch import RunWatcher

        source: Any = _Policy(
            RunWatcher(
                args.run,
                args.which,
                overrides={
                    "scenario": args.scenario,
                    "guide": args.guide,
                    "max_steps": args.max_steps,
                    "diameter": args.diameter,
                    "step": args.step,
                    "margin": args.margin,
                },
                render_mode=render_mode,
                render_size=args.size,
            )
        )
    else:
        env = _fixed_env(args, render_mode)
        source = _FixedLambda(env)
        if out is not None and out.suffix.lower() == ".gif":
            try:
                # the reset's frame, every --every-th step's and the last one's
                per_episode = env.unwrapped.config.max_budget() // args.every + (1 if args.every == 1 else 2)
                check_gif_frames(args.episodes * per_episode, args.size)
            except ValueError:
                source.close()
                raise
    try:
        no_display = None if out is not None else why_no_display()
        if no_display is not None:
            raise ValueError(
                f"cannot show the episode in a window ({no_display}): pass --out FILE.gif or --out FILE.mp4"
            )
        seeds = [args.seed + k for k in range(args.episodes)]
        bar = _progress_bar(progress_from_args(args), len(seeds))
        try:
            if out is None:
                lines = _play(source, seeds, _Window(), args.every, bar)
                written = ""
            else:
                remove_stale_temporaries(out.parent, [out.name])
                lines, frames = _record(source, seeds, out, args.fps, args.every, bar)
                written = f"wrote {frames} frames to {out} ({out.stat().st_size / 1024:.0f} KiB)"
        finally:
            if bar is not None:
                bar.close()
    finally:
        source.close()
    for line in lines:
        print(line)
    if written:
        print(written)
    return 0


def _record(
    source: Any, seeds: list[int], out: Path, fps: int, every: int, bar: Any
) -> tuple[list[str], int]:
    """Play the episodes into ``out`` through the atomic writer; return the summary lines and the frames.

    A file that cannot be written is named as ``--out`` (not as the writer's temporary beside it)."""
    try:
        return _record_atomically(source, seeds, out, fps, every, bar)
    except OSError as exc:
        if exc.filename is not None and Path(exc.filename).name.startswith(f".{out.name}."):
            raise type(exc)(exc.errno, exc.strerror, str(out)) from None
        raise


def _record_atomically(
    source: Any, seeds: list[int], out: Path, fps: int, every: int, bar: Any
) -> tuple[list[str], int]:
    result: dict[str, Any] = {}
    if out.suffix.lower() == ".gif":

        def save(tmp: str) -> None:
            sink = _Gif(fps)
            result["lines"] = _play(source, seeds, sink, every, bar)
            if bar is not None:
                bar.set_description_str("writing")
            sink.save(tmp)
            result["frames"] = sink.frames

        save_atomic(out, save)
    else:
        imageio = require("imageio.v2", "render", "recording an MP4", package="imageio")

        def save(tmp: str) -> None:
            try:
                writer = imageio.get_writer(tmp, fps=fps, codec="libx264", macro_block_size=1)
            except (ImportError, ValueError, RuntimeError) as exc:
                raise ValueError(f"could not write {str(out)!r} (MP4 needs imageio-ffmpeg): {exc}") from exc
            sink = _Mp4(writer, fps)
            try:
                result["lines"] = _play(source, seeds, sink, every, bar)
            except BaseException:
                # imageio's writer is not closed when its ``with`` block raises: ffmpeg would go on and
                # write into the temporary after the atomic writer removed it
                with contextlib.suppress(Exception):
                    writer.close()
                raise
            writer.close()
            result["frames"] = sink.frames

        save_atomic(out, save, suffix=".mp4")  # ffmpeg picks the container from the name
    return result["lines"], result["frames"]


def _play(source: Any, seeds: list[int], sink: Any, every: int, bar: Any) -> list[str]:
    """Every episode into ``sink`` (each recorded step's frame, each episode's last held); the summaries."""
    lines = []
    record = not isinstance(sink, _Window)
    for k, seed in enumerate(seeds):
        if bar is not None:
            bar.set_postfix_str(f"episode {k + 1}/{len(seeds)}")

        calls = itertools.count()  # 0 at the reset, then one per step

        def on_step(env: Any, info: dict[str, Any], done: bool, calls: Any = calls) -> None:
            n = next(calls)
            if record and (done or n % every == 0):
                sink.add(env.render())
            if bar is not None and n:
                bar.update(1)

        lines.append(source.play(seed, on_step, k, len(seeds)))
        sink.hold()
    return lines


def _progress_bar(show: bool, episodes: int) -> Any:
    if not show:
        return None
    tqdm = require("tqdm.auto", "render", "the progress bar of vo-gym play", package="tqdm").tqdm
    return tqdm(desc="play", unit="step", leave=False)


def _status(info: dict[str, Any]) -> str:
    if info["reached"]:
        return "reached the goal"
    if info["collided"]:
        return "collided"
    if info.get("stuck"):
        return "stuck"
    return "did not reach the goal"


def _terms(info: dict[str, Any]) -> str:
    return (
        f"fitness {info['fitness']:.6g} (alphapath {info['alphapath']:.6g}, d {info['d']:.6g}), "
        f"min safe {info['min_safe']:.4g} m"
    )


class _FixedLambda:
    """Episodes of one env with a fixed lam (the action is ignored)."""

    def __init__(self, env: Any) -> None:
        self.env = env
        self.action = np.zeros(1, dtype=np.float32)

    def play(self, seed: int, on_step: Callable[..., None], k: int, n: int) -> str:
        env = self.env
        _, info = env.reset(seed=seed)
        on_step(env, info, False)
        while True:
            _, _, terminated, truncated, info = env.step(self.action)
            done = bool(terminated or truncated)
            on_step(env, info, done)
            if done:
                break
        cfg = env.unwrapped.config
        head = (
            f"{cfg.scenario if isinstance(cfg.scenario, str) else env.unwrapped.scenario.name}, lam={cfg.lam}"
        )
        if n > 1:
            head = f"episode {k + 1}/{n} (seed {seed}), {env.unwrapped.scenario.name}, lam={cfg.lam}"
        return f"{head}: {_status(info)} after {info['steps']} steps; {_terms(info)}"

    def close(self) -> None:
        self.env.close()


class _Policy:
    """Episodes of a trained run's policy (:class:`vo_gym.agents.rl.watch.RunWatcher`)."""

    def __init__(self, watcher: Any) -> None:
        self.watcher = watcher

    def play(self, seed: int, on_step: Callable[..., None], k: int, n: int) -> str:
        return _watched_line(self.watcher.episode(seed, on_step), seed, k, n)

    def close(self) -> None:
        self.watcher.close()


def _watched_line(w: Any, seed: int, k: int, n: int) -> str:
    ep, info = w.episode, w.info
    head = f"episode {k + 1}/{n} (seed {seed}), {ep.scenario.name}"
    if w.lam is not None:
        r = w.robot
        head += (
            f", robot diameter {r['diameter']:.4g} m, step {r['step']:.4g} m, margin {r['margin']:.4g} m: "
            f"the policy chose lam {w.lam:.4g}"
        )
    else:
        head += f": lam {ep.lams.min():.3f} to {ep.lams.max():.3f} (mean {ep.lams.mean():.3f})"
    return f"{head}; {_status(info)} after {info['steps']} steps; {_terms(info)}"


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
