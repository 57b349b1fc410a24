"""The URDF import is exact against Pinocchio's own URDF parser (issue 13).

For the UR5 (world -> tool0) and the Panda (panda_link0 -> panda_link8, hand and fingers lumped) of
PyPI example-robot-data and for the random chains of tests/urdf_random.py (seeds 0..49):
``load_urdf(path, base, tip, locks)`` then our model, against tests/pinocchio_urdf.py on the FULL
file (Pinocchio parses it, buildReducedModel locks every joint off the base -> tip chain), at 100
seeded states (q inside the limits, every |q_i| >= 0.05; q̇, q̈, u random): T, J, M, g, C, τ, forward
dynamics and every named link frame Pinocchio also has, each to its TOL_URDF_EXACT entry, relative to
max(1, |value|). Skipped until cobot_casadi.robot.urdf_import.load_urdf exists.

Backends, to keep this file near a minute on a loaded 2-core machine: the compiled C for two one-joint
chains (C_SEEDS; compiling the C of all registered functions costs ~6 s CPU for one joint, ~14 s for
three, ~10 s wall for seven on an idle machine), the full ``Model(robot, "casadi")`` for the UR5, the
Panda and FULL_MODEL_SEEDS, and for the other chains the same CasADi Functions (the registry builders
Model(robot, "casadi") wraps) restricted to the seven compared and evaluated once over all states with
``Function.map`` (building all 19 registered functions, IK and RK4 plant included, costs ~3x as much).
The summary after the module prints the worst error per quantity and the wall/CPU time per phase.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import show_after_the_tests
from urdf_random import N_RANDOM_CHAINS, random_chain_urdf

pin = pytest.importorskip("pinocchio")
from pinocchio_urdf import EXAMPLE_ROBOTS, Stopwatch, UrdfReference, example_robot_urdf  # noqa: E402

pytestmark = pytest.mark.pinocchio

# Both sides evaluate the same rigid-body model in double precision from the same decimal strings
# (parsed to the same doubles); they differ only in the order of operations: ~1e-16 relative per
# operation, grown over up to 10 composed joints (~1e-14 measured for T, J, M, g, C, τ) and, for forward
# dynamics, by the condition number of M (up to ~6e4 on these chains), while any modelling difference
# (a dropped or mis-lumped 0.1 kg body, an axis sign, an rpy order, an inertia not rotated into link
# axes, gravity in the wrong frame) shows at 1e-6 or more. Deterministic (fixed files, seeded chains and
# states): per quantity ~50-100x the measured worst over UR5, Panda and chains 0..49 (issue #12).
TOL_URDF_EXACT = {
    "T": 5e-13,  # measured 4.3e-15 (chain 37)
    "J": 5e-13,  # measured 5.4e-15 (chain 37)
    "M": 5e-13,  # measured 2.6e-15 (chain 37)
    "g": 1e-12,  # measured 2.5e-14 (chain 21)
    "C": 1e-12,  # measured 1.3e-14 (chain 47; 1.5e-14, chain 16, with the world-axes C)
    "tau": 1e-12,  # measured 2.0e-14 (chain 12)
    "qdd": 2e-12,  # measured 4.5e-14 (chain 28): cond(M) carried
    "frames": 1e-11,  # measured 2.1e-13 (ur5: every named frame, tool0 and the world included)
}
N_STATES = 100
# the compiled C backend: two one-joint chains, the base below the root through a fixed joint (10) and
# through a locked revolute mount (20); the C of every registered function (IK and RK4 plant included)
# costs ~6 s CPU to compile even for one joint, ~14 s for three
C_SEEDS = (10, 20)
FULL_MODEL_SEEDS = (1, 12)  # n = 2, 3: Model(robot, "casadi") itself
QUANTITIES = ("T", "J", "M", "g", "C", "tau", "qdd", "frames")
COMPARED = ("fk_jac", "fk_frames", "mass", "gravity", "coriolis", "inverse_dynamics", "forward_dynamics")

WORST = {q: (0.0, "") for q in QUANTITIES}
CLOCK = Stopwatch()


@pytest.fixture(scope="module")
def load_urdf():
    mod = pytest.importorskip("cobot_casadi.robot.urdf_import")
    if not hasattr(mod, "load_urdf"):
        pytest.skip("cobot_casadi.robot.urdf_import.load_urdf not implemented yet")
    return mod.load_urdf


@pytest.fixture(scope="module", autouse=True)
def _summary(request):
    """After the module: the worst error per quantity over every robot, and the time taken."""
    CLOCK.__init__()  # from the module's first test, not from collection
    yield
    if not any(w for w, _ in WORST.values()):
        return
    lines = [f"URDF exact vs Pinocchio, worst relative error over {N_STATES} states each:"]
    lines += [f"  {q:6s} {w:.2e}  (tolerance {TOL_URDF_EXACT[q]:.0e}; {where})" for q, (w, where) in WORST.items()]
    lines.append(f"  time: {CLOCK.report()}")
    show_after_the_tests(request.config, "\n".join(lines))  # shown without -s too, also under pytest -n


def _rel(ours, ref) -> float:
    ref = np.asarray(ref, dtype=float)
    ours = np.asarray(ours, dtype=float).reshape(ref.shape)  # 1-joint results come back as vectors
    return float(np.max(np.abs(ours - ref)) / max(1.0, float(np.max(np.abs(ref)))))


def _ours_by_call(model, states):
    """Our values through the Model API, one call per state and function."""
    out = []
    for q, qd, qdd, u in states:
        T, J = model.fk_jac(q)
        out.append({"T": T, "J": J, "frames": model.fk_frames(q), "M": model.mass(q), "g": model.gravity(q),
                    "C": model.coriolis(q, qd), "tau": model.inverse_dynamics(q, qd, qdd),
                    "qdd": model.forward_dynamics(q, qd, u)})
    return out


def _ours_by_map(functions: dict, states):
    """Our values from the CasADi Functions, each evaluated once over all states (Function.map)."""
    k = len(states)
    cols = [np.column_stack([s[i] for s in states]) for i in range(4)]  # q, qd, qdd, u: n x k each
    args = {"fk_jac": cols[:1], "fk_frames": cols[:1], "mass": cols[:1], "gravity": cols[:1],
            "coriolis": cols[:2], "inverse_dynamics": cols[:3], "forward_dynamics": [cols[0], cols[1], cols[3]]}
    res = {}
    for suffix, f in functions.items():
        r = f.map(k)(*args[suffix])
        res[suffix] = [np.array(x) for x in (r if isinstance(r, tuple) else (r,))]

    def part(a, i):
        w = a.shape[1] // k
        return a[:, i * w:(i + 1) * w]

    return [{"T": part(res["fk_jac"][0], i), "J": part(res["fk_jac"][1], i), "frames": part(res["fk_frames"][0], i),
             "M": part(res["mass"][0], i), "g": part(res["gravity"][0], i), "C": part(res["coriolis"][0], i),
             "tau": part(res["inverse_dynamics"][0], i), "qdd": part(res["forward_dynamics"][0], i)}
            for i in range(k)]


def _casadi_functions(robot) -> dict:
    from cobot_casadi.symbolic.registry import FUNCTIONS

    return {s: b(robot) for s, b in FUNCTIONS if s in COMPARED}


def _check(label: str, robot, ours, ref: UrdfReference, states) -> dict[str, float]:
    """Every quantity, worst over the states; the structure (names, types, limits) first."""
    assert robot.n == ref.n, (robot.n, ref.n)
    assert [j.name for j in robot.joints] == ref.joint_names
    assert [j.type for j in robot.joints] == ref.kinds
    assert np.array_equal(robot.q_min, ref.q_min) and np.array_equal(robot.q_max, ref.q_max)
    names = [f.name for f in getattr(robot, "frames", ())]
    shared = [(i, name) for i, name in enumerate(names) if ref.model.existFrame(name, pin.FrameType.BODY)]
    worst = dict.fromkeys(QUANTITIES, 0.0)
    for (q, qd, qdd, u), o in zip(states, ours):
        T, J = ref.jacobian(q)
        pairs = {"T": (o["T"], T), "J": (o["J"], J), "M": (o["M"], ref.mass(q)), "g": (o["g"], ref.gravity(q)),
                 "C": (o["C"], ref.coriolis(q, qd)), "tau": (o["tau"], ref.rnea(q, qd, qdd)),
                 "qdd": (o["qdd"], ref.aba(q, qd, u))}
        for key, (a, b) in pairs.items():
            worst[key] = max(worst[key], _rel(a, b))
        frames = np.asarray(o["frames"]).reshape(4, -1)
        assert frames.shape[1] == 4 * (len(names) + 1), (frames.shape, len(names))
        worst["frames"] = max(worst["frames"], _rel(frames[:, -4:], T))  # the tool comes last
        for (i, _), F in zip(shared, ref.frames([name for _, name in shared], q)):
            worst["frames"] = max(worst["frames"], _rel(frames[:, 4 * i:4 * i + 4], F))
    for key, w in worst.items():
        if w >= WORST[key][0]:
            WORST[key] = (w, label)
    print(f"{label}: n {ref.n}, {len(shared)} named frames, worst " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    return worst


def _run(label, load_urdf, path, base, tip, locks, backend, seed):
    from cobot_casadi.runtime import Model

    with CLOCK("load_urdf"):
        robot = load_urdf(path, base=base, tip=tip, locks=locks)
    with CLOCK("reference"):
        ref = UrdfReference(path, base, tip, locks)
        states = ref.random_states(N_STATES, seed=2024 + seed)
    with CLOCK(f"model {backend}"):
        if backend == "casadi-map":
            functions = _casadi_functions(robot)
        else:
            model = Model(robot, backend)
    with CLOCK(f"evaluate {backend}"):
        ours = _ours_by_map(functions, states) if backend == "casadi-map" else _ours_by_call(model, states)
    with CLOCK("compare"):
        worst = _check(label, robot, ours, ref, states)
    bad = {k: f"{v:.2e} > {TOL_URDF_EXACT[k]:.0e}" for k, v in worst.items() if not v <= TOL_URDF_EXACT[k]}
    assert not bad, f"{label}: beyond the tolerance: {bad}"


@pytest.mark.parametrize("name,backend", [("ur5", "casadi"), ("panda", "casadi")])
def test_example_robot_exact(load_urdf, name, backend):
    rel, base, tip, locks = EXAMPLE_ROBOTS[name]
    _run(f"{name} ({backend})", load_urdf, example_robot_urdf(rel), base, tip, locks, backend, seed=0)


def _backend(seed: int) -> str:
    return "c" if seed in C_SEEDS else ("casadi" if seed in FULL_MODEL_SEEDS else "casadi-map")


def check_random_chain(load_urdf, seed: int, directory) -> None:
    """The exact comparison of random chain `seed` (its URDF written into `directory`). Plain, so the
    time of the whole set can be taken outside pytest:
    ``pinocchio_urdf.time_chains(lambda s: check_random_chain(load_urdf, s, tmpdir), range(50))``."""
    text, base, tip, info = random_chain_urdf(seed)
    path = Path(directory) / f"random_chain_{seed}.urdf"
    path.write_text(text)
    _run(f"chain {seed} ({_backend(seed)})", load_urdf, path, base, tip, info["locks"], _backend(seed), seed)


@pytest.mark.parametrize("seed", range(N_RANDOM_CHAINS))
def test_random_chain_exact(load_urdf, tmp_path, seed):
    check_random_chain(load_urdf, seed, tmp_path)
