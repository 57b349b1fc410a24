"""The peers' machinery of ``python -m bench --peers`` (bench/peers.py): never timings.

* without a peer's package, ``--peers`` stops at once with a one-line error naming it;
* ADAM's CasADi backend, fed our robot file's URDF, equals Pinocchio on that URDF (≤ 1e-12) on a
  small synthetic chain, and its same-trig C calls no libm sin/cos (seconds; skipped without
  adam-robotics or pin);
* with ``COBOT_BENCH_PEERS=1``: a quick ``--peers`` run on cobot7 (mass and gravity) in which every
  compiled peer equals our generated C (it compiles Pinocchio on casadi::SX and with CppADCodeGen
  when they are not cached: 20+ minutes on a small machine, hence the switch).
"""
from __future__ import annotations

import importlib.util
import os

import numpy as np
import pytest

from bench import __main__ as bench_main
from bench import peers as pr
from bench import suite, synthetic

HAVE_ADAM = pr.AdamKinDyn is not None and pr.pin is not None


def test_missing_package_is_one_line(monkeypatch, capsys):
    real = importlib.util.find_spec
    monkeypatch.setattr(pr.importlib.util, "find_spec", lambda name, *a: None if name == "adam" else real(name, *a))
    rc = bench_main.main(["--peers", "--peer", "adam", "--quick", "--robot", "cobot7"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and "adam-robotics[casadi]" in err and err.startswith("error: ")


def test_result_files():
    assert suite.result_file("-O3").name == "results.json"
    assert suite.result_file("-O2").name == "results_O2.json"
    assert suite.result_file("-O3 -march=native").name == "results_O3_native.json"


@pytest.mark.skipif(not HAVE_ADAM, reason="needs PyPI adam-robotics[casadi] and pin")
def test_adam_equals_pinocchio_on_the_exported_urdf(tmp_path):
    robot = synthetic.chain_robot(3)
    urdf, tip = pr.chain_urdf(robot)
    path = tmp_path / "chain.urdf"
    path.write_text(urdf)
    model, tip_id = pr.pinocchio_model(robot, urdf, tip)
    fs = pr.adam_functions("adam", robot, path, list(model.names)[1:], tip, model.gravity.linear)
    errs = pr.check_functions(model, tip_id, {k: fs[k] for k in ("fk_jac", "mass", "coriolis", "forward_dynamics")}, robot)
    assert max(errs.values()) <= pr.EQUALITY_TOL, errs
    unit = pr.casadi_unit("adam", "fk_jac", fs["fk_jac"])
    assert "=sin(" in unit.source and "=sin(" not in unit.source_of("sametrig")
    flat = np.arange(16 + 6 * robot.n, dtype=float)
    assert [v.size for v in unit.unpack(flat).values()] == [16, 6 * robot.n]


def test_snapped_model_drops_the_rpy_leftovers():
    if pr.pin is None:
        pytest.skip("needs PyPI pin")
    robot = synthetic.chain_robot(3)  # alpha = ±π/2 on every row
    urdf, tip = pr.chain_urdf(robot)
    model, _ = pr.pinocchio_model(robot, urdf, tip)
    tiny = lambda m: sum(int(np.sum((np.abs(p.rotation) < 1e-12) & (p.rotation != 0))) for p in m.jointPlacements)  # noqa: E731
    assert tiny(model) > 0 and tiny(pr.snapped_model(model)) == 0


@pytest.mark.skipif(os.environ.get("COBOT_BENCH_PEERS") != "1",
                    reason="set COBOT_BENCH_PEERS=1: compiles the peers' C++ generators (minutes) unless cached")
def test_quick_peers_run_equals_ours(tmp_path):
    res = suite.run_flag_sets(["-O1"], ["cobot7"], peers=pr.PEERS, quick=True, functions=["mass", "gravity"],
                              build_dir=tmp_path, implementations=["ours"])
    figs = res["-O1"]["cobot7"]
    seen = set()
    for suffix in ("mass", "gravity"):
        for impl, fig in figs[suffix]["peers"].items():
            assert fig["equal"], (suffix, impl, fig["max_rel_diff"])
            assert fig["instructions"] and fig["instructions"] > 0
            seen.add(impl.split(".")[0])
    assert {"pinsx", "pinsxs", "adam", "cg", "cgs", "cgn"} <= seen


def test_targets_use_only_equal_peers_and_report_misses():
    from bench import peer_report

    def peer(instr, equal=True, libm=0.0):
        return {"instructions": instr, "libm_instructions": libm, "equal": equal, "ns": instr / 10}

    fig = {"ours_instructions": 900.0, "ours_libm_instructions": 0.0, "ours_ns": 90.0,
           "peers": {"pinsx.natural": peer(1000.0), "pinsxs.natural": peer(500.0, equal=False),
                     "adam.natural": peer(3000.0)}}
    res = {"flags": "-O3", "cobot7": {"mass": fig}}
    rows = [r for r in peer_report.target_rows(res, ["cobot7"]) if r["baseline_instructions"]]
    assert len(rows) == 1
    r = rows[0]
    assert r["baseline"] == "Pin-SX" and r["ratio"] == 0.9 and r["met"] is False  # the ✗ peer is no baseline
    md = peer_report.targets_markdown(res, ["cobot7"])
    assert "0.90×" in md and "**missed** by 50 %" in md and "0 of 1 targets met, 1 missed" in md


def test_rk4_jacobian_merge_and_qp_section():
    fig = lambda peers: {"ours_instructions": 100.0, "peers": peers}  # noqa: E731
    res = {"robots": ["cobot7"], "build": {"cobot7": {}}, "cobot7": {"plant_rk4_jacobian": fig({"pinsx.natural": {}})}}
    extra = {"robots": ["cobot7"], "build": {"cobot7": {"peers": {"x": 1}}},
             "cobot7": {"plant_rk4_jacobian": fig({"pinsxj.natural": {"instructions": 5.0}})}}
    suite.merge_rk4_jacobians(res, extra)
    assert set(res["cobot7"]["plant_rk4_jacobian"]["peers"]) == {"pinsx.natural", "pinsxj.natural"}
    other = {"robots": ["cobot7"], "build": {"cobot7": {}}, "cobot7": {"plant_rk4_jacobian": {"ours_instructions": 101.0,
                                                                                            "peers": {"cg.natural": {}}}}}
    suite.merge_rk4_jacobians(res, other)  # another count of ours: not the same run's inputs, not merged
    assert "cg.natural" not in res["cobot7"]["plant_rk4_jacobian"]["peers"]
    qp = {"flags": "-O3", "cobot7": {"ik_step_qp": {"ours_instructions": 12345.0, "ours_ns": 6000.0,
                                                     "ours_ns_spread": {"min": 5900.0, "max": 7000.0}}}}
    md = suite.qp_markdown(qp, None)
    assert "12,345" in md and "**missed**" in md and "not measured" in md


def test_cppadcg_same_trig_source_compiles(tmp_path):
    """CppADCodeGen's C in the same-trig variant (its <math.h> after the inline sin/cos) compiles and
    calls no libm sin/cos."""
    import shutil
    import subprocess

    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    body = ("#include <math.h>\n#include <stdio.h>\nstruct LangCAtomicFun { void *a; void *b; void *c; };\n"
            "void f_forward_zero(const double *const *in, double *const *out, struct LangCAtomicFun atomicFun) {\n"
            "  const double *x = in[0]; double *y = out[0]; double v[2];\n"
            "  v[0] = sin(x[0]);\n  v[1] = cos(x[0]);\n  y[0] = v[0] * v[1];\n}\n")
    meta = tmp_path / "f_forward_zero.c"
    meta.write_text(body)
    unit = pr.cg_unit("cg", "gravity", "f", {"source": meta, "nx": 1, "ny": 1, "seconds": 0.0}, 1)
    src = tmp_path / "same.c"
    src.write_text(unit.source_of("sametrig"))
    assert " sin(" not in unit.source_of("sametrig").split("f_forward_zero(", 1)[1]
    proc = subprocess.run(["gcc", "-O1", "-c", str(src), "-o", str(tmp_path / "same.o")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
