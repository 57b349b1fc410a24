"""The package's structure: layers that import only downwards (import-linter), no import cycle
between any two modules, every file in the folder of its layer, no function-local import of the
package's own modules, and the tests that need no Pinocchio running without it."""
from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import grimp
import pytest

from conftest import PYTHON, REPO

PACKAGE = REPO / "cobot_casadi"
LINT_IMPORTS = Path(PYTHON).parent / "lint-imports"
LAYERS = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"][0]["layers"]
# Function-local imports are allowed for these optional or heavy third-party modules only (each
# with a reason on the line): Pinocchio (optional, PyPI `pin`), matplotlib (0.5 s to import, only
# figures need it).
LOCAL_IMPORT_ALLOWED = ("pinocchio", "matplotlib")


def _lint(cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([str(LINT_IMPORTS), "--config", "pyproject.toml"], cwd=cwd, capture_output=True, text=True,
                          env=env)


def test_layers_contract_kept():
    res = _lint(REPO)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]
    assert "1 kept, 0 broken" in res.stdout


def test_layers_contract_catches_an_upward_import(tmp_path):
    """The same check on a copy of the package with one upward import added must fail (the test can fail)."""
    shutil.copytree(PACKAGE, tmp_path / "cobot_casadi", ignore=shutil.ignore_patterns("__pycache__", "_shipped"))
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    victim = tmp_path / "cobot_casadi" / "symbolic" / "kinematics.py"
    victim.write_text(victim.read_text() + "\n\ndef _upward():\n    from ..runtime import Model  # an upward import\n    return Model\n")
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    res = _lint(tmp_path, env)
    assert res.returncode != 0 and "BROKEN" in res.stdout.upper(), res.stdout[-3000:]
    assert "cobot_casadi.symbolic.kinematics -> cobot_casadi.runtime" in res.stdout.replace("\n", " ").replace("  ", " ")


def _cycles(graph) -> list[list[str]]:
    """Every strongly connected set of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.find_modules_directly_imported_by(v):
            if not w.startswith("cobot_casadi"):
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for m in sorted(graph.modules):
        if m.startswith("cobot_casadi") and m not in index:
            visit(m)
    return out


def test_no_import_cycle_between_modules():
    graph = grimp.build_graph("cobot_casadi")
    assert len(graph.modules) > 40
    assert _cycles(graph) == []


def test_cycle_finder_finds_a_cycle():
    class Fake:
        modules = {"cobot_casadi.a", "cobot_casadi.b", "cobot_casadi.c"}

        @staticmethod
        def find_modules_directly_imported_by(m):
            return {"cobot_casadi.a": {"cobot_casadi.b"}, "cobot_casadi.b": {"cobot_casadi.a"}, "cobot_casadi.c": set()}[m]

    assert _cycles(Fake()) == [["cobot_casadi.a", "cobot_casadi.b"]]


def _package_files() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def test_every_file_lives_in_the_folder_of_its_layer():
    layer_dirs = {name.split(".")[1] for name in LAYERS}
    for p in _package_files():
        rel = p.relative_to(PACKAGE)
        if len(rel.parts) == 1:
            assert rel.name in ("__init__.py", "__main__.py"), f"{rel}: a module outside every layer folder"
        else:
            assert rel.parts[0] in layer_dirs, f"{rel}: {rel.parts[0]}/ is not a layer of {sorted(layer_dirs)}"


def test_no_function_local_import_of_the_package():
    """Local imports dodge cycles; only optional/heavy third-party modules may be imported in a
    function, each with a reason in a comment on its line or the line above."""
    bad = []
    for p in _package_files():
        if "nodes" in p.parts:  # ROS node programs, run by Debian's Python: not modules of the package
            continue
        src = p.read_text(encoding="utf-8")
        lines = src.splitlines()
        for fn in ast.walk(ast.parse(src)):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    names = ["." * node.level + (node.module or "")]
                else:
                    continue
                where = f"{p.relative_to(REPO)}:{node.lineno}"
                for name in names:
                    if name.startswith(".") or name.startswith("cobot_casadi"):
                        bad.append(f"{where}: local import of the package's own {name}")
                    elif name.split(".")[0] not in LOCAL_IMPORT_ALLOWED:
                        bad.append(f"{where}: local import of {name} (allowed: {LOCAL_IMPORT_ALLOWED})")
                    elif "#" not in lines[node.lineno - 1] and "#" not in lines[node.lineno - 2]:
                        bad.append(f"{where}: local import of {name} without a reason comment")
    assert not bad, "\n".join(bad)


@pytest.mark.skipif(os.environ.get("COBOT_CASADI_WITHOUT_PINOCCHIO") == "1", reason="already the inner run")
def test_reference_tests_run_without_pinocchio(tmp_path):
    """Without Pinocchio (blocked in a child pytest) the NumPy-oracle, sympy and URDF-text tests of
    the files that also hold Pinocchio tests still run and pass; only the `pinocchio` ones skip."""
    report = tmp_path / "junit.xml"
    env = dict(os.environ, COBOT_CASADI_WITHOUT_PINOCCHIO="1")
    res = subprocess.run([PYTHON, "-m", "pytest", "-q", "-p", "no:cacheprovider", f"--junitxml={report}",
                          "tests/test_equivalence.py", "tests/test_urdf.py"], cwd=REPO, env=env, capture_output=True,
                         text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]
    outcome = {}
    for case in ET.parse(report).getroot().iter("testcase"):
        kinds = {child.tag for child in case}
        outcome[case.get("name")] = "skipped" if "skipped" in kinds else ("failed" if kinds & {"failure", "error"} else "passed")
    must_pass = ["test_vs_numpy_reference[cobot7]", "test_vs_numpy_reference[panda]", "test_properties[cobot7]",
                 "test_properties[panda]", "test_eq3_closed_forms_by_sympy", "test_cli_urdf"]
    must_skip = ["test_vs_pinocchio_from_robot_file[cobot7]", "test_vs_pinocchio_panda_urdf[cobot7]", "test_cli_urdf_check"]
    assert {n: outcome.get(n) for n in must_pass} == dict.fromkeys(must_pass, "passed"), outcome
    assert {n: outcome.get(n) for n in must_skip} == dict.fromkeys(must_skip, "skipped"), outcome
