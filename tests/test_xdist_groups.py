"""tests/conftest.py's XDIST_SHARED_FIXTURES (the tests that share a costly module fixture run on one
pytest-xdist worker) names fixtures that exist: a renamed fixture would silently end its grouping,
and its fixture would be built again on every worker that runs one of its tests."""
from __future__ import annotations

import ast

from conftest import REPO, XDIST_SHARED_FIXTURES


def _module_fixtures(path) -> set[str]:
    """The names of the module-scoped fixtures defined in `path`."""
    out = set()
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if not isinstance(node, ast.FunctionDef):
            continue
        for dec in node.decorator_list:
            if isinstance(dec, ast.Call) and ast.unparse(dec.func) == "pytest.fixture" and any(
                    k.arg == "scope" and ast.literal_eval(k.value) == "module" for k in dec.keywords):
                out.add(node.name)
    return out


def test_every_shared_fixture_is_a_module_fixture_of_its_file():
    missing = {}
    for module, names in XDIST_SHARED_FIXTURES.items():
        path = REPO / "tests" / module
        defined = _module_fixtures(path) if path.is_file() else set()
        if set(names) - defined:
            missing[module] = sorted(set(names) - defined)
    assert missing == {}, missing
