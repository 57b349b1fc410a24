"""Smoke test of `python -m bench` (no timing assertions: these machines are noisy)."""
from __future__ import annotations

import shutil

import pytest

import bench


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_bench_quick_runs(tmp_path):
    res = bench.run(["cobot7"], quick=True, functions=["fk_jac", "mass"], build_dir=tmp_path)
    row = res["cobot7"]["fk_jac"]
    assert row["ours_ns"] > 0 and row["ours_instructions"] > 0
    assert res["cobot7"]["mass"]["ours_instructions"] > row["ours_instructions"] / 10
