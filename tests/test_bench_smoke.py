"""Smoke tests of `python -m bench` (no timing assertions: these machines are noisy; no Pinocchio
compile: it takes minutes)."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

import bench
from bench import harness, pinocchio, report, synthetic
from bench.measure import TARGET_RATIOS, add_ratios, resolve_robot


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_bench_quick_runs(tmp_path):
    res = bench.run(["cobot7"], quick=True, functions=["fk_jac", "mass", "ik_step"], build_dir=tmp_path)
    row = res["cobot7"]["fk_jac"]
    assert row["ours_ns"] > 0 and row["ours_instructions"] > 0
    assert res["cobot7"]["mass"]["ours_instructions"] > row["ours_instructions"] / 10
    assert res["settings"]["implementations"] == ["ours"]  # --quick: no Pinocchio build
    assert "ours_generic_inputs" not in res["cobot7"]["ik_step"]  # the IK inputs have models
    assert "cobot7_mass" in report.markdown_report(res)


def test_ik_inputs_are_modelled():
    robot = resolve_robot("cobot7")
    specs = {s.name: s for s in harness.parse_header((bench.measure.GENERATED_DIR / "cobot7" / "cobot7.h").read_text())}
    for suffix in ("ik_step", "ik_step_obstacle", "ik_solve", "ik_step_rate", "ik_step_qp"):
        spec = specs.get(f"cobot7_{suffix}")
        if spec is None:
            continue
        values, scales, generic = harness.draw_inputs(robot, spec, seed=1, warn=False)
        assert generic == [], suffix
        named = dict(zip([io.name for io in spec.inputs], zip(values, scales)))
        p, p_scale = named["p"]
        assert not p_scale.any()  # parameters are never perturbed
        if suffix == "ik_solve":
            assert np.allclose(named["s"][0], [1e-12, 1e-12, 1.0, 0.1])


def test_pinocchio_files_and_ratios():
    robot = resolve_robot("panda")
    text = pinocchio.model_file_text(robot)
    assert text.count("\njoint ") == robot.n and text.count("\ntool ") == 1
    assert all(len(line.split()) == 28 for line in text.splitlines() if line.startswith("joint "))  # kind axis pose inertia
    inputs = pinocchio.inputs_file_text(robot.n, [("coriolis", 2, [np.zeros(7), np.ones(7)], [np.ones(7)] * 2)])
    assert inputs.splitlines()[0] == "fn coriolis 2" and len(inputs.splitlines()[1].split()) == 1 + 21
    per_fn = {"mass": {"ours_ns": 100.0, "pinocchio_ns": 1000.0, "ours_instructions": 3000.0,
                       "pinocchio_instructions": 5000.0}}
    add_ratios(per_fn)
    assert per_fn["mass"]["ratio_ns"] == 0.1 and per_fn["mass"]["target_ratio"] == TARGET_RATIOS["mass"]
    assert per_fn["mass"]["target_met"] == {"ns": True, "instructions": False}


def test_synthetic_chains_pass_the_loader():
    for n in synthetic.N_RANGE:
        r = synthetic.chain_robot(n)
        assert r.n == n and r.name == f"chain{n}"
    assert synthetic.chain_robot(5).joints == synthetic.chain_robot(5).joints  # seeded


def test_scaling_merge_fills_missing_and_refits():
    from bench import scaling

    def row(fns):
        return {"generation_s": 1.0, "generation_functions": 2, "c_bytes_all": 10, "functions": fns}

    def e(instr):
        return {"instructions": instr, "c_bytes": 1, "build_s": 0.1, "emit_s": 0.1}

    base = {"seed": 7, "flags": "-O3", "functions": ["mass", "coriolis"], "ns": [2, 4],
            "rows": {"2": row({"mass": e(4.0), "coriolis": e(8.0)}), "4": row({"mass": e(16.0), "coriolis": {"c_bytes": 1}})}}
    extra = {"seed": 7, "flags": "-O3", "functions": ["coriolis"], "ns": [4, 8],
             "rows": {"4": row({"coriolis": e(32.0)}), "8": row({"coriolis": e(128.0)})}}
    m = scaling.merge_results(base, extra)
    assert m["ns"] == [2, 4, 8] and m["rows"]["4"]["functions"]["coriolis"]["instructions"] == 32.0
    assert abs(m["fits"]["coriolis"]["instructions"]["all"] - 2.0) < 1e-9  # 8, 32, 128 at n = 2, 4, 8
    assert m["skipped_from"] == {"mass": 8}
    # a one-function re-run merged first: the row's generation figures are the full run's, and the
    # functions in the scaling study's order
    solo = {**extra, "rows": {"4": {**row({"coriolis": e(32.0)}), "generation_functions": 1, "generation_s": 0.1}}}
    m = scaling.merge_results(solo, base)
    assert m["rows"]["4"]["generation_functions"] == 2 and m["rows"]["4"]["generation_s"] == 1.0
    assert m["functions"] == ["mass", "coriolis"] and m["rows"]["4"]["functions"]["mass"]["instructions"] == 16.0
    with pytest.raises(Exception):
        scaling.merge_results(base, {**extra, "flags": "-O2"})
