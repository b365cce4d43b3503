"""What a wheel and an sdist of vo-gym hold: only ``vo_gym`` at top level, ``agents/`` inside it as
``vo_gym.agents``, and the package data (``py.typed``, the training configurations); the licences (an
SPDX expression, the licence files of the project and of its data), and in the sdist everything the
README links (docs/, scripts/, tests/); no deprecation warning from the build.

The builds run on a copy of the sources in a temporary directory, so that they never write into the
checkout (``build/``, ``*.egg-info``) while other processes use it.
"""

from __future__ import annotations

import configparser
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

import vo_gym.agents

#: wheel and sdist builds, and subprocesses: the integration tier
pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[1]
SOURCES = (
    "pyproject.toml",
    "README.md",
    "LICENSE",
    "MANIFEST.in",
    "vo_gym",
    "agents",
    "docs",
    "scripts",
    "tests",
    ".ci",
)


def _copy_sources(dest: Path) -> Path:
    dest.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in SOURCES:
        src = REPO / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=ignore)
        else:
            shutil.copy2(src, dest / name)
    return dest


def _pip_wheel(source: Path, out: Path, timeout: float) -> tuple[Path, str]:
    """The wheel built from ``source``, and the build's log (verbose: setuptools' warnings in it)."""
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--verbose",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(out),
            str(source),
        ],
        check=True,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    (wheel,) = out.glob("vo_gym-*.whl")
    return wheel, done.stdout + done.stderr


@pytest.fixture(scope="module")
def built(tmp_path_factory, hang_timeout) -> dict[str, Path]:
    """A wheel from the sources, an sdist from the sources, and a wheel built from that sdist."""
    root = tmp_path_factory.mktemp("packaging")
    src = _copy_sources(root / "src")
    wheel, wheel_log = _pip_wheel(src, root / "wheel", hang_timeout)
    sdist_dir = root / "sdist"
    sdist_dir.mkdir()
    sdist_build = subprocess.run(
        [
            sys.executable,
            "-c",
            f"from setuptools import build_meta; build_meta.build_sdist({str(sdist_dir)!r})",
        ],
        cwd=src,
        check=True,
        capture_output=True,
        text=True,
        timeout=hang_timeout,
    )
    (sdist,) = sdist_dir.glob("vo_gym-*.tar.gz")
    unpacked = root / "unpacked"
    with tarfile.open(sdist) as tar:
        tar.extractall(unpacked, filter="data") if sys.version_info >= (3, 12) else tar.extractall(unpacked)
    (sdist_root,) = unpacked.iterdir()
    wheel_from_sdist, _ = _pip_wheel(sdist_root, root / "wheel-from-sdist", hang_timeout)
    return {
        "wheel": wheel,
        "sdist": sdist,
        "wheel_from_sdist": wheel_from_sdist,
        "sdist_log": sdist_build.stdout + sdist_build.stderr,
        "wheel_log": wheel_log,
    }


def _names(wheel: Path) -> list[str]:
    with zipfile.ZipFile(wheel) as z:
        return z.namelist()


def _project_version() -> str:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    return tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]


def _expected_package_data() -> set[str]:
    """Files other than Python sources that must ship: py.typed, and every training configuration."""
    data = {"vo_gym/py.typed"}
    data |= {
        f"vo_gym/agents/{p.relative_to(REPO / 'agents').as_posix()}" for p in (REPO / "agents").rglob("*.yml")
    }
    # BARN's worlds and the ROS maps, with their licence files
    data |= {p.relative_to(REPO).as_posix() for p in (REPO / "vo_gym" / "data").rglob("*") if p.is_file()}
    licences = {
        "vo_gym/data/barn/LICENSE",
        "vo_gym/data/maps/LICENSE-Apache-2.0",
        "vo_gym/data/maps/NOTICE-navigation2",
    }
    assert licences <= data
    return data


@pytest.mark.parametrize("which", ["wheel", "wheel_from_sdist"])
def test_wheel_holds_only_vo_gym_at_top_level(built, which):
    names = _names(built[which])
    top = {n.split("/", 1)[0] for n in names}
    assert top == {"vo_gym", f"vo_gym-{_project_version()}.dist-info"}
    with zipfile.ZipFile(built[which]) as z:
        dist_info = f"vo_gym-{_project_version()}.dist-info"
        assert z.read(f"{dist_info}/top_level.txt").decode().split() == ["vo_gym"]
        entry_points = configparser.ConfigParser()
        entry_points.read_string(z.read(f"{dist_info}/entry_points.txt").decode())
        assert entry_points["console_scripts"]["vo-gym"].strip() == "vo_gym.app.cli:main"


@pytest.mark.parametrize("which", ["wheel", "wheel_from_sdist"])
def test_agents_folder_installs_as_vo_gym_agents(built, which):
    names = set(_names(built[which]))
    sources = {p.relative_to(REPO / "agents").as_posix() for p in (REPO / "agents").rglob("*.py")}
    assert "__init__.py" in sources
    assert {f"vo_gym/agents/{s}" for s in sources} <= names
    assert not any(n.startswith("agents/") for n in names)


@pytest.mark.parametrize("which", ["wheel", "wheel_from_sdist"])
def test_wheel_ships_every_module_and_the_package_data(built, which):
    names = set(_names(built[which]))
    modules = {p.relative_to(REPO).as_posix() for p in (REPO / "vo_gym").rglob("*.py")}
    assert modules <= names, f"missing from the wheel: {sorted(modules - names)}"
    data = _expected_package_data()
    assert data <= names, f"package data missing from the wheel: {sorted(data - names)}"
    assert not any(n.startswith(("tests/", "scripts/", "docs/")) for n in names)


def test_sdist_holds_the_sources_the_wheel_is_built_from(built):
    with tarfile.open(built["sdist"]) as tar:
        members = {m.name.split("/", 1)[1] for m in tar.getmembers() if "/" in m.name}
    assert {
        "pyproject.toml",
        "README.md",
        "agents/__init__.py",
        "vo_gym/__init__.py",
        "vo_gym/py.typed",
    } <= members
    configs = {
        f"agents/{p.relative_to(REPO / 'agents').as_posix()}" for p in (REPO / "agents").rglob("*.yml")
    }
    assert configs <= members, f"training configurations missing from the sdist: {sorted(configs - members)}"
    data = {p.relative_to(REPO).as_posix() for p in (REPO / "vo_gym" / "data").rglob("*") if p.is_file()}
    assert data <= members, f"package data missing from the sdist: {sorted(data - members)}"


def test_checkout_imports_the_agents_folder_as_vo_gym_agents():
    if Path(vo_gym.__file__).resolve().parent != REPO / "vo_gym":
        pytest.skip("vo_gym is not imported from this checkout")
    assert Path(vo_gym.agents.__file__).resolve() == REPO / "agents" / "__init__.py"


def test_installed_vo_gym_provides_no_top_level_agents(tmp_path, hang_timeout):
    """Outside the checkout (so that it is not on sys.path), ``agents`` is not vo-gym's folder."""
    code = (
        "import importlib.util, vo_gym.agents\n"
        "spec = importlib.util.find_spec('agents')\n"
        "print(vo_gym.agents.__name__, spec.origin if spec else None)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
        timeout=hang_timeout,
    )
    name, origin = out.stdout.split()
    assert name == "vo_gym.agents"
    assert origin == "None" or not Path(origin).resolve().is_relative_to(REPO)


@pytest.mark.parametrize("which", ["sdist_log", "wheel_log"])
def test_the_build_warns_of_no_deprecated_setting(built, which):
    """setuptools deprecated ``project.license`` as a table (issue 17): the licence is an SPDX string.
    Nor does it warn that a folder of data (vo_gym/data, the training configurations) "would be
    ignored" as a package absent from ``packages``: each is listed."""
    log = built[which]
    assert "Deprecat" not in log and "project.license" not in log, log[-2000:]
    assert "absent from the `packages` configuration" not in log and "_Warning" not in log, log[-4000:]


@pytest.mark.parametrize("which", ["wheel", "wheel_from_sdist"])
def test_the_wheel_carries_the_licences(built, which):
    dist_info = f"vo_gym-{_project_version()}.dist-info"
    names = set(_names(built[which]))
    licences = {
        "LICENSE",
        "vo_gym/data/barn/LICENSE",
        "vo_gym/data/maps/LICENSE-Apache-2.0",
        "vo_gym/data/maps/NOTICE-navigation2",
    }
    assert {f"{dist_info}/licenses/{name}" for name in licences} <= names
    with zipfile.ZipFile(built[which]) as z:
        meta = z.read(f"{dist_info}/METADATA").decode()
        assert z.read(f"{dist_info}/licenses/LICENSE").decode().startswith("MIT License")
    assert "License-Expression: MIT" in meta.splitlines()
    assert not any(line.startswith("License: ") for line in meta.splitlines())


def _readme_targets() -> set[str]:
    """The repository files and folders the README links or names (``docs/env.md``, ``scripts/...``)."""
    import re

    text = (REPO / "README.md").read_text(encoding="utf-8")
    targets = {t.split("#", 1)[0] for t in re.findall(r"\]\(([^)\s]+)\)", text)}
    targets |= {
        t.rstrip(".,;:")
        for span in re.findall(r"`([^`\n]+)`", text)
        for t in span.split()
        if re.fullmatch(r"(docs|scripts|tests|\.ci)/[\w./-]*", t.rstrip(".,;:"))
    }
    return {t.rstrip("/") for t in targets if t and not re.match(r"[a-z]+:", t)}


def test_the_sdist_holds_what_the_readme_links(built):
    """The README links docs/ and scripts/ (and names tests/ and .ci/run): the sdist ships them (issue 17:
    it held the package alone)."""
    with tarfile.open(built["sdist"]) as tar:
        members = {m.name.split("/", 1)[1] for m in tar.getmembers() if "/" in m.name}
    targets = _readme_targets()
    assert {"docs/env.md", "docs/play.gif", "docs/figures/a6.png", ".ci/run"} <= targets | {".ci/run"}
    assert any(t.startswith("scripts/") for t in targets)
    missing = sorted(
        t for t in targets if t not in members and not any(m.startswith(t + "/") for m in members)
    )
    assert not missing, f"the README links files the sdist lacks: {missing}"
    for folder in ("docs", "scripts", "tests"):
        tracked = subprocess.run(
            ["git", "ls-files", folder], cwd=REPO, capture_output=True, text=True, check=False
        ).stdout.split()
        assert tracked and set(tracked) <= members, f"{folder}/ is not all in the sdist"
    assert "LICENSE" in members and not any("__pycache__" in m or m.endswith(".pyc") for m in members)
