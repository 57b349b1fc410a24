"""The independent reference of the URDF import: Pinocchio's own URDF parser on the FULL file.

``UrdfReference(urdf, base, tip, locks)`` parses the URDF (text or path) with
``pinocchio.buildModelFromXML`` / ``buildModelFromUrdf``, finds the base -> tip chain in Pinocchio's
joint tree (``model.supports`` of the tip minus that of the base), and locks every other joint with
``pinocchio.buildReducedModel`` at ``locks.get(name, 0.0)`` (an angle or a length; a continuous
joint, Pinocchio's unit (cos, sin) pair, at (cos v, sin v)); joints on the chain named in ``locks``
are locked too; a joint that mimics a locked one (as Pinocchio reads <mimic>) is held at
scaling * value + offset. Pinocchio lumps what the locked joints carry into the remaining bodies itself.

It then evaluates, at OUR joint vector q (an angle for a continuous joint, mapped here to
Pinocchio's (cos q, sin q) with its nq/idx_q bookkeeping), q̇, q̈ and u:

* ``fk(q)``: T, the tip link frame in the BASE link frame (oMbase^-1 oMtip; the base need not be
  Pinocchio's root);
* ``jacobian(q)``: (T, J), J 6 x n, rows [v; ω] at the tip origin in base-link axes
  (LOCAL_WORLD_ALIGNED turned by R_base^T; the base is fixed in Pinocchio's world once the joints
  above it are locked);
* ``mass`` (CRBA, symmetrised), ``gravity`` (computeGeneralizedGravity), ``coriolis``
  (computeCoriolisMatrix), ``nle`` (nonLinearEffects), ``rnea``, ``aba``: all with the model's
  gravity set to (0, 0, -9.81) in the base link frame, i.e. R_base (0, 0, -9.81) in Pinocchio's world;
* ``frame(name, q)``, ``frames(names, q)``: link frames (Pinocchio BODY frames) in the base link frame.

Only Pinocchio's types and algorithms compute these; nothing is shared with cobot_casadi.
:func:`self_check` validates the reference itself, :class:`Stopwatch` / :func:`time_chains` time runs.
"""
from __future__ import annotations

import math
import os
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

try:  # PyPI `pin`; the tests that use this module skip without it (pytest.importorskip)
    import pinocchio as pin
except ImportError:  # pragma: no cover - so that --doctest-modules can still import this file
    pin = None

__all__ = ["UrdfReference", "self_check", "Stopwatch", "time_chains", "example_robot_urdf", "EXAMPLE_ROBOTS"]

GRAVITY_BASE = np.array([0.0, 0.0, -9.81])

# example-robot-data files of the exact tests: (file under robots/, base, tip, locks)
EXAMPLE_ROBOTS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "world", "tool0", {}),
    # the hand and both fingers ride on panda_link8 and are lumped into link 7, the fingers held half
    # open (panda_finger_joint2 mimics panda_finger_joint1: the reference holds it at 0.02 too)
    "panda": ("panda_description/urdf/panda.urdf", "panda_link0", "panda_link8", {"panda_finger_joint1": 0.02}),
}


def example_robot_urdf(relpath: str) -> Path:
    """A URDF of PyPI example-robot-data (under <site-packages>/cmeel.prefix/share/example-robot-data/robots)."""
    import sysconfig

    for key in ("purelib", "platlib"):
        p = Path(sysconfig.get_paths()[key]) / "cmeel.prefix/share/example-robot-data/robots" / relpath
        if p.is_file():
            return p
    raise FileNotFoundError(f"example-robot-data file {relpath} not found (pip install example-robot-data)")


def _kind(jm) -> str:
    """Our joint type of a one-DOF Pinocchio joint model."""
    name = jm.shortname()
    if jm.nq == 2 and jm.nv == 1:
        return "continuous"
    if jm.nq == 1 and jm.nv == 1:
        if "Prismatic" in name or name.startswith("JointModelP"):
            return "prismatic"
        if "Revolute" in name or name.startswith("JointModelR"):
            return "revolute"
    raise ValueError(f"joint model {name} (nq {jm.nq}, nv {jm.nv}) is not revolute/continuous/prismatic")


def _set_joint(q: np.ndarray, jm, value: float) -> None:
    """Write our value of one joint into Pinocchio's configuration vector."""
    if jm.nq == 1:
        q[jm.idx_q] = value
    elif jm.nq == 2 and jm.nv == 1:
        q[jm.idx_q], q[jm.idx_q + 1] = math.cos(value), math.sin(value)
    else:
        raise ValueError(f"cannot set {jm.shortname()} (nq {jm.nq}) from one value")


class UrdfReference:
    """Pinocchio's model of the base -> tip chain of a URDF (see the module docstring)."""

    def __init__(self, urdf: str | Path, base: str, tip: str, locks: dict[str, float] | None = None):
        if pin is None:
            raise ImportError("the URDF reference needs Pinocchio (pip install pin)")
        locks = dict(locks or {})
        if isinstance(urdf, Path) or not str(urdf).lstrip().startswith("<"):
            self.source = str(urdf)
            full, with_mimic = (pin.buildModelFromUrdf(str(urdf), mimic=m) for m in (False, True))
        else:
            self.source = "<urdf text>"
            full, with_mimic = (pin.buildModelFromXML(str(urdf), mimic=m) for m in (False, True))
        self.full = full
        # <mimic> as Pinocchio reads it (mimic=True): joint -> (master, scaling, offset). The model used
        # is built without mimic support, so a mimic joint is a joint of its own, held at
        # scaling * (the master's lock) + offset when the master is held and it is not named in locks.
        self.mimics = {}
        for j, master in zip(with_mimic.mimicking_joints, with_mimic.mimicked_joints):
            jm = with_mimic.joints[j].extract()
            self.mimics[with_mimic.names[j]] = (with_mimic.names[master], float(jm.scaling), float(jm.offset))
        fb, ft = self._body(full, base), self._body(full, tip)
        # tip below base: walking the frame tree up from the tip meets the base
        f = ft
        while f != fb and f != 0:
            f = full.frames[f].parentFrame
        if f != fb:
            raise ValueError(f"{self.source}: tip link {tip!r} is not below base link {base!r}")
        jb, jt = full.frames[fb].parentJoint, full.frames[ft].parentJoint
        support = list(full.supports[jt])
        chain = support[support.index(jb) + 1:]
        unknown = set(locks) - set(full.names)
        if unknown:
            raise ValueError(f"{self.source}: locks name unknown joints {sorted(unknown)}")
        keep = [j for j in chain if full.names[j] not in locks]
        for joint, (master, scaling, offset) in self.mimics.items():
            if full.getJointId(joint) in keep or full.getJointId(master) in keep:
                raise ValueError(f"{self.source}: mimic joint {joint!r} (of {master!r}) on the chain or driven by it")
            locks.setdefault(joint, scaling * float(locks.get(master, 0.0)) + offset)
        locked = [j for j in range(1, full.njoints) if j not in keep]
        qref = pin.neutral(full)
        for j in locked:
            _set_joint(qref, full.joints[j], float(locks.get(full.names[j], 0.0)))
        self.locked_names = [full.names[j] for j in locked]
        self.qref_full = qref
        model = pin.buildReducedModel(full, locked, qref) if locked else full.copy()
        self.model = model
        self.joint_names = [full.names[j] for j in keep]
        self.ids = [model.getJointId(name) for name in self.joint_names]
        self.n = len(self.ids)
        assert model.nv == self.n and model.njoints == self.n + 1, (model.nv, model.njoints, self.n)
        self.kinds = [_kind(model.joints[j]) for j in self.ids]
        self.continuous = np.array([k == "continuous" for k in self.kinds])
        lo, hi = [], []
        for j, kind in zip(self.ids, self.kinds):
            jm = model.joints[j]
            if kind == "continuous":
                lo.append(-np.inf), hi.append(np.inf)
            else:
                lo.append(model.lowerPositionLimit[jm.idx_q]), hi.append(model.upperPositionLimit[jm.idx_q])
        self.q_min, self.q_max = np.array(lo), np.array(hi)
        self.v_index = np.array([model.joints[j].idx_v for j in self.ids], dtype=int)
        self.base_frame, self.tip_frame = self._body(model, base), self._body(model, tip)
        if model.frames[self.base_frame].parentJoint != 0:
            raise AssertionError("the base link must be fixed in Pinocchio's world once the rest is locked")
        self.data = model.createData()
        self._neutral, self._last_q = pin.neutral(model), None
        pin.framesForwardKinematics(model, self.data, pin.neutral(model))
        self.oMbase = self.data.oMf[self.base_frame].copy()  # constant: attached to the universe
        self.R_base = self.oMbase.rotation.copy()
        # gravity (0, 0, -9.81) in the base link frame, expressed in Pinocchio's world
        model.gravity = pin.Motion(self.R_base @ GRAVITY_BASE, np.zeros(3))

    @staticmethod
    def _body(model, link: str) -> int:
        if not model.existFrame(link, pin.FrameType.BODY):
            raise ValueError(f"no link {link!r} in the URDF")
        return model.getFrameId(link, pin.FrameType.BODY)

    # -- our vectors <-> Pinocchio's
    def q_pin(self, q) -> np.ndarray:
        """Pinocchio's configuration of our q: q_i at idx_q, or (cos q_i, sin q_i) for a continuous joint."""
        q = np.asarray(q, dtype=float).reshape(self.n)
        if self._last_q is not None and np.array_equal(q, self._last_q[0]):
            return self._last_q[1].copy()
        out = self._neutral.copy()
        for j, value in zip(self.ids, q):
            _set_joint(out, self.model.joints[j], float(value))
        self._last_q = (q.copy(), out.copy())
        return out

    def v_pin(self, v) -> np.ndarray:
        out = np.zeros(self.model.nv)
        out[self.v_index] = np.asarray(v, dtype=float).reshape(self.n)
        return out

    def _ours(self, x: np.ndarray, matrix: bool = False) -> np.ndarray:
        """A Pinocchio v-space vector (or the rows/columns of a matrix) in our joint order."""
        x = np.array(x, dtype=float)
        if matrix:
            return x.reshape(self.n, self.n)[np.ix_(self.v_index, self.v_index)]
        return x.reshape(self.n)[self.v_index]

    # -- kinematics
    def frame(self, name: str, q) -> np.ndarray:
        return self.frames([name], q)[0]

    def frames(self, names, q) -> list[np.ndarray]:
        """The link frames `names` in the base link frame, from one forward-kinematics pass."""
        pin.framesForwardKinematics(self.model, self.data, self.q_pin(q))
        return [self.oMbase.actInv(self.data.oMf[self._body(self.model, name)]).homogeneous for name in names]

    def fk(self, q) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, self.q_pin(q))
        return (self.oMbase.actInv(self.data.oMf[self.tip_frame])).homogeneous

    def jacobian(self, q) -> tuple[np.ndarray, np.ndarray]:
        qp = self.q_pin(q)
        pin.computeJointJacobians(self.model, self.data, qp)
        pin.updateFramePlacements(self.model, self.data)
        Jw = pin.getFrameJacobian(self.model, self.data, self.tip_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        Jw = np.asarray(Jw).reshape(6, self.model.nv)  # eigenpy hands a 6 x 1 matrix back as a vector
        Rt = self.R_base.T
        J = np.vstack([Rt @ Jw[:3], Rt @ Jw[3:]])[:, self.v_index]
        return self.oMbase.actInv(self.data.oMf[self.tip_frame]).homogeneous, J

    # -- dynamics (gravity in the base link frame)
    def mass(self, q) -> np.ndarray:
        M = np.asarray(pin.crba(self.model, self.data, self.q_pin(q))).reshape(self.n, self.n)
        M = np.triu(M) + np.triu(M, 1).T
        return self._ours(M, matrix=True)

    def gravity(self, q) -> np.ndarray:
        return self._ours(pin.computeGeneralizedGravity(self.model, self.data, self.q_pin(q)))

    def coriolis(self, q, qd) -> np.ndarray:
        C = pin.computeCoriolisMatrix(self.model, self.data, self.q_pin(q), self.v_pin(qd))
        return self._ours(C, matrix=True)

    def nle(self, q, qd) -> np.ndarray:
        return self._ours(pin.nonLinearEffects(self.model, self.data, self.q_pin(q), self.v_pin(qd)))

    def rnea(self, q, qd, qdd) -> np.ndarray:
        return self._ours(pin.rnea(self.model, self.data, self.q_pin(q), self.v_pin(qd), self.v_pin(qdd)))

    def aba(self, q, qd, u) -> np.ndarray:
        return self._ours(pin.aba(self.model, self.data, self.q_pin(q), self.v_pin(qd), self.v_pin(u)))

    # -- seeded states
    def random_states(self, count: int, seed: int, margin: float = 0.05):
        """`count` states (q, q̇, q̈, u): q inside the limits (continuous joints anywhere in (-pi, pi]),
        every |q_i| >= margin (away from the zero configuration, where errors could cancel), q̇ in ±1.5,
        q̈ in ±3, u in ±20 (N m or N)."""
        rng = np.random.default_rng([13, seed])
        out = []
        for _ in range(count):
            q = np.empty(self.n)
            for i in range(self.n):
                lo, hi = (-math.pi, math.pi) if self.continuous[i] else (self.q_min[i], self.q_max[i])
                if not (lo <= -margin or hi >= margin):
                    raise ValueError(f"joint {self.joint_names[i]}: limits [{lo}, {hi}] leave no |q| >= {margin}")
                while True:
                    q[i] = hi - rng.uniform(0.0, hi - lo)  # (lo, hi]: (-pi, pi] for a continuous joint
                    if abs(q[i]) >= margin:
                        break
            out.append((q, rng.uniform(-1.5, 1.5, self.n), rng.uniform(-3.0, 3.0, self.n),
                        rng.uniform(-20.0, 20.0, self.n)))
        return out


def _vee(S: np.ndarray) -> np.ndarray:
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def self_check(ref: UrdfReference, states, h: float = 1e-5) -> dict[str, float]:
    """The reference against itself, worst over `states`, each relative to max(1, |value|):
    ``jacobian_fd`` J vs central differences of T (v = dp/dq_i, ω = vee(dR/dq_i R^T); truncation
    O(h^2) + rounding O(eps/h)), ``coriolis_nle`` C q̇ vs nonLinearEffects - g, ``rnea_split``
    M q̈ + C q̇ + g vs rnea, ``aba_rnea`` aba(rnea(q̈)) vs q̈,
    ``mass_min_eig`` the smallest eigenvalue of M (must be > 0) and ``mass_cond`` the largest
    condition number of M met (what amplifies rounding in forward dynamics)."""
    worst = {"jacobian_fd": 0.0, "coriolis_nle": 0.0, "rnea_split": 0.0, "aba_rnea": 0.0,
             "mass_min_eig": np.inf, "mass_cond": 0.0}

    def rel(a, b):
        return float(np.max(np.abs(a - b), initial=0.0) / max(1.0, float(np.max(np.abs(b), initial=0.0))))

    for q, qd, qdd, _u in states:
        T, J = ref.jacobian(q)
        fd = np.zeros_like(J)
        for i in range(ref.n):
            dq = np.zeros(ref.n)
            dq[i] = h
            Tp, Tm = ref.fk(q + dq), ref.fk(q - dq)
            dT = (Tp - Tm) / (2 * h)
            fd[:3, i] = dT[:3, 3]
            fd[3:, i] = _vee(dT[:3, :3] @ T[:3, :3].T)
        worst["jacobian_fd"] = max(worst["jacobian_fd"], rel(fd, J))
        M, g, C = ref.mass(q), ref.gravity(q), ref.coriolis(q, qd)
        worst["coriolis_nle"] = max(worst["coriolis_nle"], rel(C @ qd, ref.nle(q, qd) - g))
        tau = ref.rnea(q, qd, qdd)
        worst["rnea_split"] = max(worst["rnea_split"], rel(M @ qdd + C @ qd + g, tau))
        worst["aba_rnea"] = max(worst["aba_rnea"], rel(ref.aba(q, qd, tau), qdd))
        eig = np.linalg.eigvalsh(M)
        worst["mass_min_eig"] = min(worst["mass_min_eig"], float(eig[0]))
        worst["mass_cond"] = max(worst["mass_cond"], float(eig[-1] / eig[0]))
    return worst


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the C compiler): load-independent."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


class Stopwatch:
    """Labelled totals of wall-clock and CPU time: ``with sw("reference"): ...``; ``sw.report()``."""

    def __init__(self):
        self.wall: dict[str, float] = {}
        self.cpu: dict[str, float] = {}
        self.start, self.cpu_start = time.perf_counter(), _cpu()

    @contextmanager
    def __call__(self, label: str):
        t, c = time.perf_counter(), _cpu()
        try:
            yield
        finally:
            self.wall[label] = self.wall.get(label, 0.0) + time.perf_counter() - t
            self.cpu[label] = self.cpu.get(label, 0.0) + _cpu() - c

    def report(self) -> str:
        parts = ", ".join(f"{k} {v:.1f}/{self.cpu[k]:.1f}" for k, v in sorted(self.wall.items(), key=lambda kv: -kv[1]))
        return (f"{time.perf_counter() - self.start:.1f} s wall, {_cpu() - self.cpu_start:.1f} s CPU "
                f"(wall/CPU s: {parts}; load average {os.getloadavg()[0]:.1f})")


def time_chains(check, seeds) -> dict[int, float]:
    """Seconds `check(seed)` takes for each seed (e.g. the body of the exact test, to budget the suite):
    ``time_chains(lambda s: test_random_chain_exact(s), range(50))``."""
    out = {}
    for s in seeds:
        t = time.perf_counter()
        check(s)
        out[s] = time.perf_counter() - t
    return out
