"""Desired end-effector paths of section 4: the time law of eq. (26), the rectilinear path and the
half-circle, each a data object returning η = [x, y, z, ψ, θ, φ], η̇ and η̈ at time t.

Time law (eq. 26) on the normalised path parameter σ ∈ [0, 1]::

    σ(t) = t/t_f − sin(2π t/t_f)/(2π),   σ̇ = (1 − cos(2π t/t_f))/t_f,   σ̈ = 2π sin(2π t/t_f)/t_f²

(σ̇ = σ̈ = 0 at both ends: the path starts and stops at rest). The RPY angles follow the same
law, η2(t) = η2(0) + σ(t) (η2(t_f) − η2(0)). Outside [0, t_f] the path holds its end points.

Any object with a ``tf`` attribute and ``__call__(t) -> (eta, eta_dot, eta_ddot)`` is a path for
the loop (:mod:`cobot_casadi.loops.ik_loop`); subclass :class:`TaskPath` and write ``position(σ)`` to
add one. Where a path lies is a task's choice (:mod:`cobot_casadi.robot.task`).

>>> from cobot_casadi.robot.shipped import TASKS_DIR
>>> from cobot_casadi.robot.task import load_task
>>> line = paper_path("line", load_task(TASKS_DIR / "cobot7.toml"))
>>> eta, eta_dot, eta_ddot = line(0.0)
>>> eta[:3].tolist(), float(abs(eta_dot).max())
([0.3534, -0.4814, 0.2818], 0.0)
>>> bool(abs(line(line.tf)[0][:3] - [0.2586, -0.3318, 0.2256]).max() < 1e-15)
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..robot.task import Task

# The paper's section-4 end points (m), for reference: the shipped task files place cobot7's paths
# exactly here (a test checks it); a robot's own paths come from its task file (cobot_casadi.robot.task).
PAPER_LINE_A = (0.3534, -0.4814, 0.2818)
PAPER_LINE_B = (0.2586, -0.3318, 0.2256)
# Circular path from A to B with R = 0.133 m; |AB| = 0.26608 = 2R to 3 digits, so the path is the
# half circle with AB as its diameter (R = |AB|/2 = 0.13304 is used exactly).
PAPER_CIRCLE_A = (0.3335, -0.4781, 0.2654)
PAPER_CIRCLE_B = (0.3205, -0.2131, 0.2855)
PAPER_CIRCLE_R = 0.133


@dataclass(frozen=True)
class TimeLaw:
    """σ(t) of eq. (26) normalised to σ(0) = 0, σ(t_f) = 1, with analytic σ̇ and σ̈ (t may be an array).

    >>> [round(float(x), 12) for x in TimeLaw(2.0)(1.0)]
    [0.5, 1.0, 0.0]
    """

    tf: float

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        tc = np.clip(t, 0.0, self.tf)
        inside = (t > 0.0) & (t < self.tf)
        w = 2.0 * math.pi / self.tf
        s = tc / self.tf - np.sin(w * tc) / (2.0 * math.pi)
        sd = np.where(inside, (1.0 - np.cos(w * tc)) / self.tf, 0.0)
        sdd = np.where(inside, w * np.sin(w * tc) / self.tf, 0.0)
        s = np.where(t >= self.tf, 1.0, np.where(t <= 0.0, 0.0, s))
        return s, sd, sdd


@dataclass(frozen=True)
class TaskPath:
    """A position curve p(σ) with RPY η2 interpolated by σ; σ follows eq. (26) over [0, tf]."""

    eta2_start: tuple
    eta2_end: tuple
    tf: float

    def position(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """p(σ), dp/dσ, d²p/dσ² for an array σ of shape (m,): each of shape (m, 3)."""
        raise NotImplementedError

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """η, η̇, η̈ at the times t (array of shape (m,)): each of shape (m, 6)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s, sd, sdd = TimeLaw(self.tf)(t)
        p, dp, ddp = self.position(s)
        e0, e1 = np.asarray(self.eta2_start, dtype=float), np.asarray(self.eta2_end, dtype=float)
        d = e1 - e0
        eta = np.hstack([p, e0 + s[:, None] * d])
        eta_dot = np.hstack([dp * sd[:, None], sd[:, None] * d])
        eta_ddot = np.hstack([ddp * (sd * sd)[:, None] + dp * sdd[:, None], sdd[:, None] * d])
        return eta, eta_dot, eta_ddot

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """η(t), η̇(t), η̈(t), each of length 6 = [x, y, z, ψ, θ, φ]."""
        eta, eta_dot, eta_ddot = self.evaluate([t])
        return eta[0], eta_dot[0], eta_ddot[0]

    def sample(self, n: int = 201) -> np.ndarray:
        """η at n equally spaced times over [0, tf] (rows)."""
        return self.evaluate(np.linspace(0.0, self.tf, n))[0]


@dataclass(frozen=True)
class LinePath(TaskPath):
    """Rectilinear path p(σ) = A + σ (B − A) (section 4, case 2)."""

    A: tuple
    B: tuple

    def position(self, s):
        A, B = np.asarray(self.A, dtype=float), np.asarray(self.B, dtype=float)
        s = s[:, None]
        return A + s * (B - A), np.broadcast_to(B - A, s.shape[:1] + (3,)).copy(), np.zeros(s.shape[:1] + (3,))


@dataclass(frozen=True)
class HalfCirclePath(TaskPath):
    """Half circle with diameter AB from A to B (section 4, case 1) in the plane through AB and
    `bulge`, whose mid-point lies on the `bulge` side: p(σ) = C + cos(πσ) u + sin(πσ) v with
    C = (A + B)/2, u = A − C and v ⟂ u, |v| = |u| = R."""

    A: tuple
    B: tuple
    bulge: tuple = (0.0, 0.0, 1.0)

    def __post_init__(self):
        A, B, b = (np.asarray(x, dtype=float) for x in (self.A, self.B, self.bulge))
        u = A - 0.5 * (A + B)
        R = float(np.linalg.norm(u))
        b_perp = b - (b @ u) / (u @ u) * u if R > 0 else b
        if R < 1e-12 or np.linalg.norm(b_perp) < 1e-9 * np.linalg.norm(b):
            raise ValueError("circle: A and B must differ and bulge must not be parallel to AB")
        object.__setattr__(self, "_C", 0.5 * (A + B))
        object.__setattr__(self, "_u", u)
        object.__setattr__(self, "_v", R * b_perp / np.linalg.norm(b_perp))

    @property
    def radius(self) -> float:
        return float(np.linalg.norm(self._u))

    @property
    def center(self) -> np.ndarray:
        return self._C.copy()

    def position(self, s):
        a = (math.pi * s)[:, None]
        c, sn = np.cos(a), np.sin(a)
        p = self._C + c * self._u + sn * self._v
        dp = math.pi * (-sn * self._u + c * self._v)
        ddp = -(math.pi ** 2) * (c * self._u + sn * self._v)
        return p, dp, ddp


PATHS = {"circle": HalfCirclePath, "line": LinePath}


def paper_path(name: str, task: Task, tf: float | None = None, eta2_start=None, eta2_end=None,
               shift=(0.0, 0.0, 0.0), bulge=None) -> TaskPath:
    """The section-4 path `name` ("circle" or "line") as the task places it; the keywords override
    the task's duration, orientations and (circle) bulge, and `shift` (m) moves both end points."""
    if name not in PATHS:
        raise ValueError(f"unknown path {name!r}; known: {', '.join(sorted(PATHS))}")
    spec = task.path(name)
    d = np.asarray(shift, dtype=float)
    kw = {"A": tuple((np.asarray(spec.A) + d).tolist()), "B": tuple((np.asarray(spec.B) + d).tolist()),
          "eta2_start": tuple(map(float, spec.eta2_start if eta2_start is None else eta2_start)),
          "eta2_end": tuple(map(float, spec.eta2_end if eta2_end is None else eta2_end)),
          "tf": float(spec.tf if tf is None else tf)}
    if name == "circle":
        kw["bulge"] = tuple(map(float, spec.bulge if bulge is None else bulge))
    elif bulge is not None:
        raise ValueError("bulge applies to the circle only")
    return PATHS[name](**kw)
