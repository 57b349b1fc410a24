"""Prototype (not adopted): tool pose and geometric Jacobian (eqs. 1-7) with signs folded into the
column algebra, and the Jacobian's p − o_i accumulated inward from the tool.

World rotation columns are carried with a sign (a DH table's or URDF's right-angle placements are
signed permutations, so R_(i-1) R0 costs nothing and flips no entry); r_i = p − o_i is summed from
the tool inward (r_(i-1) = r_i + R_(i-1) p_i, no subtraction); the last joint's linear column is
R_n (e_z × t) from the tool offset t (zero when t is along the axis; this part is adopted in
:func:`cobot_casadi.symbolic.kinematics.geometric_jacobian`).

Measured (gcc -O3, callgrind, this folder's _count.py), instructions per call cobot7 / panda:
builder as committed 1,125 / 1,116; this prototype 1,126 / 1,112 (forward) and 1,121 / 1,126
(backward) with 6 to 12 fewer operations: no gain. The same expressions with the outputs in the
order (J, T) give 1,069-1,082 / 1,043-1,062: the evaluation order CasADi derives from the output
order (depth first from output 0) decides the register spills, worth 5-7 %, more than the operations.
Prints old/new instructions per call and the max deviation from the registered function."""
from __future__ import annotations

import sys
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from cobot_casadi.robot import load_robot  # noqa: E402
from cobot_casadi.symbolic import kinematics  # noqa: E402
from cobot_casadi.symbolic.dynamics import _add, _mul, _sub  # noqa: E402
from cobot_casadi.symbolic.kinematics import dense_function  # noqa: E402


class Col:
    """A world vector as sign · entries (sign ±1), so that a flipped column costs nothing."""

    def __init__(self, v, sign=1.0):
        self.v, self.sign = list(v), sign

    def value(self):
        return [x if self.sign > 0 else _mul(-1.0, x) for x in self.v]


def combo(terms):
    """Σ coef·Col with float coefficients: returns a Col (one term: no arithmetic)."""
    terms = [(a, col) for a, col in terms if a != 0.0]
    if not terms:
        return Col([0.0] * 3)
    if len(terms) == 1:
        a, col = terms[0]
        if abs(a) == 1.0:
            return Col(col.v, col.sign * a)
    a0, c0 = terms[0]
    s0 = np.sign(a0) * c0.sign  # the result's sign: the first term's
    out = []
    for r in range(3):
        acc = 0.0
        for a, col in terms:
            t = _mul(abs(a), col.v[r])
            acc = _add(acc, t) if np.sign(a) * col.sign == s0 else _sub(acc, t)
        out.append(acc)
    return Col(out, s0)


def rz_cols(X: Col, Y: Col, c, s):
    """(x, y) = (c X + s Y, c Y − s X) as signed columns (the chain's entry as the first operand,
    so that the expression graph is evaluated along the chain before the joint's sin/cos). A
    difference is stored with sign +1 (swapping its operands flips it for free)."""
    def diff(u, v, sign):  # sign · (u − v) with u, v lists of products
        if sign > 0:
            return Col([_sub(a, b) for a, b in zip(u, v)], 1.0)
        return Col([_sub(b, a) for a, b in zip(u, v)], 1.0)
    aX = [_mul(a, c) for a in X.v]
    bYs = [_mul(b, s) for b in Y.v]
    bYc = [_mul(b, c) for b in Y.v]
    aXs = [_mul(a, s) for a in X.v]
    if X.sign == Y.sign:
        x = Col([_add(u, v) for u, v in zip(aX, bYs)], X.sign)
        y = diff(bYc, aXs, Y.sign)
    else:
        x = diff(aX, bYs, X.sign)
        y = Col([_add(u, v) for u, v in zip(bYc, aXs)], Y.sign)
    return x, y


def add_col(o: list, col: Col, scale: float):
    """o + scale·col."""
    return [(_add if scale * col.sign > 0 else _sub)(a, _mul(abs(scale), b)) for a, b in zip(o, col.v)]


def cross_signed(z: Col, r: list) -> list:
    """z × r with z's sign folded into the subtraction's order."""
    a, b = z.v, r
    if z.sign > 0:
        return [_sub(_mul(a[1], b[2]), _mul(a[2], b[1])), _sub(_mul(a[2], b[0]), _mul(a[0], b[2])),
                _sub(_mul(a[0], b[1]), _mul(a[1], b[0]))]
    return [_sub(_mul(a[2], b[1]), _mul(a[1], b[2])), _sub(_mul(a[0], b[2]), _mul(a[2], b[0])),
            _sub(_mul(a[1], b[0]), _mul(a[0], b[1]))]


def fk_jac_fast(robot, q, backward=True):
    base = np.asarray(robot.base.matrix, dtype=float)
    cols = [Col([float(x) for x in base[:3, k]]) for k in range(3)]
    o = [float(x) for x in base[:3, 3]]
    axes, points, steps = [], [], []  # steps[i]: o_(i+1) − o_i = R_i p_(i+1), world axes
    o_first = None
    for i, b in enumerate(robot.bodies):
        R0, p0 = np.asarray(b.R, float), np.asarray(b.p, float)
        delta = [0.0] * 3
        for k in range(3):
            if p0[k] != 0.0:
                delta = add_col(delta, cols[k], float(p0[k]))
        if i == 0:
            o_first = [_add(a, d) for a, d in zip(o, delta)]
        else:
            steps.append(delta)
        o = [_add(a, d) for a, d in zip(o, delta)]
        placed = [combo([(float(R0[k, j]), cols[k]) for k in range(3)]) for j in range(3)]
        if b.prismatic:
            raise NotImplementedError("prismatic in the prototype")
        c, s = ca.cos(q[i]), ca.sin(q[i])
        x, y = rz_cols(placed[0], placed[1], c, s)
        cols = [x, y, placed[2]]
        axes.append(cols[2])
        points.append(o)
    Tt = np.asarray(robot.tool_in_body, dtype=float)
    t = Tt[:3, 3]
    n = robot.n
    r_last = [0.0] * 3
    for k in range(3):
        if t[k] != 0.0:
            r_last = add_col(r_last, cols[k], float(t[k]))
    if backward:  # r_i = p − o_i accumulated from the tool inward; p = o_1 + r_1
        rs = [None] * n
        rs[n - 1] = r_last
        for i in reversed(range(n - 1)):
            rs[i] = [_add(a, d) for a, d in zip(rs[i + 1], steps[i])]
        p = [_add(a, d) for a, d in zip(o_first, rs[0])]
    else:
        p = [_add(a, d) for a, d in zip(o, r_last)]
        rs = [[_sub(a, b) for a, b in zip(p, points[i])] for i in range(n)]
    tool_cols = [combo([(float(Tt[k, j]), cols[k]) for k in range(3)]) for j in range(3)]
    Jv, Jw = [], []
    for i in range(n):
        if i == n - 1:
            # z_n × (p − o_n) = R_n (e_z × t) = t_x y_n − t_y x_n
            v = [0.0] * 3
            if t[0] != 0.0:
                v = add_col(v, cols[1], float(t[0]))
            if t[1] != 0.0:
                v = add_col(v, cols[0], -float(t[1]))
        else:
            v = cross_signed(axes[i], rs[i])
        Jv.append(v)
        Jw.append(axes[i].value())
    R = [c.value() for c in tool_cols]
    T = ca.SX.zeros(4, 4)
    for r_ in range(3):
        for k in range(3):
            T[r_, k] = R[k][r_]
        T[r_, 3] = p[r_]
    T[3, 3] = 1.0
    J = ca.SX.zeros(6, n)
    for i in range(n):
        for r_ in range(3):
            J[r_, i] = Jv[i][r_]
            J[3 + r_, i] = Jw[i][r_]
    return T, J


def main():
    from _count import count, ops
    for name in ("cobot7", "panda"):
        r = load_robot(name)
        q = ca.SX.sym("q", r.n)
        old = kinematics.build_fk_jac(r)
        print(name, "registered builder", count(r, old), ops(old), flush=True)
        for backward in (False, True):
            T, J = fk_jac_fast(r, q, backward)
            new = dense_function(f"{name}_fk_jac", {"q": q}, {"T": T, "J": J})
            rng = np.random.default_rng(0)
            err = 0.0
            for _ in range(50):
                qq = r.random_q(rng)
                for A, B in zip(old(qq), new(qq)):
                    err = max(err, np.abs(np.asarray(A) - np.asarray(B)).max())
            print(name, "prototype", "backward" if backward else "forward", count(r, new), ops(new),
                  "max |new − old|", err, flush=True)
            swapped = dense_function(f"{name}_fk_jac", {"q": q}, {"J": J, "T": T})
            print(name, "  same, outputs ordered (J, T)", count(r, swapped), flush=True)


if __name__ == "__main__":
    main()
