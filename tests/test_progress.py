"""Long work shows progress by default in a terminal and never elsewhere: one rule for every command
(vo_gym.app.commands.progress_from_args), --progress / --no-progress, and the bars of train and evaluate."""

from __future__ import annotations

import argparse
import io
import sys

import pytest

from vo_gym.app.cli import build_parser, main
from vo_gym.app.commands import progress_from_args


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal (and keeps what is written to it)."""

    def isatty(self) -> bool:
        return True


class _Pipe(io.StringIO):
    def isatty(self) -> bool:
        return False


@pytest.mark.parametrize(
    "flag, stderr, shown",
    [(None, _Terminal, True), (None, _Pipe, False), (True, _Pipe, True), (False, _Terminal, False)],
)
def test_progress_by_default_exactly_in_a_terminal(monkeypatch, flag, stderr, shown):
    monkeypatch.setattr(sys, "stderr", stderr())
    assert progress_from_args(argparse.Namespace(progress=flag)) is shown


#: each long command with its required arguments
COMMANDS = {
    "tune": "tune --diameter 0.3 --margin 0.1 --step 0.1",
    "table": "table --diameters 0.3 --steps 0.1 --margins 0.1 --out t",
    "benchmark-tuners": "benchmark-tuners",
    "train": "train",
    "evaluate": "evaluate --run r",
    "rl-experiment": "rl-experiment train",
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_long_command_takes_progress_and_no_progress_and_defaults_to_the_terminal(command):
    parser = build_parser()
    argv = COMMANDS[command].split()
    assert parser.parse_args(argv).progress is None  # decided by progress_from_args: the terminal
    assert parser.parse_args([*argv, "--progress"]).progress is True
    assert parser.parse_args([*argv, "--no-progress"]).progress is False


TINY_TRAIN = [
    *"train --env vo_gym/LambdaTuning-v0 --algo ppo --timesteps 128 --n-envs 1 --seed 3".split(),
    *["--set", "env_kwargs={scenario: paper-a3}", "--set", "hyperparams={n_steps: 64, batch_size: 32}"],
    *"--set eval_freq=64 --set n_eval_episodes=2 --set checkpoint_freq=0".split(),
]


@pytest.mark.extra("rl")
@pytest.mark.parametrize(
    "stderr, flag, shown",
    [
        (_Terminal, [], True),
        (_Terminal, ["--no-progress"], False),
        (_Pipe, [], False),
        (_Pipe, ["--progress"], True),
    ],
)
def test_train_shows_steps_rate_and_the_latest_evaluation_in_a_terminal(
    tmp_path, monkeypatch, capsys, stderr, flag, shown
):
    err = stderr()
    monkeypatch.setattr(sys, "stderr", err)
    assert main([*TINY_TRAIN, "--out", str(tmp_path / "run"), *flag]) == 0
    text = err.getvalue()
    if shown:
        last = text.replace("\r", "\n").strip().splitlines()[-1]
        assert last.startswith("train ppo: 100%") and "128/128" in last and "step/s" in last, text
        assert "eval reward=" in last and "success=" in last, last
    else:
        assert "train ppo" not in text
    capsys.readouterr()


@pytest.mark.extra("rl")
def test_evaluate_shows_its_configurations_in_a_terminal(tmp_path, monkeypatch, capsys):
    from vo_gym.agents.rl.config import load_config
    from vo_gym.agents.rl.training import train

    cfg = load_config("vo_gym/LambdaTuning-v0")
    cfg.update(total_timesteps=64, eval_freq=0, checkpoint_freq=0, seed=0)
    cfg["hyperparams"] = {**cfg["hyperparams"], "learning_starts": 200}
    train(cfg, tmp_path / "run")
    err = _Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    argv = [
        "evaluate",
        "--run",
        str(tmp_path / "run"),
        *"--configs 3 --static-configs 2 --resolution 0.05".split(),
    ]
    assert main([*argv, "--out", str(tmp_path / "ev")]) == 0
    assert "amortised:" in err.getvalue() and "/3 [" in err.getvalue()  # the bar, cleared when done
    err.seek(0)
    err.truncate()
    assert main([*argv, "--out", str(tmp_path / "ev2"), "--no-progress"]) == 0
    assert "amortised:" not in err.getvalue()
    capsys.readouterr()
