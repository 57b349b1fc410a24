"""The package as a user installs it: `pip install .` (not editable) into a fresh venv, then the
commands run from an empty folder outside the checkout, on the shipped robots by name and on a robot
and task file of the user's own."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from conftest import REPO

# A user's own robot: cobot7's file under another name, with its joint 4 limit narrowed, and a task
# file with the line only; nothing of it is shipped.
MINE_TASK = """tf = 2.0
[line]
A = [0.3534, -0.4814, 0.2818]
B = [0.2586, -0.3318, 0.2256]
eta2_start = [2.5, 0.0, -2.0]
eta2_end = [2.8, 0.3, -1.7]
"""


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh venv with the wheel built from this checkout installed (dependencies from PyPI or pip's cache)."""
    root = tmp_path_factory.mktemp("install")
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    # from a copy of the checkout: pip's in-tree build writes build/ and *.egg-info into the source
    source = root / "source"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(".git", ".venv", "build", "build-*", "out", "*.egg-info",
                                                                 "__pycache__", ".pytest_cache", ".cache"))
    res = subprocess.run([str(py), "-m", "pip", "install", "-q", str(source)], capture_output=True, text=True, timeout=1500)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    work = root / "empty"
    work.mkdir()
    return venv, work


def _run(installed, *args, timeout=900):
    venv, work = installed
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{venv / 'bin'}:{env.get('PATH', '/usr/bin:/bin')}"
    env["COBOT_CASADI_CACHE"] = str(work.parent / "cache")
    return subprocess.run([str(venv / "bin" / "cobot-casadi"), *args], cwd=work, capture_output=True, text=True,
                          env=env, timeout=timeout)


def test_wheel_installs_only_the_package(installed):
    venv, _ = installed
    site = next((venv / "lib").glob("python3.*/site-packages"))
    tops = {p.name for p in site.iterdir()}
    assert "cobot_casadi" in tops and "gen" not in tops and "bench" not in tops, sorted(tops)
    shipped = site / "cobot_casadi" / "_shipped"
    assert sorted(p.name for p in (shipped / "robots").glob("*.toml")) == ["cobot7.toml", "cobot7_heavy.toml", "panda.toml"]
    assert (shipped / "generated" / "cobot7" / "cobot7.h").is_file()
    assert (shipped / "generated" / "cobot7" / "CMakeLists.txt").is_file()  # tests/test_cmake.py
    assert (shipped / "generated" / "cobot7" / "cobot_cobot7Config.cmake.in").is_file()
    dist = next(site.glob("cobot_casadi-*.dist-info"))
    assert "MIT License" in (dist / "licenses" / "LICENSE").read_text()
    vendor = site / "cobot_casadi" / "integrations" / "viewer_web" / "vendor"  # the run viewer's three.js and its licence
    assert (vendor / "three.iife.min.js").stat().st_size > 100_000 and "three.js authors" in (vendor / "three.LICENSE").read_text()
    assert "three.js authors" in next(dist.glob("licenses/**/three.LICENSE")).read_text()


def test_robots_eval_by_name(installed):
    res = _run(installed, "robots")
    assert res.returncode == 0, res.stderr
    assert [line.split()[0] for line in res.stdout.splitlines()] == ["cobot7", "cobot7_heavy", "panda"]
    res = _run(installed, "eval", "cobot7", "--q", "0.3,2.2,-0.4,2.0,0.5,1.9,-0.6")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert len(out["M"]) == 7 and len(out["T"]) == 4
    assert len(res.stdout.splitlines()) < 60  # one matrix row per line, not one number per line


def test_own_robot_generate_validate_ik(installed):
    venv, work = installed
    text = (REPO / "robots" / "cobot7.toml").read_text().replace('name = "cobot7"', 'name = "mine"')
    (work / "mine.toml").write_text(text)
    (work / "mine-task.toml").write_text(MINE_TASK)
    res = _run(installed, "generate", "./mine.toml", "--out", "out")
    assert res.returncode == 0, res.stderr
    assert (work / "out" / "mine" / "mine.h").is_file() and len(list((work / "out" / "mine").glob("*.c"))) >= 19
    res = _run(installed, "validate", "./mine.toml", "--states", "5", "--no-pinocchio")
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]
    res = _run(installed, "ik", "./mine.toml", "--task", "./mine-task.toml", "--out", "o", "--html")  # the task's one path: line
    assert res.returncode == 0, res.stderr[-3000:]
    assert (work / "o" / "fig4.png").is_file() and (work / "o" / "ik.csv").is_file()
    assert (work / "o" / "ik_ros2" / "ik_ros2.mcap").is_file() and (work / "o" / "ik.html").stat().st_size > 500_000
    summary = json.loads((work / "o" / "summary.json").read_text())
    assert summary["path"] == "LinePath" and summary["task"]["source"].endswith("mine-task.toml")
    assert summary["max_position_error_m"] < 1e-6 and summary["limit_violations"] == 0
    # no task file: the paths are placed from the robot itself, and the run says so
    res = _run(installed, "ik", "./mine.toml", "--path", "line", "--out", "o2", "--bag-format", "ros1")
    assert res.returncode == 0 and "no task file: paths placed from the robot" in res.stderr, res.stderr[-3000:]
    assert json.loads((work / "o2" / "summary.json").read_text())["task"]["source"] == "placed for mine"


def test_checkout_only_commands_say_so(installed):
    for cmd in ("bench", "c-harness"):
        res = _run(installed, cmd)
        assert res.returncode == 2 and "not of the installed package" in res.stderr, (cmd, res.stderr)
        assert len(res.stderr.strip().splitlines()) == 1
