"""vo_gym.sim.jit: the kernels compile with numba's cache where it can have one and without it, with one
warning, where it cannot (the package on a read-only location, no writable cache directory)."""

import os
import shutil
import subprocess
import sys
import textwrap
import warnings

import pytest

from vo_gym.sim import jit

_CHILD = textwrap.dedent(
    """
    import sys, warnings
    warnings.simplefilter("always")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        import gymnasium as gym
        import vo_gym
        from vo_gym.sim import jit
        env = gym.make(
            "vo_gym/VirtualObstacle-v0", scenario="paper-a3", lam=0.48, sensing="exact", lidar_beams=0
        )
        env.reset(seed=0)
        _, _, _, _, info = env.step(None)
    assert vo_gym.__file__.startswith(sys.argv[1]), vo_gym.__file__
    mine = [w for w in caught if issubclass(w.category, jit.UncachedCompileWarning)]
    print(len(mine), jit.caching(), info["steps"], str(mine[0].message) if mine else "")
    """
)


def _unwritable_install(tmp_path, repo_root):
    """A copy of the package where numba can find no cache directory, even for root (whom permissions do
    not stop): a file named __pycache__ in every package folder, and HOME below a regular file."""
    root = tmp_path / "site"
    shutil.copytree(
        repo_root / "vo_gym", root / "vo_gym", ignore=shutil.ignore_patterns("__pycache__", "*.pyc")
    )
    for folder, _, files in os.walk(root / "vo_gym"):
        if "__init__.py" in files:
            (__import__("pathlib").Path(folder) / "__pycache__").write_text("not a directory")
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(PYTHONPATH=str(root), HOME=str(blocker / "home"), PYTHONDONTWRITEBYTECODE="1")
    return root, env


def _run_child(root, env, cwd) -> subprocess.CompletedProcess:
    """:data:`_CHILD` run on the install ``root`` with the environment ``env``."""
    return subprocess.run(
        [sys.executable, "-c", _CHILD, str(root)],
        env=env,
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.mark.integration
def test_a_read_only_install_compiles_without_a_cache_and_warns_once(tmp_path, repo_root):
    root, env = _unwritable_install(tmp_path, repo_root)
    out = _run_child(root, env, tmp_path)
    assert out.returncode == 0, out.stderr
    count, caching, steps, message = out.stdout.strip().split(" ", 3)
    assert count == "1" and caching == "False" and steps == "1"
    assert "numba cannot cache" in message and "NUMBA_CACHE_DIR" in message


@pytest.mark.integration
def test_a_writable_cache_directory_is_used_without_a_warning(tmp_path, repo_root):
    root, env = _unwritable_install(tmp_path, repo_root)
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba-cache")
    out = _run_child(root, env, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[:3] == ["0", "True", "1"]
    assert any(f.suffix in (".nbi", ".nbc") for f in (tmp_path / "numba-cache").rglob("*"))


def test_njit_falls_back_only_for_the_missing_locator(monkeypatch):
    calls = []

    def fake_njit(**options):
        def decorate(func):
            calls.append(options["cache"])
            if options["cache"]:
                raise RuntimeError("cannot cache function 'f': no locator available for file 'f.py'")
            return func

        return decorate

    monkeypatch.setattr(jit.numba, "njit", fake_njit)
    monkeypatch.setattr(jit, "_state", {"warned": False, "uncached": 0})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        jit.njit()(lambda: 1)
        jit.njit(inline="always")(lambda: 2)
    assert calls == [True, False, True, False] and not jit.caching()
    assert [w.category for w in caught] == [jit.UncachedCompileWarning]  # once per process

    def broken(**options):
        def decorate(func):
            raise RuntimeError("something else")

        return decorate

    monkeypatch.setattr(jit.numba, "njit", broken)
    with pytest.raises(RuntimeError, match="something else"):
        jit.njit()(lambda: 3)
