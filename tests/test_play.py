"""``vo-gym play``: a trained run's policy (``--run``), the recording through the atomic writer, the
refusal to replace a file, progress, several episodes, every N-th frame (issue 17 items 1, 6 and 7)."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vo_gym.app import cli
from vo_gym.app.cli import main
from vo_gym.app.commands import play

pytest.importorskip("pygame")

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "docs" / "results" / "models"
PPO = MODELS / "VirtualObstacle-v0-random-ppo"
SAC = MODELS / "LambdaTuning-v0-sac"


def _gif(path: Path) -> tuple[list[np.ndarray], list[int]]:
    from PIL import Image, ImageSequence

    with Image.open(path) as im:
        frames, durations = [], []
        for f in ImageSequence.Iterator(im):
            frames.append(np.asarray(f.convert("RGB")))
            durations.append(f.info["duration"])
    return frames, durations


def _temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if p.name.startswith(".") and ".tmp" in p.name]


# -- a fixed lam ----------------------------------------------------------------------------------------


def test_every_nth_step_and_each_episodes_last_frame_held(tmp_path, capsys):
    """paper-a3 at lam 0.48: 26 steps (the last one onto the goal), so --every 5 records the reset, steps
    5, 10, 15, 20, 25 and the last: 7 frames, the last shown 1 s longer; two episodes give 14."""
    out = tmp_path / "a3.gif"
    assert main(["play", "--lam", "0.48", "--every", "5", "--size", "64", "--out", str(out)]) == 0
    frames, durations = _gif(out)
    assert len(frames) == 7 and durations == [100] * 6 + [1100]
    assert "wrote 7 frames to" in capsys.readouterr().out
    out2 = tmp_path / "a3x2.gif"
    assert (
        main(["play", "--episodes", "2", "--every", "5", "--fps", "20", "--size", "64", "--out", str(out2)])
        == 0
    )
    frames2, durations2 = _gif(out2)
    text = capsys.readouterr().out.splitlines()
    assert len(frames2) == 14 and durations2 == [50] * 6 + [1050] + [50] * 6 + [1050]
    assert text[0].startswith("episode 1/2 (seed 0), paper-a3, lam=0.48: reached the goal after 25 steps")
    assert text[1].startswith("episode 2/2 (seed 1), paper-a3, lam=0.48: reached the goal after 25 steps")


def test_the_gif_keeps_every_colour_of_the_frames(tmp_path):
    """One palette, the renderer's colours: each frame of the GIF is the rendered frame, pixel for pixel,
    below the text panel (whose smoothed text edges are rounded to the palette's greys)."""
    import gymnasium as gym

    from vo_gym.sim.rendering import palette

    out = tmp_path / "r.gif"
    argv = [
        "play",
        "--scenario",
        "random",
        "--seed",
        "3",
        "--lam",
        "0.3",
        "--max-steps",
        "20",
        "--size",
        "96",
    ]
    assert main([*argv, "--out", str(out)]) == 0
    frames, _ = _gif(out)
    env = gym.make(
        "vo_gym/VirtualObstacle-v0",
        scenario="random",
        lam=0.3,
        max_steps=20,
        render_mode="rgb_array",
        render_size=96,
    )
    env.reset(seed=3)
    refs = [env.render()]
    for _ in range(20):
        env.step(np.zeros(1, np.float32))
        refs.append(env.render())
    top = env.unwrapped._renderer.panel
    assert len(frames) == len(refs) == 21
    for frame, ref in zip(frames, refs):
        assert np.array_equal(frame[top:], ref[top:])
        assert {tuple(c) for c in np.unique(frame.reshape(-1, 3), axis=0)} <= set(palette())
    # among them the virtual obstacle's orange
    assert any((240, 140, 0) in {tuple(c) for c in ref.reshape(-1, 3)} for ref in refs)


# -- the atomic writer, the refusal to replace ------------------------------------------------------------


def test_an_existing_out_is_refused_without_overwrite(tmp_path, capsys):
    out = tmp_path / "keep.gif"
    out.write_bytes(b"a good recording")
    assert main(["play", "--max-steps", "2", "--size", "64", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("vo-gym play: error:") and "--overwrite" in err and len(err.splitlines()) == 1
    assert out.read_bytes() == b"a good recording" and _temporaries(tmp_path) == []
    assert main(["play", "--max-steps", "2", "--size", "64", "--out", str(out), "--overwrite"]) == 0
    assert out.read_bytes()[:6] == b"GIF89a"


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_an_interrupt_while_recording_keeps_the_old_file_and_no_temporary(
    tmp_path, monkeypatch, capsys, suffix
):
    """The temporary is made before the first frame and renamed onto --out after the last: SIGTERM (the
    CLI's Terminated) on the third frame leaves the old file as it was and nothing else (exit 143)."""
    if suffix == ".mp4":
        pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / f"good{suffix}"
    out.write_bytes(b"a good recording")
    seen = []
    render = play._Gif.add if suffix == ".gif" else play._Mp4.add

    def add(self, frame):
        seen.append(_temporaries(tmp_path))
        if len(seen) == 3:
            raise cli.Terminated
        render(self, frame)

    monkeypatch.setattr(play._Gif if suffix == ".gif" else play._Mp4, "add", add)
    argv = ["play", "--scenario", "random", "--lam", "0.3", "--size", "64", "--out", str(out), "--overwrite"]
    assert main(argv) == 143
    assert all(len(t) == 1 for t in seen)  # the temporary existed from the first frame on
    assert capsys.readouterr().err.strip() == "vo-gym play: terminated"
    assert out.read_bytes() == b"a good recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]


def test_an_out_that_cannot_be_written_is_one_line_before_any_episode(tmp_path, capsys, monkeypatch):
    """--out below a file: one line (exit 2, the argument refused) naming the path, before an episode is
    played, and nothing of imageio's (no 'Exception ignored' at exit: no writer was opened)."""
    import gc

    (tmp_path / "file").write_text("x")
    played = []
    monkeypatch.setattr(play, "_play", lambda *a, **k: played.append(1))
    for name in ("x.gif", "x.mp4"):
        assert main(["play", "--out", str(tmp_path / "file" / name), "--size", "64"]) == 2
        gc.collect()
        err = capsys.readouterr().err.strip()
        assert err.startswith("vo-gym play: error:") and "file" in err and len(err.splitlines()) == 1
    assert played == []
    if sys.platform.startswith("linux"):  # a folder nobody can create a file in: /proc
        for name in ("x.gif", "x.mp4"):
            assert main(["play", "--out", f"/proc/{name}", "--size", "64"]) == 1
            gc.collect()
            err = capsys.readouterr().err.strip()
            assert err == f"vo-gym play: error: '/proc/{name}': No such file or directory (check the path)"
        assert played == []


def test_a_gif_too_large_to_keep_is_refused_in_one_line(tmp_path, capsys, monkeypatch):
    """The GIF's frames are kept until it is written (64 x 64 = 4096 bytes each here): beyond
    MAX_GIF_BYTES the frame is refused, the temporary removed and an older file kept."""
    out = tmp_path / "big.gif"
    out.write_bytes(b"a good recording")
    monkeypatch.setattr(play, "MAX_GIF_BYTES", 5 * 64 * 64)
    assert main(["play", "--size", "64", "--out", str(out), "--overwrite"]) == 2
    err = capsys.readouterr().err.strip()
    assert "MAX_GIF_BYTES" in err and "--every" in err and ".mp4" in err and len(err.splitlines()) == 1
    assert out.read_bytes() == b"a good recording" and _temporaries(tmp_path) == []
    assert (
        main(["play", "--size", "64", "--max-steps", "4", "--out", str(out), "--overwrite"]) == 0
    )  # 5 frames


def test_a_new_run_removes_the_temporaries_a_killed_run_left(tmp_path):
    stale = tmp_path / ".a.gif.k2j4x9.tmp"
    other = tmp_path / ".b.gif.k2j4x9.tmp"
    stale.write_bytes(b"half")
    other.write_bytes(b"half")
    assert main(["play", "--max-steps", "1", "--size", "64", "--out", str(tmp_path / "a.gif")]) == 0
    assert not stale.exists() and other.exists()


@pytest.mark.integration
@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_sigterm_during_the_write_leaves_the_old_recording(tmp_path, hang_timeout, headless_env, suffix):
    """The real command in its own process, stopped by SIGTERM while the temporary is being written (a GIF
    when Pillow writes it, an MP4 while ffmpeg is fed): exit 143, the old file as it was, no temporary."""
    if suffix == ".mp4":
        pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / f"good{suffix}"
    out.write_bytes(b"a good recording")
    what = "_Gif.save" if suffix == ".gif" else "_Mp4.add"
    script = (
        "import sys, time\n"
        "from vo_gym.app import cli\n"
        "from vo_gym.app.commands import play\n"
        f"real = play.{what}\n"
        "def slow(self, arg):\n"
        "    real(self, arg)\n"  # the real write into the temporary (the GIF's whole, the MP4's first frame)
        "    print('writing', flush=True)\n"
        "    while True:\n"  # ended by the signal only; short sleeps, because a signal that the kernel hands
        "        time.sleep(0.05)\n"  # to another of the child's threads does not wake a sleeping main thread
        f"play.{what} = slow\n"
        "argv = ['play', '--size', '64', '--max-steps', '3', '--overwrite', '--out']\n"
        f"sys.exit(cli.main([*argv, {str(out)!r}]))\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=headless_env
    )
    assert proc.stdout.readline().strip() == b"writing"
    (tmp,) = _temporaries(tmp_path)
    assert tmp.stat().st_size > 0 or suffix == ".mp4"  # (ffmpeg may not have flushed its first frame)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=hang_timeout)
    assert proc.returncode == 143, err.decode()
    assert err.decode().strip() == "vo-gym play: terminated"
    assert out.read_bytes() == b"a good recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]


# -- progress -----------------------------------------------------------------------------------------------


def test_progress_by_default_in_a_terminal_only(tmp_path, capsys, monkeypatch):
    argv = ["play", "--max-steps", "3", "--size", "64"]
    assert main([*argv, "--out", str(tmp_path / "a.gif")]) == 0
    assert capsys.readouterr().err == ""  # stderr is not a terminal here: no bar
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert main([*argv, "--out", str(tmp_path / "b.gif")]) == 0
    err = capsys.readouterr().err
    assert "play" in err and "step" in err and "episode 1/1" in err
    assert "writing: 3step" in err and "writing: :" not in err  # then the GIF is written (tqdm's desc)
    assert main([*argv, "--out", str(tmp_path / "c.gif"), "--no-progress"]) == 0
    assert capsys.readouterr().err == ""


# -- --run --------------------------------------------------------------------------------------------------


@pytest.mark.extra("rl")
def test_run_plays_the_ppo_policy_as_evaluation_does(tmp_path, capsys):
    """A shipped PPO run on its env and wrappers: the λ of every step are those of the evaluation's
    deterministic episode (LearnedPolicy, make_eval_env, run_episode) on the same seed."""
    from vo_gym.agents.rl.episodes import evaluate_policies
    from vo_gym.agents.rl.policies import LearnedPolicy
    from vo_gym.agents.rl.watch import RunWatcher

    policy = LearnedPolicy.from_run(PPO, name="ppo")
    (ref,) = evaluate_policies([policy], {"max_steps": 6}, [3])
    w = RunWatcher(PPO, overrides={"max_steps": 6}, render_size=64)
    try:
        watched = w.episode(3)
    finally:
        w.close()
    assert watched.episode.steps == ref.steps == 6
    np.testing.assert_array_equal(watched.episode.lams, ref.lams)
    np.testing.assert_array_equal(watched.episode.path, ref.path)
    assert len(set(ref.lams.round(6))) > 1  # λ changes from step to step: the policy acts

    out = tmp_path / "ppo.gif"
    argv = ["play", "--run", str(PPO), "--seed", "3", "--max-steps", "6", "--size", "64", "--out", str(out)]
    assert main(argv) == 0
    line, wrote = capsys.readouterr().out.splitlines()
    lams = ref.lams
    assert line.startswith(
        f"episode 1/1 (seed 3), random: lam {lams.min():.3f} to {lams.max():.3f} (mean {lams.mean():.3f}); "
        "did not reach the goal after 6 steps"
    )
    assert wrote.startswith(f"wrote 7 frames to {out}")
    assert len(_gif(out)[0]) == 7


#: every run shipped in docs/results/models (the README's and rl.md's, and rl-experiment's residual runs)
# the runs of the envs play shows (SceneLambda-v0's runs pick lambda once per scene: vo-gym tune --amortised)
SHIPPED = sorted(p.parent for p in MODELS.rglob("config.yml") if "SceneLambda-v0" not in p.read_text())


def test_the_shipped_runs_are_found():
    names = {p.relative_to(MODELS).as_posix() for p in SHIPPED}
    assert {
        PPO.name,
        SAC.name,
        "VirtualObstacle-v0-moving-ppo",
        "VirtualObstacle-v0-random-ppo-2.5M",
    } <= names
    assert sum(n.startswith("experiment/") for n in names) == 6


@pytest.mark.extra("rl")
@pytest.mark.parametrize(
    "run", [p for p in SHIPPED if p != SAC], ids=lambda p: p.relative_to(MODELS).as_posix()
)
def test_every_shipped_virtual_obstacle_run_plays_as_evaluation_does(run, tmp_path, capsys):
    """Each shipped VirtualObstacle-v0 run (static and moving scenes, the residual ones of rl-experiment):
    --run plays the λ of the evaluation's deterministic episode, into a GIF and into an MP4 of as many
    frames (4 steps: the start and a frame per step)."""
    import imageio.v3 as iio

    from vo_gym.agents.rl.episodes import evaluate_policies
    from vo_gym.agents.rl.policies import LearnedPolicy

    (ref,) = evaluate_policies([LearnedPolicy.from_run(run, name="p")], {"max_steps": 4}, [2])
    lams = ref.lams
    for suffix in (".gif", ".mp4"):
        out = tmp_path / f"run{suffix}"
        argv = [
            "play",
            "--run",
            str(run),
            "--seed",
            "2",
            "--max-steps",
            "4",
            "--size",
            "64",
            "--out",
            str(out),
        ]
        assert main(argv) == 0
        line, wrote = capsys.readouterr().out.splitlines()
        assert line.startswith("episode 1/1 (seed 2), ")
        assert f"lam {lams.min():.3f} to {lams.max():.3f} (mean {lams.mean():.3f}); " in line
        assert "did not reach the goal after 4 steps" in line and wrote.startswith(f"wrote 5 frames to {out}")
        if suffix == ".gif":
            frames = _gif(out)[0]
            assert len(frames) == 5
        else:  # the last frame held for a second at --fps: repeated
            frames = list(iio.imiter(out))
            assert len(frames) > 5 and np.array_equal(frames[-1], frames[-2])
        assert frames[0].shape == (64, 64, 3)


@pytest.mark.extra("rl")
def test_run_on_lambda_tuning_shows_the_path_of_the_chosen_lambda(tmp_path, capsys):
    """The SAC run (one-step LambdaTuning-v0): the λ the policy chose for the episode's robot (that of the
    amortised tuner for the same robot) and its path, played in VirtualObstacle-v0, point for point the
    path the one-step env scored."""
    from vo_gym.agents.rl.amortised import AmortisedTuner
    from vo_gym.agents.rl.watch import RunWatcher
    from vo_gym.core.config import RobotConfig

    w = RunWatcher(SAC, render_size=64)
    try:
        watched = w.episode(1)
    finally:
        w.close()
    tuning = watched.tuning_info
    robot = RobotConfig(**watched.robot)
    tuner = AmortisedTuner.from_run(SAC)
    try:
        (lam,) = tuner.predict([robot])
    finally:
        tuner.close()
    assert watched.lam == pytest.approx(lam, abs=1e-6) and watched.lam == tuning["lam"]
    np.testing.assert_array_equal(watched.episode.path, np.asarray(tuning["path"]))
    assert watched.episode.fitness == pytest.approx(tuning["fitness"], rel=1e-12)
    assert watched.episode.reached == tuning["reached"] is True

    out = tmp_path / "sac.gif"
    assert main(["play", "--run", str(SAC), "--seed", "1", "--size", "64", "--out", str(out)]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert line.startswith(
        f"episode 1/1 (seed 1), paper-a3, robot diameter {robot.diameter:.4g} m, step {robot.step:.4g} m, "
        f"margin {robot.margin:.4g} m: the policy chose lam {watched.lam:.4g}; reached the goal after "
        f"{watched.info['steps']} steps"
    )
    assert len(_gif(out)[0]) == len(tuning["path"])  # a frame at the start and one per point after it


@pytest.mark.extra("rl")
def test_run_on_lambda_tuning_takes_a_given_robot(capsys, monkeypatch):
    """--diameter, --step and --margin fix the robot of every episode (else drawn as in training): the
    same robot, the same λ, whatever the seed."""
    monkeypatch.setattr(play, "why_no_display", lambda: None)  # SDL's dummy driver stands in for the window
    argv = [
        "play",
        "--run",
        str(SAC),
        "--diameter",
        "0.4",
        "--step",
        "0.2",
        "--margin",
        "0.4",
        "--size",
        "64",
    ]
    assert main([*argv, "--episodes", "2"]) == 0
    a, b = capsys.readouterr().out.splitlines()
    robot = "paper-a3, robot diameter 0.4 m, step 0.2 m, margin 0.4 m: the policy chose lam "
    assert a.startswith(f"episode 1/2 (seed 0), {robot}") and b.startswith(f"episode 2/2 (seed 1), {robot}")
    assert a.split("lam ")[1] == b.split("lam ")[1]


@pytest.mark.extra("rl")
@pytest.mark.parametrize(
    "extra, match",
    [
        (["--lam", "0.3"], "--lam cannot be used with --run"),
        (["--sensing", "exact"], "--sensing cannot be used with --run"),
        (["--diameter", "0.4"], "--diameter cannot be changed"),
    ],
)
def test_run_refuses_what_the_policy_was_not_trained_with(extra, match, capsys, tmp_path):
    assert main(["play", "--run", str(PPO), *extra, "--out", str(tmp_path / "x.gif")]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.extra("rl")
def test_run_refuses_a_missing_run_and_an_env_it_cannot_show(tmp_path, capsys):
    assert main(["play", "--run", str(tmp_path / "nope"), "--out", str(tmp_path / "x.gif")]) == 2
    assert "no config.yml" in capsys.readouterr().err
    run = tmp_path / "cartpole"
    run.mkdir()
    (run / "config.yml").write_text(
        (PPO / "config.yml").read_text().replace("vo_gym/VirtualObstacle-v0", "CartPole-v1")
    )
    (run / "policy.safetensors").write_bytes((PPO / "policy.safetensors").read_bytes())
    assert main(["play", "--run", str(run), "--out", str(tmp_path / "x.gif")]) == 2
    err = capsys.readouterr().err.strip()
    assert "CartPole-v1" in err and "play shows runs on" in err and len(err.splitlines()) == 1


@pytest.mark.extra("rl")
@pytest.mark.parametrize(
    "which, match",
    [
        ("best", "no policy file '{run}/eval/best_policy.safetensors'"),
        ("latest", "no checkpoint checkpoints/policy_<steps>_steps.safetensors in '{run}/checkpoints'"),
    ],
)
def test_run_without_the_policy_file_asked_for_names_what_it_looked_for(which, match, tmp_path, capsys):
    """The shipped runs keep their final policy only: --which best or latest is one line naming the file
    (or, for a checkpoint, the pattern and the folder) that is missing, not a made-up file name."""
    out = tmp_path / "x.gif"
    assert main(["play", "--run", str(PPO), "--which", which, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.endswith(match.format(run=PPO)) and "<none>" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.extra("rl")
def test_run_in_a_window(capsys, monkeypatch):
    monkeypatch.setattr(play, "why_no_display", lambda: None)  # SDL's dummy driver stands in for the window
    assert main(["play", "--run", str(PPO), "--max-steps", "2", "--size", "64", "--episodes", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2 and out[1].startswith("episode 2/2 (seed 1), random: lam")


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--episodes", "0"], "--episodes must be a whole number >= 1, got 0"),
        (["--every", "0"], "--every must be a whole number >= 1, got 0"),
    ],
)
def test_bad_counts(argv, match, capsys, tmp_path):
    assert main(["play", *argv, "--out", str(tmp_path / "x.gif")]) == 2
    assert match in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_guides_are_the_envs():
    from vo_gym.sim.guide import GUIDES

    assert play.GUIDES == GUIDES


@pytest.mark.extra("rl")
def test_the_readmes_animation_is_what_its_command_draws(tmp_path, capsys, repo_root):
    """docs/play.gif, which the README opens with, is the GIF of the command shown under it: the same
    frames (the arena below the text panel; at most 0.5 % of the pixels differ, room for another pygame's
    drawing), small enough to ship."""
    shipped = repo_root / "docs" / "play.gif"
    readme = (repo_root / "README.md").read_text(encoding="utf-8")
    run = "docs/results/models/VirtualObstacle-v0-random-ppo"
    command = f"vo-gym play --run {run} --seed 3 --size 320 --out play.gif"
    head = readme.split("## Quick start")[0]  # the animation opens the README
    assert "![" in head and "(docs/play.gif)" in head
    assert f"`{command}`" in " ".join(readme.split())
    assert shipped.stat().st_size < 500_000
    out = tmp_path / "play.gif"
    argv = command.split()[1:-1] + [str(out)]
    argv[argv.index("--run") + 1] = str(
        repo_root / "docs" / "results" / "models" / "VirtualObstacle-v0-random-ppo"
    )
    assert main(argv) == 0
    new, new_ms = _gif(out)
    old, old_ms = _gif(shipped)
    assert len(new) == len(old) == 52 and new_ms == old_ms
    from vo_gym.sim.rendering import Renderer

    top = Renderer(320, 320).panel
    for a, b in zip(new, old):
        differ = np.any(a[top:] != b[top:], axis=-1).mean()
        assert differ <= 0.005
