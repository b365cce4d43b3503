"""No file lost or overwritten: output stems taken literally, no command replaces a file it did not
write (unless --overwrite), a refused table run leaves nothing behind, no temporary file outlives an
interrupted save (vo_gym.core.io and every command that writes)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from _cli import error_line

import vo_gym.agents.tuning.table as table
from vo_gym.agents.tuning.journal import TABLE_SUFFIXES, table_files
from vo_gym.app.cli import main
from vo_gym.core.io import ExistingFileError, check_new_files, save_atomic, stem_files

ROBOT = "--diameter 0.3 --margin 0.113 --step 0.1".split()
GRID_TABLE = "table --diameters 0.3 --steps 0.1 --margins 0.113 --resolution 0.1 --no-plot --out".split()


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


# -- the helpers -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "out, stem",
    [
        ("lam_0.1", "lam_0.1"),
        ("lam_0.1.csv", "lam_0.1"),
        ("lam.CSV", "lam"),
        ("lam.meta.json", "lam"),
        ("lam.json", "lam"),
        ("run.v2.png", "run.v2"),
        ("run.v2.txt", "run.v2.txt"),
        ("a.b.c", "a.b.c"),
    ],
)
def test_an_output_stem_is_taken_literally_but_for_the_commands_own_suffix(tmp_path, out, stem):
    files = stem_files(tmp_path / out, TABLE_SUFFIXES)
    assert [p.name for p in files] == [stem + s for s in TABLE_SUFFIXES]
    assert table_files(tmp_path / out) == tuple(files)


@pytest.mark.parametrize("out", ["", ".csv", "sub/.png", "."])
def test_an_output_without_a_stem_is_refused(out):
    with pytest.raises(ValueError, match="has no stem"):
        stem_files(out, TABLE_SUFFIXES)


def test_check_new_files_names_the_first_existing_file_and_counts_the_others(tmp_path):
    a, b, c = (tmp_path / n for n in ("a.csv", "b.png", "c.json"))
    check_new_files([a, b, c])  # none there: nothing to say
    a.write_text("mine")
    b.write_text("mine")
    with pytest.raises(ExistingFileError) as err:
        check_new_files([a, b, c])
    assert str(err.value) == (
        f"{str(a)!r} exists (and 1 more of the files it writes) and this run did not write it: choose "
        "another output name, or pass --overwrite to replace it"
    )
    assert isinstance(err.value, ValueError)  # the command line prints it as one line
    check_new_files([a, b, c], overwrite=True)
    with pytest.raises(ValueError, match="is a directory"):
        check_new_files([tmp_path], overwrite=True)
    check_new_files([tmp_path], overwrite=True, folders=True)


def test_save_atomic_replaces_the_file_only_when_the_save_completes(tmp_path):
    target = tmp_path / "model.zip"
    target.write_bytes(b"the old model")

    def half_then_interrupted(path: str) -> None:
        Path(path).write_bytes(b"x" * 100_000)
        raise KeyboardInterrupt  # what the command line's SIGTERM handler raises in the same place

    with pytest.raises(KeyboardInterrupt):
        save_atomic(target, half_then_interrupted, suffix=".zip")
    assert _files(tmp_path) == {"model.zip": b"the old model"}  # no temporary file, the old one kept
    seen = []

    def save(path: str) -> None:
        seen.append(path)
        Path(path).write_bytes(b"the new model")

    save_atomic(target, save, suffix=".zip")
    assert _files(tmp_path) == {"model.zip": b"the new model"}
    assert Path(seen[0]).name.startswith(".model.zip.") and seen[0].endswith(".tmp.zip")


# -- the table ---------------------------------------------------------------------------------------


@pytest.mark.extra("plot")
def test_a_table_stem_with_a_dot_is_its_own_and_a_second_one_is_not_refused(capsys, tmp_path):
    assert main([*GRID_TABLE, str(tmp_path / "lam_0.1")]) == 0
    assert sorted(_files(tmp_path)) == ["lam_0.1.csv", "lam_0.1.json", "lam_0.1.meta.json"]
    # a second table with other settings under another dotted stem: its own files, nothing replaced
    first = _files(tmp_path)
    assert main([*GRID_TABLE, str(tmp_path / "lam_0.2"), "--margins", "0.2"]) == 0
    assert sorted(_files(tmp_path)) == sorted([*first, "lam_0.2.csv", "lam_0.2.json", "lam_0.2.meta.json"])
    assert {k: v for k, v in _files(tmp_path).items() if k in first} == first
    capsys.readouterr()


@pytest.mark.parametrize("name, plot", [("t.json", False), ("t.csv", False), ("t.png", True)])
def test_a_table_refuses_a_file_of_its_names_that_it_did_not_write(capsys, tmp_path, name, plot):
    if plot:
        pytest.importorskip("matplotlib")
    mine = tmp_path / name
    mine.write_text("a file of the user's\n")
    argv = [a for a in [*GRID_TABLE, str(tmp_path / "t")] if not (plot and a == "--no-plot")]
    error_line(capsys, argv, repr(str(mine)))
    assert _files(tmp_path) == {name: b"a file of the user's\n"}  # untouched, and nothing else written
    assert main([*argv, "--overwrite"]) == 0
    assert (tmp_path / "t.meta.json").exists() and (tmp_path / "t.csv").read_text().startswith("diameter,")
    assert (tmp_path / name).read_bytes() != b"a file of the user's\n"
    capsys.readouterr()


def test_a_table_without_its_heatmap_leaves_a_png_of_that_name_alone(capsys, tmp_path):
    (tmp_path / "t.png").write_text("a figure of the user's")
    assert main([*GRID_TABLE, str(tmp_path / "t")]) == 0
    assert (tmp_path / "t.png").read_text() == "a figure of the user's"
    capsys.readouterr()


def test_a_finished_table_run_again_resumes_its_own_files(capsys, tmp_path):
    assert main([*GRID_TABLE, str(tmp_path / "t")]) == 0
    assert main([*GRID_TABLE, str(tmp_path / "t")]) == 0  # its own files (t.meta.json says so)
    assert "0 computed now, 1 from an earlier run" in capsys.readouterr().out
    line = error_line(capsys, [*GRID_TABLE, str(tmp_path / "t"), "--margins", "0.2"], "other settings")
    assert "--overwrite" in line
    assert main([*GRID_TABLE, str(tmp_path / "t"), "--margins", "0.2", "--overwrite"]) == 0
    assert json.loads((tmp_path / "t.meta.json").read_text())["margins"] == [0.2]
    capsys.readouterr()


def test_a_refused_ray_table_leaves_nothing_behind(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # Ray not installed: ``import ray`` fails
    error_line(capsys, [*GRID_TABLE, str(tmp_path / "t"), "--ray", "local"], "--ray needs Ray")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("error", [RuntimeError("a row failed"), KeyboardInterrupt()])
def test_a_table_run_that_ends_before_its_first_row_leaves_nothing_behind(tmp_path, monkeypatch, error):
    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(table, "tune_rows", fail)
    spec_args = [*GRID_TABLE, str(tmp_path / "t")]
    with pytest.raises(type(error)):
        table.make_table(_grid_spec(), tmp_path / "t", workers=1, log=lambda m: None)
    assert list(tmp_path.iterdir()) == []
    # and the next run, with other settings, is not blocked by anything
    monkeypatch.undo()
    assert main([*spec_args, "--margins", "0.2"]) == 0


def test_an_interrupt_inside_the_first_rows_write_keeps_the_row(tmp_path, monkeypatch):
    """Ctrl-C landing in the ``fsync`` after the first row's ``write``: the row is in the file, so the
    file is the table's now and stays (its resume finds the row)."""
    from vo_gym.agents.tuning.journal import Journal, read_rows

    real = Journal._write

    def write_then_interrupted(self, text):
        real(self, text)
        raise KeyboardInterrupt

    monkeypatch.setattr(Journal, "_write", write_then_interrupted)
    with pytest.raises(KeyboardInterrupt):
        table.make_table(_grid_spec(), tmp_path / "t", workers=1, log=lambda m: None)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv", "t.meta.json"]
    monkeypatch.undo()
    assert len(read_rows(tmp_path / "t.csv")) == 1
    res = table.make_table(_grid_spec(), tmp_path / "t", workers=1, log=lambda m: None, plot=False)
    assert res["resumed"] == 1 and res["computed"] == 0


def test_a_table_killed_before_its_first_row_does_not_block_other_settings(capsys, tmp_path):
    """What a SIGKILL before the first row left (an empty CSV and the settings) is replaced."""
    (tmp_path / "t.csv").write_text("")
    (tmp_path / "t.meta.json").write_text(json.dumps({"margins": [0.5]}))
    assert main([*GRID_TABLE, str(tmp_path / "t")]) == 0
    assert json.loads((tmp_path / "t.meta.json").read_text())["margins"] == [0.113]
    capsys.readouterr()


def _grid_spec():
    from vo_gym.agents.tuning.objective import Objective
    from vo_gym.core.paper import DEFAULT_ROBOT

    return table.TableSpec(
        diameters=(0.3,),
        steps=(0.1,),
        margins=(0.113,),
        method="grid",
        objective=Objective(("paper-a3",), DEFAULT_ROBOT),
        tuner_options=(("resolution", 0.1),),
    )


# -- the other commands -------------------------------------------------------------------------------


@pytest.mark.extra("plot")
@pytest.mark.parametrize("option, name", [("--plot", "a6.png"), ("--history", "history.csv")])
def test_tune_refuses_to_replace_a_file_before_it_tunes(capsys, tmp_path, option, name):
    mine = tmp_path / name
    mine.write_text("the user's\n")
    argv = ["tune", *ROBOT, "--resolution", "0.1", option, str(mine)]
    error_line(capsys, argv, f"{str(mine)!r} exists")
    assert capsys.readouterr().out == "" and mine.read_text() == "the user's\n"
    assert main([*argv, "--overwrite"]) == 0 and mine.read_bytes() != b"the user's\n"
    capsys.readouterr()


def test_tune_refuses_one_file_for_both_outputs(capsys, tmp_path):
    f = str(tmp_path / "x.csv")
    error_line(capsys, ["tune", *ROBOT, "--plot", f, "--history", f], "name the same file")


def test_benchmark_tuners_refuses_an_existing_result_before_it_runs(capsys, tmp_path):
    (tmp_path / "table.md").write_text("notes of the user's\n")
    argv = ["benchmark-tuners", "--out", str(tmp_path), "--tuners", "grid", "--random", "0", "--seeds", "1"]
    error_line(capsys, [*argv, "--workers", "1"], "table.md' exists")
    assert _files(tmp_path) == {"table.md": b"notes of the user's\n"}


def test_reproduce_refuses_an_existing_result_before_it_computes(capsys, tmp_path):
    (tmp_path / "table.csv").write_text("the user's\n")
    error_line(capsys, ["reproduce", "--out", str(tmp_path), "--no-figures"], "table.csv' exists")
    assert _files(tmp_path) == {"table.csv": b"the user's\n"}
    assert main(["reproduce", "--out", str(tmp_path), "--no-figures", "--overwrite", "--quiet"]) == 0
    assert (tmp_path / "table.csv").read_text().startswith("robot")
    capsys.readouterr()


@pytest.mark.extra("rl")
def test_evaluate_refuses_an_existing_report_before_it_evaluates(tmp_path):
    from vo_gym.agents.rl.evaluate import AdaptiveOptions, ReportTarget, evaluate_adaptive

    (tmp_path / "evaluation-paper-a3.json").write_text("{}")
    cfg = {"env_id": "vo_gym/VirtualObstacle-v0", "env_kwargs": {}, "seed": 0, "n_envs": 1}
    cfg.update(eval_seed=10_000, algo="ppo", wrappers=[])
    with pytest.raises(ExistingFileError, match="evaluation-paper-a3.json' exists"):
        evaluate_adaptive(None, cfg, ReportTarget("r", tmp_path), AdaptiveOptions(episodes=2))


@pytest.mark.extra("rl")
def test_rl_experiment_summary_refuses_to_replace_a_file(capsys, tmp_path):
    out = tmp_path / "summary.json"
    out.write_text("the user's\n")
    argv = [
        "rl-experiment",
        "summary",
        "--root",
        str(tmp_path / "exp"),
        "--out",
        str(out),
        "--episodes-dir",
        "",
    ]
    error_line(capsys, argv, "summary.json' exists")
    assert out.read_text() == "the user's\n"
    assert main([*argv, "--overwrite"]) == 0
    assert json.loads(out.read_text())["settings"]["train_seeds"] == [0, 1000, 2000]
    capsys.readouterr()


@pytest.mark.extra("rl")
def test_train_refuses_a_directory_that_is_not_one_of_its_runs(tmp_path):
    from vo_gym.agents.rl.training import claim_run_dir, is_run_dir

    (tmp_path / "config.yml").write_text("my: own\n")
    with pytest.raises(ExistingFileError, match="config.yml' exists"):
        claim_run_dir(tmp_path)
    claim_run_dir(tmp_path, overwrite=True)
    (tmp_path / "versions.json").write_text(json.dumps({"vo_gym": "0", "stable_baselines3": "2"}))
    assert is_run_dir(tmp_path)
    stale = tmp_path / "checkpoints" / ".model_replay_buffer_10_steps.pkl.k2j4.tmp.pkl"
    stale.parent.mkdir()
    stale.write_bytes(b"half a buffer")
    claim_run_dir(tmp_path)  # a run of train's: its own, and a killed save's temporary goes
    assert not stale.exists()
    claim_run_dir(tmp_path / "new")  # a new directory is fine
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("unrelated files of other names are fine")
    claim_run_dir(other)


class _Model:
    """What ``_save_checkpoint`` asks of an SB3 model, with a replay buffer whose save is interrupted."""

    num_timesteps = 10

    def save_replay_buffer(self, path: str) -> None:
        Path(path).write_bytes(b"\0" * 1_000_000)
        raise KeyboardInterrupt  # SIGTERM arrives part way through the write

    def get_vec_normalize_env(self):
        return None


@pytest.mark.extra("rl")
def test_an_interrupted_checkpoint_leaves_no_temporary_file(tmp_path):
    from vo_gym.agents.rl.training import _save_checkpoint

    with pytest.raises(KeyboardInterrupt):
        _save_checkpoint(_Model(), tmp_path, "sac")
    assert [p.name for p in (tmp_path / "checkpoints").iterdir()] == []
