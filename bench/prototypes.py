"""``python -m bench.prototypes``: two measured formulation changes that would close target gaps.

Not used by the generator; they back the figures quoted in BENCHMARKS.md ("Why the misses") and
are here for the owners of ``cobot_casadi/`` and ``gen/`` to lift:

* :func:`rnea_link_frames`: Newton–Euler in the DH link frames (each link's inertia, CoM and
  joint-to-joint vector constant; each frame change one rotation by θ_i and the constant
  Rx(α_i)), instead of world axes. Standard DH: Siciliano et al., *Robotics*, eqs. 7.107–7.114;
  modified DH: Craig, eqs. 6.45–6.53.
* :data:`INLINE_SINCOS`: a ``static inline`` sin/cos for the generated C instead of glibc's
  ``sincos`` (Cody–Waite reduction by π/2 with fdlibm's two-part constant, quadrant from
  ``nearbyint``, fdlibm's kernel polynomials on |r| <= π/4; ~1 ulp for |x| < 2^20), applied here by
  post-processing the emitted C.

Each variant is generated, compiled and counted with the bench's own harness and callgrind, and
checked against the current functions (max relative difference of the outputs).

>>> from cobot_casadi.robot import load_robot, ROBOTS_DIR
>>> import numpy as np
>>> robot = load_robot(ROBOTS_DIR / "panda.toml")
>>> f = build_rnea_link_frames(robot)
>>> from cobot_casadi.dynamics import build_inverse_dynamics
>>> q, qd, qdd = np.full(7, 0.3), np.full(7, -0.2), np.full(7, 0.5)
>>> tau_link, tau_world = (np.array(g(q, qd, qdd)).ravel() for g in (f, build_inverse_dynamics(robot)))
>>> bool(np.allclose(tau_link, tau_world, rtol=0, atol=1e-12))
True
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np

from cobot_casadi.kinematics import _function, cos_sin_const, cos_sin_joint, frame_transform
from cobot_casadi.robot import Robot

from .harness import parse_header
from .measure import DEFAULT_BUILD_DIR, Config, RobotContext, Settings, count_harness, ours_harness, resolve_robot


def _rz_t(c, s, v):  # Rz(θ)ᵀ v
    return ca.vertcat(c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2])


def _rz(c, s, v):  # Rz(θ) v
    return ca.vertcat(c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def _rx_t(c, s, v):  # Rx(α)ᵀ v
    return ca.vertcat(v[0], c * v[1] + s * v[2], -s * v[1] + c * v[2])


def _rx(c, s, v):  # Rx(α) v
    return ca.vertcat(v[0], c * v[1] - s * v[2], s * v[1] + c * v[2])


def rnea_link_frames(robot: Robot, q, qd, qdd) -> ca.SX:
    """τ = M q̈ + C q̇ + g by Newton–Euler in the DH link frames (gravity as a base acceleration)."""
    n = robot.n
    R_base = np.array(ca.evalf(frame_transform(robot.base)[:3, :3]))
    a = ca.SX(list(-(R_base.T @ np.array(robot.gravity))))  # p̈ of frame 0 in frame 0
    w, dw, Z = ca.SX.zeros(3), ca.SX.zeros(3), ca.SX([0.0, 0.0, 1.0])
    links = []
    for i, j in enumerate(robot.joints):
        ct, st = cos_sin_joint(q[i], j.offset)
        cal, sal = cos_sin_const(j.alpha)
        c, I = ca.SX(list(j.com)), ca.SX(j.inertia_matrix)
        if robot.dh == "standard":  # R^{i-1}_i = Rz(θ) Rx(α); joint axis z_{i-1}
            def to_i(v, ct=ct, st=st, cal=cal, sal=sal):
                return _rx_t(cal, sal, _rz_t(ct, st, v))

            dw = to_i(dw + Z * qdd[i] + ca.cross(w, Z) * qd[i])
            w = to_i(w + Z * qd[i])
            r = ca.SX([j.a, j.d * sal, j.d * cal])  # o_{i-1} -> o_i in frame i
            a = to_i(a) + ca.cross(dw, r) + ca.cross(w, ca.cross(w, r))
            axis = ca.SX([0.0, sal, cal])  # z_{i-1} in frame i
        else:  # R^{i-1}_i = Rx(α) Rz(θ); joint axis z_i
            def to_i(v, ct=ct, st=st, cal=cal, sal=sal):
                return _rz_t(ct, st, _rx_t(cal, sal, v))

            r = ca.SX([j.a, -sal * j.d, cal * j.d])  # origin of frame i in frame i-1
            a = to_i(ca.cross(dw, r) + ca.cross(w, ca.cross(w, r)) + a)
            wi = to_i(w)
            w = wi + Z * qd[i]
            dw = to_i(dw) + ca.cross(wi, Z) * qd[i] + Z * qdd[i]
            axis = Z
        a_c = a + ca.cross(dw, c) + ca.cross(w, ca.cross(w, c))
        links.append({"rot": (ct, st, cal, sal), "r": r, "c": c, "axis": axis, "F": j.mass * a_c,
                      "N": I @ dw + ca.cross(w, I @ w)})
    tau = [None] * n
    f_next = mu_next = None
    for i in reversed(range(n)):
        lk = links[i]
        f, mu = lk["F"], None
        if robot.dh == "standard":  # moments about o_{i-1}
            fr = mr = None
            if f_next is not None:
                ct, st, cal, sal = links[i + 1]["rot"]
                fr, mr = _rz(ct, st, _rx(cal, sal, f_next)), _rz(ct, st, _rx(cal, sal, mu_next))
                f = f + fr
            mu = -ca.cross(f, lk["r"] + lk["c"]) + lk["N"]
            if fr is not None:
                mu = mu + mr + ca.cross(fr, lk["c"])
        else:  # moments about o_i
            mu = lk["N"] + ca.cross(lk["c"], lk["F"])
            if f_next is not None:
                ct, st, cal, sal = links[i + 1]["rot"]
                fr, mr = _rx(cal, sal, _rz(ct, st, f_next)), _rx(cal, sal, _rz(ct, st, mu_next))
                f = f + fr
                mu = mu + mr + ca.cross(links[i + 1]["r"], fr)
        tau[i] = ca.dot(mu, lk["axis"])
        f_next, mu_next = f, mu
    return ca.vertcat(*tau)


def build_rnea_link_frames(robot: Robot) -> ca.Function:
    """``<robot>_rnea_link_frames``: q, qd, qdd -> tau, Newton–Euler in the DH link frames (prototype)."""
    q, qd, qdd = (ca.SX.sym(s, robot.n) for s in ("q", "qd", "qdd"))
    return _function(f"{robot.name}_rnea_link_frames", {"q": q, "qd": qd, "qdd": qdd},
                     {"tau": rnea_link_frames(robot, q, qd, qdd)})


INLINE_SINCOS = r"""
/* sin/cos without libm (bench/prototypes.py): x = k*pi/2 + r, |r| <= pi/4 (Cody-Waite, fdlibm's
 * pio2_1 + pio2_1t), fdlibm's __kernel_sin/__kernel_cos polynomials; ~1 ulp for |x| < 2^20. */
static inline void cobot_sincos(double x, double *s_out, double *c_out) {
  const double k = nearbyint(x * 6.36619772367581382433e-01);
  const double r = (x - k * 1.57079632673412561417e+00) - k * 6.07710050650619224932e-11;
  const double z = r * r;
  const double s = r + r * z * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03
                   + z * (-1.98412698298579493134e-04 + z * (2.75573137070700676789e-06
                   + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))));
  const double c = 1.0 - 0.5 * z + z * z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03
                   + z * (2.48015872894767294178e-05 + z * (-2.75573143513906633035e-07
                   + z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
  switch ((long)k & 3) {
    case 0: *s_out = s; *c_out = c; break;
    case 1: *s_out = c; *c_out = -s; break;
    case 2: *s_out = -s; *c_out = -c; break;
    default: *s_out = -c; *c_out = s; break;
  }
}
static inline double cobot_sin(double x) { double s, c; cobot_sincos(x, &s, &c); return s; }
static inline double cobot_cos(double x) { double s, c; cobot_sincos(x, &s, &c); return c; }
"""


def with_inline_sincos(src: str) -> str:
    """The generated C with every ``=sin(``/``=cos(`` calling the inline helper (gcc merges the
    two calls of one angle, as it merged sin and cos into sincos before)."""
    src = src.replace("#include <math.h>\n", "#include <math.h>\n" + INLINE_SINCOS, 1)
    return re.sub(r"=cos\(", "=cobot_cos(", re.sub(r"=sin\(", "=cobot_sin(", src))


def count_variant(robot: Robot, builders, build_dir: Path, inline_sincos: bool, cflags=("-O2",)):
    """({suffix: instructions per call}, {suffix: outputs at the harness's base inputs})."""
    from gen import emit

    from .scaling import _build, _index_entry

    fs, files = [], {}
    for b in builders:
        f = b(robot)
        src = emit.function_source(robot, f, b)
        if inline_sincos:
            src = with_inline_sincos(src)
        files[f"{f.name()}.c"] = src
        fs.append(_index_entry(f, b, src))
    files[f"{robot.name}.h"] = emit.index_header(robot, fs)
    header = build_dir / "src" / f"{robot.name}.h"
    cfg = Config(cc="gcc", cflags=tuple(cflags), build_dir=build_dir, cpu=None, seed=1, callgrind=True,
                 settings=Settings(repeats=1, target_ms=1.0, warmup_ms=1.0, callgrind_calls=200))
    build_dir.mkdir(parents=True, exist_ok=True)
    ctx = RobotContext(robot, build_dir / "src", header, parse_header(files[header.name]), build_dir, cfg,
                       lambda msg: None)
    _build(ctx, files, True)
    dump = subprocess.run([str(ctx.extra["binary"]), "dump"], check=True, capture_output=True, text=True).stdout
    outs = {line.split()[1][len(robot.name) + 1 :]: np.array(line.split()[2:], dtype=float)
            for line in dump.splitlines() if line.startswith("out ") and not line.split()[1].startswith("bench_")}
    return count_harness(ctx, ours_harness(ctx)), outs


def main(argv=None) -> int:
    from cobot_casadi.dynamics import build_gravity, build_inverse_dynamics, build_mass_matrix
    from cobot_casadi.kinematics import build_fk_jac

    ap = argparse.ArgumentParser(prog="python -m bench.prototypes", description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", action="append", help="robot (default: cobot7 and panda)")
    ap.add_argument("--cflags", default="-O2")
    args = ap.parse_args(argv)
    builders = [build_fk_jac, build_mass_matrix, build_gravity, build_inverse_dynamics, build_rnea_link_frames]
    for name in args.robot or ["cobot7", "panda"]:
        robot = resolve_robot(name)
        base = DEFAULT_BUILD_DIR / "prototypes" / robot.name
        libm, outs = count_variant(robot, builders, base / "libm", False, args.cflags.split())
        inline, outs_i = count_variant(robot, builders, base / "inline", True, args.cflags.split())
        # the link-frame τ against today's τ at the same inputs
        q, qd, qdd = (np.random.default_rng(k).uniform(-1.5, 1.5, robot.n) for k in range(3))
        want = np.array(build_inverse_dynamics(robot)(q, qd, qdd)).ravel()
        have = np.array(build_rnea_link_frames(robot)(q, qd, qdd)).ravel()
        print(f"{robot.name}: link-frame τ vs world-axes τ: max rel diff "
              f"{np.max(np.abs(have - want)) / max(1.0, np.max(np.abs(want))):.1e}")
        for suffix in libm:
            d = np.max(np.abs(outs_i[suffix] - outs[suffix])) / max(1.0, np.max(np.abs(outs[suffix])))
            print(f"  {suffix:18s} instructions: libm {libm[suffix]:7,.0f}   inline sincos {inline[suffix]:7,.0f}"
                  f"   (outputs differ by {d:.1e})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
