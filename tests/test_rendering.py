"""Rendering (vo_gym.sim.rendering), RecordVideo, and the ``vo-gym play`` command."""

import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import vo_gym  # noqa: F401
from vo_gym.app.cli import main
from vo_gym.app.commands import play
from vo_gym.app.commands.play import SCENARIOS
from vo_gym.sim.envs.virtual_obstacle import VirtualObstacleEnv, scenario_choices
from vo_gym.sim.rendering import Renderer, view_of

pytest.importorskip("pygame")


def _robot_pixel(env, frame):
    """The (row, column) half a radius behind the robot's centre (the heading line starts at the centre)."""
    view = view_of(env)
    x, y = env.world.position
    x -= 0.5 * env.robot.radius * math.cos(env.heading)
    y -= 0.5 * env.robot.radius * math.sin(env.heading)
    col, row = env._renderer.pixel(view.view, x, y)
    return row, col


def test_rgb_array_frames():
    env = gym.make("vo_gym/VirtualObstacle-v0", scenario="random", render_mode="rgb_array", render_size=320)
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.array([0.5], np.float32))
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8 and frame.shape == (320, 320, 3)
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5  # not blank
    row, col = _robot_pixel(env.unwrapped, frame)
    assert tuple(frame[row, col]) == (40, 120, 220)  # the robot's colour
    # obstacles are drawn in their colour at their centres
    view = view_of(env.unwrapped)
    assert view.centers.shape == (10, 2) and view.beam_ends is not None and len(view.beam_ends) > 0


def test_the_text_is_in_a_panel_above_the_arena_never_over_it():
    """The frame's text has its own band at the top; the arena (walls, obstacles) is scaled into the
    rest of the frame, so no text is drawn over a wall or an obstacle (issue 17)."""
    env = VirtualObstacleEnv("random", lam=0.4, render_mode="rgb_array", render_size=300)
    env.reset(seed=3)
    frame = env.render()
    r = env._renderer
    view = view_of(env)
    top = r.panel
    assert 14 <= top < 40
    # the panel: its background and the text's dark pixels, nothing of the drawing's other colours
    band = frame[: top - 1].reshape(-1, 3)
    assert {tuple(c) for c in np.unique(band, axis=0)} >= {(236, 236, 236), (20, 20, 20)}
    xmin, ymin, xmax, ymax = view.bounds
    (c0, r0), (c1, r1) = r.pixel(view.view, xmin, ymax), r.pixel(view.view, xmax, ymin)
    assert r0 > top and r1 <= frame.shape[0] and c0 >= 0 and c1 <= frame.shape[1]
    # every obstacle lies below the panel (a safety circle may reach beyond the walls: the panel covers it)
    for (x, y), rad in zip(view.centers, view.radii):
        assert r.pixel(view.view, x, y + rad)[1] > top
    # the wall's top edge is drawn in the wall's colour, below the panel
    assert tuple(frame[r0, (c0 + c1) // 2]) == (90, 90, 90)


def test_a_line_too_long_for_a_small_frame_is_shrunk_to_fit_not_cut_off():
    """At 160 pixels, play's panel line of a LambdaTuning run ("step 34   lam 0.824 (fixed)   goal
    reached", wider than the frame at the smallest font) is scaled into the panel, inside its 8-pixel
    margins, so that its end stays in the picture; a line that fits is drawn as it is."""
    env = VirtualObstacleEnv("paper-a3", lam=0.48, render_mode="rgb_array", render_size=160)
    env.reset(seed=0)
    env.render()
    r = env._renderer
    view = view_of(env)
    top = r.panel

    def text_columns(text):
        view.text = text
        band = r.rgb_array(view)[: top - 1]
        dark = np.any(band < 200, axis=-1)  # the text's pixels (the panel is (236, 236, 236))
        return np.flatnonzero(dark.any(axis=0))

    long = ["step 34", "lam 0.824 (fixed)", "goal reached"]
    assert r.font.size("   ".join(long))[0] > 160  # wider than the frame as drawn
    cols = text_columns(long)
    assert cols.min() >= 8 and cols.max() < 160 - 8  # inside the margins: nothing cut off
    assert cols.max() >= 160 - 8 - 6  # and as wide as the room allows (not shrunk further)
    short = ["step 0"]
    cols = text_columns(short)
    assert cols.min() >= 8 and cols.max() - cols.min() + 1 <= r.font.size("step 0")[0]
    env.close()


def test_frames_change_as_the_robot_moves():
    env = VirtualObstacleEnv("paper-a3", lam=0.48, render_mode="rgb_array")
    env.reset(seed=0)
    f0 = env.render()
    env.step(None)
    f1 = env.render()
    assert f0.shape == (600, 600, 3) and not np.array_equal(f0, f1)


def test_view_shows_the_virtual_obstacle_where_model_md_puts_it():
    env = VirtualObstacleEnv("paper-a3", lam=0.48, sensing="exact", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step(None)
    q = np.array(env.world.position)
    goal = env.scenario.goal
    rho_g = np.hypot(*(goal - q))
    rho_vo = 0.5 * (rho_g + min(env._rho))
    expected = q - rho_vo * (goal - q) / rho_g
    np.testing.assert_allclose(view_of(env).virtual_obstacle, expected, atol=1e-12)
    v = view_of(env)
    assert v.path.shape == (6, 2) and v.safety == pytest.approx(0.15 + 0.113)


def test_render_without_mode_warns_and_returns_none():
    env = VirtualObstacleEnv("paper-a3")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_render_before_reset_raises():
    env = VirtualObstacleEnv("paper-a3", render_mode="rgb_array")
    with pytest.raises(RuntimeError, match="reset"):
        env.render()


def test_human_mode_headless():
    env = VirtualObstacleEnv("paper-a1", lam=0.5, render_mode="human", render_size=200)
    env.reset(seed=0)
    for _ in range(3):
        env.step(None)
    assert env.render() is None
    assert env._renderer is not None and env._renderer.window is not None
    env.close()
    assert env._renderer is None


def test_record_video_writes_an_mp4(tmp_path):
    pytest.importorskip("moviepy")
    env = gym.make("vo_gym/VirtualObstacle-v0", lam=0.48, render_mode="rgb_array", render_size=200)
    env = gym.wrappers.RecordVideo(
        env, str(tmp_path / "videos"), episode_trigger=lambda e: True, disable_logger=True
    )
    env.reset(seed=0)
    while True:
        _, _, te, tr, _ = env.step(np.zeros(1, np.float32))
        if te or tr:
            break
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_renderer_directly():
    r = Renderer(128, 96)
    env = VirtualObstacleEnv("paper-a2", lam=0.5, diameter=0.1, step=0.05, margin=0.02)
    env.reset(seed=0)
    img = r.rgb_array(view_of(env))
    assert img.shape == (96, 128, 3) and img.dtype == np.uint8
    r.close()


@pytest.mark.integration
def test_pygame_is_imported_lazily(hang_timeout):
    code = (
        "import sys, vo_gym, gymnasium as gym; gym.make('vo_gym/VirtualObstacle-v0').reset(seed=0); "
        "print('pygame' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=hang_timeout)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


# -- vo-gym play --------------------------------------------------------------------------------------


def test_play_writes_a_gif(tmp_path, capsys):
    imageio = pytest.importorskip("imageio.v2")

    out = tmp_path / "a3.gif"
    assert main(["play", "--scenario", "paper-a3", "--lam", "0.48", "--out", str(out), "--size", "160"]) == 0
    frames = imageio.mimread(out)
    text = capsys.readouterr().out
    assert "reached the goal after 25 steps" in text
    assert len(frames) == 27 and frames[0].shape[:2] == (160, 160)


def test_play_writes_an_mp4(tmp_path, capsys):
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "sub" / "r.mp4"
    rc = main(
        [
            "play",
            "--scenario",
            "random",
            "--lam",
            "0.6",
            "--seed",
            "1",
            "--out",
            str(out),
            "--size",
            "128",
            "--max-steps",
            "15",
            "--sensing",
            "exact",
        ]
    )
    assert rc == 0 and out.stat().st_size > 1000
    assert "after 15 steps" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, match",
    [
        (["play", "--out", "x.avi"], "--out must end in .gif or .mp4"),
        (["play", "--lam", "-1", "--out", "x.gif"], "lam must be >= 0"),
        (["play", "--scenario", "nope", "--out", "x.gif"], "scenario"),
        (["play", "--fps", "0", "--out", "x.gif"], "--fps"),
        (["play", "--diameter", "0", "--out", "x.gif"], "diameter"),
    ],
)
def test_play_bad_arguments(argv, match, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "x.gif").exists()


def test_play_without_out_and_without_a_display_fails(capsys, monkeypatch):
    """Headless (SDL's dummy driver) and no --out: nothing could be shown, so it fails non-zero."""
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    assert main(["play", "--scenario", "paper-a1", "--max-steps", "3"]) == 2
    err = capsys.readouterr().err
    assert "SDL_VIDEODRIVER=dummy" in err and "--out FILE.gif" in err and len(err.strip().splitlines()) == 1


def test_play_without_display_variables_on_linux_fails(capsys, monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "x11")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(play.sys, "platform", "linux")
    assert play.why_no_display() == "neither DISPLAY nor WAYLAND_DISPLAY is set"
    monkeypatch.setenv("DISPLAY", ":0")
    assert play.why_no_display() is None


def test_play_window_mode_runs_the_episode_when_a_display_is_there(capsys, monkeypatch):
    monkeypatch.setattr(play, "why_no_display", lambda: None)  # SDL's dummy driver stands in for the window
    argv = [
        "play",
        "--scenario",
        "paper-a1",
        "--lam",
        "0.5",
        "--size",
        "100",
        "--max-steps",
        "3",
        "--fps",
        "1000",
    ]
    assert main(argv) == 0
    assert "paper-a1, lam=0.5: did not reach the goal after 3 steps" in capsys.readouterr().out


def test_play_unknown_scenario_lists_every_valid_name(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["play", "--scenario", "nope", "--out", "x.gif"]) == 2
    err = capsys.readouterr().err
    for name in ("paper-a1", "paper-a2", "paper-a3", "random", "moving", ".toml/.json"):
        assert name in err
    assert "'nope'" in err and len(err.strip().splitlines()) == 1


def test_play_missing_render_extra_is_one_line(capsys, tmp_path, monkeypatch):
    """An MP4 needs imageio (the render extra): one line naming it, nothing written. A GIF is written by
    Pillow, a core dependency, and needs no imageio."""
    monkeypatch.setitem(sys.modules, "imageio", None)  # None in sys.modules: importing it raises ImportError
    monkeypatch.setitem(sys.modules, "imageio.v2", None)
    assert main(["play", "--max-steps", "2", "--out", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err.strip()
    assert "pip install 'vo-gym[render]'" in err and "imageio" in err and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
    assert main(["play", "--max-steps", "2", "--size", "64", "--out", str(tmp_path / "x.gif")]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["x.gif"]


def test_play_lists_the_scenarios_the_env_accepts():
    assert SCENARIOS == scenario_choices()
    assert SCENARIOS == ["paper-a1", "paper-a2", "paper-a3", "random", "moving", "barn-test", "barn-train"]
