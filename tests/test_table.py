"""The lam table: rows, files, resume after a kill, the lock, workers that die with their parent,
local processes vs Ray, corrupt journals."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from _processes import assert_all_end, end_all, wait_for

import vo_gym.agents.tuning.table as table
from vo_gym.agents.tuning.base import get_tuner
from vo_gym.agents.tuning.journal import read_rows
from vo_gym.agents.tuning.objective import Objective, Param, make_robot
from vo_gym.agents.tuning.table import TableSpec, batched_grid, make_table, parse_values, tune_row, tune_rows
from vo_gym.core.algorithm2 import algorithm2
from vo_gym.core.paper import DEFAULT_ROBOT


def _spec(method: str = "grid", budget: int | None = None, **kw) -> TableSpec:
    return TableSpec(
        diameters=kw.pop("diameters", (0.3, 0.4)),
        steps=kw.pop("steps", (0.1, 0.2)),
        margins=kw.pop("margins", (0.113, 0.2)),
        method=method,
        objective=kw.pop("objective", None) or Objective(("paper-a3",), DEFAULT_ROBOT),
        budget=budget,
        **kw,
    )


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


@pytest.mark.extra("plot")
def test_table_rows_files_and_values(paper_robot, tmp_path):
    res = make_table(_spec(), tmp_path / "lam", workers=1, log=lambda m: None)
    rows = res["rows"]
    assert len(rows) == 8 and res["computed"] == 8 and res["resumed"] == 0
    for suffix in (".csv", ".json", ".png", ".meta.json"):
        assert (tmp_path / "lam").with_name("lam" + suffix).exists()
    # each row is the grid tuner's answer for its robot
    r = next(r for r in rows if (r["diameter"], r["step"], r["margin"]) == (0.3, 0.1, 0.113))
    g = algorithm2(paper_robot)
    assert r["lambda"] == g.lam and r["fitness"] == g.fitness and r["reached"] and r["step_le_radius"]
    over = [r for r in rows if r["step"] > r["radius"]]
    assert over and all(
        not r["step_le_radius"] for r in over
    )  # (0.3, 0.2, *): step > radius, kept and flagged
    data = json.loads((tmp_path / "lam.json").read_text())
    assert _strip(data["rows"]) == _strip(read_rows(tmp_path / "lam.csv"))
    assert data["settings"]["method"] == "grid"


@pytest.mark.extra("plot")
def test_step_over_radius_can_be_skipped(tmp_path):
    res = make_table(_spec(skip_step_over_radius=True), tmp_path / "t", workers=1, log=lambda m: None)
    assert len(res["rows"]) == 6 and all(r["step_le_radius"] for r in res["rows"])


@pytest.mark.extra("plot")
def test_rerun_computes_nothing_and_changed_settings_are_refused(tmp_path):
    make_table(_spec(), tmp_path / "t", workers=1, log=lambda m: None)
    again = make_table(_spec(), tmp_path / "t", workers=1, log=lambda m: None)
    assert again["computed"] == 0 and again["resumed"] == 8
    with pytest.raises(ValueError, match="other settings .*margins"):
        make_table(_spec(margins=(0.1,)), tmp_path / "t", workers=1, log=lambda m: None)
    with pytest.raises(ValueError, match="unknown method"):
        make_table(_spec(method="sgd"), tmp_path / "u", workers=1, log=lambda m: None)
    assert not (tmp_path / "u.csv").exists()


@pytest.mark.extra("plot")
def test_torn_last_line_is_cut_and_recomputed(tmp_path):
    spec = _spec()
    full = make_table(spec, tmp_path / "t", workers=1, log=lambda m: None)["rows"]
    csv = tmp_path / "t.csv"
    lines = csv.read_text().splitlines(keepends=True)
    csv.write_text("".join(lines[:4]) + lines[4][:20])  # 3 complete rows and half of a fourth
    res = make_table(spec, tmp_path / "t", workers=1, log=lambda m: None)
    assert res["resumed"] == 3 and res["computed"] == 5
    assert _strip(res["rows"]) == _strip(full)


@pytest.mark.extra("tune", "plot")
@pytest.mark.integration
def test_killed_table_run_resumes_without_duplicates(paper_robot, tmp_path, hang_timeout):
    out = tmp_path / "killed"
    args = [
        sys.executable,
        *"-m vo_gym.app.cli table --diameters 0.3,0.4,0.5,0.6 --steps 0.1,0.15 --margins 0.1,0.2,0.3".split(),
        *"--method tpe --budget 25 --workers 1 --no-progress --out".split(),
        str(out),
    ]
    proc = subprocess.Popen(
        args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    csv = out.with_suffix(".csv")

    def three_rows() -> bool:
        if proc.poll() is not None:
            pytest.fail("the table run ended before it could be killed")
        return csv.exists() and len(csv.read_text().splitlines()) >= 4  # header + 3 rows

    try:
        assert wait_for(three_rows, hang_timeout, poll=0.01)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=hang_timeout)
    before = read_rows(csv)
    assert 3 <= len(before) < 24
    res = make_table(
        TableSpec(
            diameters=(0.3, 0.4, 0.5, 0.6),
            steps=(0.1, 0.15),
            margins=(0.1, 0.2, 0.3),
            method="tpe",
            objective=Objective(("paper-a3",), paper_robot),
            budget=25,
            seed=0,
        ),
        out,
        workers=1,
        log=lambda m: None,
    )
    rows = res["rows"]
    keys = [(r["diameter"], r["step"], r["margin"]) for r in rows]
    assert len(rows) == 24 and len(set(keys)) == 24
    assert res["resumed"] == len(before) and res["computed"] == 24 - len(before)
    # the rows written before the kill were kept as they were (their timings too): none recomputed
    for r in before:
        assert r in rows
    # and a killed row equals a fresh computation of it
    r = rows[-1]
    fresh = get_tuner("tpe", seed=0).tune(
        Objective(("paper-a3",), make_robot(r["diameter"], r["step"], r["margin"], warn=False)), 25
    )
    assert fresh.lam == r["lambda"]


@pytest.mark.extra("tune", "plot")
@pytest.mark.integration
def test_parallel_processes_and_ray_give_the_same_table(tmp_path):
    spec = _spec(method="ga", budget=40, diameters=(0.3, 0.4), steps=(0.1,), margins=(0.113, 0.2))
    serial = make_table(spec, tmp_path / "serial", workers=1, log=lambda m: None)["rows"]
    procs = make_table(spec, tmp_path / "procs", workers=2, log=lambda m: None, plot=False)["rows"]
    assert _strip(procs) == _strip(serial)
    pytest.importorskip("ray")
    ray_rows = make_table(spec, tmp_path / "ray", workers=2, ray="local", log=lambda m: None, plot=False)[
        "rows"
    ]
    assert _strip(ray_rows) == _strip(serial)


def test_parse_values():
    assert parse_values("0.3,0.4", "diameters") == [0.3, 0.4]
    assert parse_values("0.2:0.5:0.1", "diameters") == [0.2, 0.3, 0.4, 0.5]
    assert parse_values("0,0.1,0.1", "margins") == [0.0, 0.1]
    for text, msg in [
        ("", "at least one value"),
        ("0.3,,0.4", "empty item"),
        ("0.5:0.2:0.1", "is empty"),
        ("0.1:0.5:0", "STEP"),
        ("abc", "expects numbers"),
        ("-0.3", "must be > 0"),
    ]:
        with pytest.raises(ValueError, match=msg):
            parse_values(text, "diameters")
    with pytest.raises(ValueError, match="margins must be >= 0"):
        parse_values("-0.1", "margins")
    # bounded work: a range is counted before it is expanded; duplicates go in one pass
    with pytest.raises(ValueError, match="has 2e\\+08 values, more than the cap of 10000 per axis"):
        parse_values("0.1:0.3:1e-9", "diameters")
    assert len(parse_values("0.1:1.0999:0.0001", "diameters")) == 10000
    assert parse_values(",".join(["0.3"] * 5000 + ["0.4"] * 5000), "diameters") == [0.3, 0.4]
    with pytest.raises(ValueError, match="combinations .* more than the cap of 1000000"):
        _spec(
            diameters=tuple(range(1, 201)), steps=tuple(range(1, 101)), margins=tuple(range(1, 101))
        ).combos()


def test_concurrent_writer_is_refused(tmp_path):
    import fcntl

    out = tmp_path / "locked"
    make_table(_spec(), out, workers=1, log=lambda m: None, plot=False)
    fd = os.open(out.with_suffix(".csv"), os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        with pytest.raises(ValueError, match="being written by another"):
            make_table(_spec(), out, workers=1, log=lambda m: None)
    finally:
        os.close(fd)
    assert Path(out.with_suffix(".csv")).exists()


def test_the_lock_is_taken_before_the_settings_are_checked_or_written(tmp_path):
    import fcntl

    out = tmp_path / "race"
    csv = out.with_suffix(".csv")
    csv.touch()
    fd = os.open(csv, os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # another run holds the journal, before its first row
        with pytest.raises(ValueError, match="being written by another"):
            make_table(_spec(margins=(0.3,)), out, workers=1, log=lambda m: None)
        assert not (tmp_path / "race.meta.json").exists()  # the loser wrote no settings
    finally:
        os.close(fd)
    make_table(_spec(), out, workers=1, log=lambda m: None, plot=False)
    with pytest.raises(ValueError, match="other settings"):
        make_table(_spec(margins=(0.3,)), out, workers=1, log=lambda m: None)


def test_rows_of_another_method_in_the_journal_are_refused(tmp_path):
    out = tmp_path / "mixed"
    make_table(_spec(), out, workers=1, log=lambda m: None, plot=False)
    csv = out.with_suffix(".csv")
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join([lines[0], lines[1].replace(",grid,", ",ga,")]) + "\n")
    with pytest.raises(ValueError, match="computed with method 'ga'"):
        make_table(_spec(), out, workers=1, log=lambda m: None)


def test_read_rows_names_the_file_and_line_of_a_corrupt_cell(tmp_path):
    out = tmp_path / "c"
    make_table(_spec(), out, workers=1, log=lambda m: None, plot=False)
    csv = out.with_suffix(".csv")
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join([lines[0], lines[1].replace("true", "maybe", 1)]) + "\n")
    with pytest.raises(ValueError, match=r"c\.csv', line 2: column '\w+' must be true or false, got 'maybe'"):
        read_rows(csv)


def _children(pid: int) -> list[int]:
    """Live processes whose parent is ``pid`` and that run a multiprocessing worker."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            cmd = (d / "cmdline").read_bytes()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if int(fields[1]) == pid and fields[0] != "Z" and b"spawn_main" in cmd:
            out.append(int(d.name))
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT])
@pytest.mark.extra("tune")
@pytest.mark.integration
def test_workers_exit_when_their_parent_dies(tmp_path, sig, hang_timeout):
    # a row takes hours (--budget 1000000): a worker that ends did not end because its row was done
    args = [
        sys.executable,
        *"-m vo_gym.app.cli table --diameters 0.3:0.8:0.01 --steps 0.1 --margins 0.1".split(),
        *"--method tpe --budget 1000000 --workers 2 --no-progress --no-plot --out".split(),
        str(tmp_path / "orphans"),
    ]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: list[int] = []

    def two_workers() -> bool:
        nonlocal workers
        assert proc.poll() is None, "the table run ended before it could be killed"
        workers = _children(proc.pid)
        return len(workers) >= 2

    try:
        wait_for(two_workers, hang_timeout, poll=0.05)
        assert len(workers) == 2
        os.kill(proc.pid, sig)
        proc.wait(timeout=hang_timeout)
        # the workers end when the parent does (its SIGTERM handler ends them; on its SIGKILL the kernel's
        # death signal or their watchdog): each of them is hours from the end of its row
        assert_all_end(workers, hang_timeout)
    finally:
        end_all(proc, workers)


# -- grid tables in batches (tune_rows) ------------------------------------------------------------


def _cells(path: Path) -> list[list[str]]:
    """The CSV's cells as written, the ``seconds`` column left out."""
    import csv as csv_mod

    lines = list(csv_mod.reader(path.read_text(encoding="utf-8").splitlines()))
    k = lines[0].index("seconds")
    return [line[:k] + line[k + 1 :] for line in lines]


_AXES = {"diameters": (0.3, 0.4, 0.7), "steps": (0.1, 0.2, 0.35), "margins": (0.113, 0.245, 0.4)}


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"budget": 21},
        {"tuner_options": (("resolution", 0.05),)},
        {"objective": Objective(("paper-a3",), DEFAULT_ROBOT, collisions="allow", penalty=50.0)},
        {"objective": Objective(("paper-a2",), DEFAULT_ROBOT)},
    ],
    ids=["default", "budget", "resolution", "collision-blind", "paper-a2"],
)
def test_a_batched_grid_table_equals_the_per_row_table_cell_for_cell(tmp_path, monkeypatch, changes):
    spec = _spec(**{**_AXES, **changes})
    assert table.batched_grid(spec)
    calls = []
    real = table.tune_rows
    monkeypatch.setattr(table, "_rows_per_batch", lambda g: 4)  # several batches, the last one short
    monkeypatch.setattr(table, "tune_rows", lambda tasks: calls.append(len(tasks)) or real(tasks))
    batched = make_table(spec, tmp_path / "b", workers=1, plot=False, log=lambda m: None)
    assert calls == [4] * 6 + [3]
    per_row = make_table(spec, tmp_path / "p", workers=1, plot=False, log=lambda m: None, batch=False)
    assert len(calls) == 7  # the per-row table did not batch
    assert _strip(batched["rows"]) == _strip(per_row["rows"])
    assert _cells(tmp_path / "b.csv") == _cells(tmp_path / "p.csv")
    b_json, p_json = (json.loads((tmp_path / n).read_text()) for n in ("b.json", "p.json"))
    assert _strip(b_json["rows"]) == _strip(p_json["rows"]) and b_json["settings"] == p_json["settings"]
    assert all(r["evaluations"] == batched["rows"][0]["evaluations"] for r in batched["rows"])


def test_the_batched_rows_include_failures_as_the_per_row_tuner_scores_them():
    spec = _spec(
        diameters=(0.4, 1.0, 1.2), steps=(0.1, 0.4), margins=(0.0, 0.4)
    )  # large robots that never arrive
    tasks = [
        {
            "combo": c,
            "objective": spec.objective,
            "method": "grid",
            "budget": None,
            "seed": 0,
            "tuner_options": (),
        }
        for c in spec.combos()
    ]
    rows = tune_rows(tasks)
    assert _strip(rows) == _strip([tune_row(t) for t in tasks])
    failed = [r for r in rows if r["success_rate"] == 0.0]
    assert failed and all(r["fitness"] >= 1000.0 for r in failed)  # the penalised score of a failure
    assert any(r["success_rate"] == 1.0 for r in rows)


def test_only_one_scenario_grid_tables_over_lam_alone_are_batched(paper_robot):
    assert batched_grid(_spec())
    assert not batched_grid(_spec(method="ga", budget=10))
    assert not batched_grid(_spec(budget=1))
    robot = paper_robot
    assert not batched_grid(_spec(objective=Objective(("paper-a3", "paper-a2"), robot)))
    assert not batched_grid(_spec(objective=Objective(("paper-a3",), robot, params="lam,eta")))
    assert not batched_grid(
        _spec(objective=Objective(("paper-a3",), robot, params=(Param("lam", 0.2, 0.8),)))
    )


def test_an_interrupted_batched_table_resumes_without_recomputing_its_batches(tmp_path, monkeypatch):
    spec = _spec(**_AXES)
    real = table.tune_rows
    done = []

    def interrupted(tasks):
        if len(done) == 2:
            raise KeyboardInterrupt
        done.append([t["combo"] for t in tasks])
        return real(tasks)

    monkeypatch.setattr(table, "_rows_per_batch", lambda g: 5)
    monkeypatch.setattr(table, "tune_rows", interrupted)
    with pytest.raises(KeyboardInterrupt):
        make_table(spec, tmp_path / "t", workers=1, plot=False, log=lambda m: None)
    before = read_rows(tmp_path / "t.csv")
    assert len(before) == 10  # two whole batches journalled
    monkeypatch.setattr(
        table, "tune_rows", lambda tasks: done.append([t["combo"] for t in tasks]) or real(tasks)
    )
    res = make_table(spec, tmp_path / "t", workers=1, plot=False, log=lambda m: None)
    assert res["resumed"] == 10 and res["computed"] == 17
    redone = {c for batch in done[2:] for c in batch}
    assert len(redone) == 17 and not redone & {c for batch in done[:2] for c in batch}
    for r in before:
        assert r in res["rows"]  # kept as written, timings too
    fresh = make_table(spec, tmp_path / "fresh", workers=1, plot=False, log=lambda m: None, batch=False)
    assert _strip(res["rows"]) == _strip(fresh["rows"])


@pytest.mark.integration
def test_batches_in_worker_processes_give_the_same_table(tmp_path, monkeypatch):
    spec = _spec(**_AXES)
    serial = make_table(spec, tmp_path / "serial", workers=1, plot=False, log=lambda m: None)["rows"]
    monkeypatch.setattr(table, "PARALLEL_MIN_PATHS", 0)  # small as it is, the table goes to the workers
    monkeypatch.setattr(table, "_rows_per_batch", lambda g: 5)
    real, sent = table.run_tasks, []
    monkeypatch.setattr(
        table,
        "run_tasks",
        lambda fn, tasks, workers, *a: sent.append((len(tasks), workers)) or real(fn, tasks, workers, *a),
    )
    procs = make_table(spec, tmp_path / "procs", workers=2, plot=False, log=lambda m: None)["rows"]
    assert sent == [(6, 2)]  # six batches (of 5, 5, 5, 5, 5 and 2 rows) went to the two workers
    assert _strip(procs) == _strip(serial)


@pytest.mark.slow
def test_batches_as_ray_tasks_give_the_same_table(tmp_path, monkeypatch):
    pytest.importorskip("ray")
    spec = _spec(**_AXES)
    serial = make_table(spec, tmp_path / "serial", workers=1, plot=False, log=lambda m: None)["rows"]
    monkeypatch.setattr(table, "_rows_per_batch", lambda g: 5)
    ray_rows = make_table(spec, tmp_path / "ray", workers=2, ray="local", plot=False, log=lambda m: None)[
        "rows"
    ]
    assert _strip(ray_rows) == _strip(serial)


# -- interrupts and unreachable clusters ---------------------------------------------------------------

_TPE_AXES = {"diameters": (0.3, 0.4, 0.5), "steps": (0.1, 0.15), "margins": (0.1, 0.2)}


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "Ctrl-C"])
@pytest.mark.extra("tune")
@pytest.mark.integration
def test_an_interrupted_parallel_table_keeps_its_rows_and_resumes_to_the_uninterrupted_table(
    tmp_path, sig, hang_timeout
):
    out = tmp_path / "interrupted"
    args = [
        sys.executable,
        *"-m vo_gym.app.cli table --diameters 0.3,0.4,0.5 --steps 0.1,0.15 --margins 0.1,0.2".split(),
        *"--method tpe --budget 30 --workers 2 --no-progress --no-plot --out".split(),
        str(out),
    ]
    # its own process group: Ctrl-C reaches the parent and its workers, as a terminal's would
    proc = subprocess.Popen(
        args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    csv = out.with_suffix(".csv")
    try:
        assert wait_for(lambda: csv.exists() and len(csv.read_text().splitlines()) >= 2, hang_timeout)
        os.killpg(proc.pid, sig) if sig == signal.SIGINT else proc.send_signal(sig)
        _, err = proc.communicate(timeout=hang_timeout)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == (143 if sig == signal.SIGTERM else 130)
    assert err.strip().splitlines()[-1] == ("vo-gym table: terminated" if sig == signal.SIGTERM else
                                            "vo-gym table: interrupted")  # fmt: skip
    kept = read_rows(csv)
    assert 1 <= len(kept) < 12 and not out.with_suffix(".json").exists()
    spec = _spec(method="tpe", budget=30, **_TPE_AXES)
    resumed = make_table(spec, out, workers=1, log=lambda m: None, plot=False)
    assert resumed["resumed"] == len(kept) and resumed["computed"] == 12 - len(kept)
    whole = make_table(spec, tmp_path / "whole", workers=1, log=lambda m: None, plot=False)
    # every cell equal (the seconds column aside: a timing), in the same order
    assert _strip(resumed["rows"]) == _strip(whole["rows"])
    assert _cells(csv) == _cells(tmp_path / "whole.csv")


#: Seconds the command may take to refuse a Ray address where nothing answers: it refuses at once (the
#: TCP connection is refused), and 300 s hold at a load of 15; Ray's own client retries for about 12
#: minutes (20 attempts of about 35 s), which this bound tells apart.
RAY_REFUSAL_BOUND = 300.0


@pytest.mark.extra("ray")
def test_a_ray_address_where_nothing_answers_is_a_one_line_error_not_a_hang(tmp_path, capsys):
    """Port 1 of this machine refuses connections: Ray's own client would retry for about 12 minutes."""
    import threading

    from vo_gym.app.cli import main

    outcome: list[int] = []
    argv = "table --diameters 0.3 --steps 0.1 --margins 0.1 --method tpe --budget 5 --ray 127.0.0.1:1".split()
    argv += ["--no-plot", "--out", str(tmp_path / "t")]
    worker = threading.Thread(target=lambda: outcome.append(main(argv)), daemon=True)
    worker.start()
    worker.join(timeout=RAY_REFUSAL_BOUND)
    assert outcome == [2], "the command did not end"
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [err[0]] and err[0].startswith("vo-gym table: error: cannot connect to the Ray cluster at "
                                                 "'127.0.0.1:1': Connection refused")  # fmt: skip
    assert list(tmp_path.iterdir()) == []  # refused before anything was written


@pytest.mark.parametrize(
    "address, hostport",
    [("10.0.0.5:6379", ("10.0.0.5", 6379)), ("ray://head:10001", ("head", 10001)), ("auto", None),
     ("[::1]:6379", ("::1", 6379)), ("head", None)],
)  # fmt: skip
def test_ray_addresses_are_probed_at_their_host_and_port(address, hostport):
    assert table._split_address(address) == hostport


def test_a_ray_address_with_a_port_out_of_range_is_refused():
    with pytest.raises(ValueError, match="the port must be in 1..65535, got 70000"):
        table._split_address("head:70000")


@pytest.mark.slow
@pytest.mark.integration
@pytest.mark.extra("ray")
def test_a_ray_address_that_accepts_but_is_no_cluster_is_an_error_after_one_attempt(tmp_path, hang_timeout):
    """Something listens but never speaks Ray: Ray's single attempt (not its 20) ends in an error."""
    script = (
        "import socket, sys\n"
        "from vo_gym.agents.tuning.table import _run_ray\n"
        "srv = socket.socket(); srv.bind(('127.0.0.1', 0)); srv.listen(8)\n"
        "try:\n"
        "    _run_ray([], print, f'127.0.0.1:{srv.getsockname()[1]}', 1)\n"
        "except ValueError as exc:\n"
        "    print('refused:', exc)\n"
    )
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=hang_timeout)
    assert res.stdout.startswith("refused: cannot connect to the Ray cluster at '127.0.0.1:"), res.stderr[
        -2000:
    ]
