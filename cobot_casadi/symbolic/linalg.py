"""Small dense linear algebra written out in CasADi SX, so that it generates plain C.

CasADi's SX ``solve`` and the ``symbolicqr`` linear solver do not generate plain C (MX
``symbolicqr`` emits an ``#error`` when code-generated); a Cholesky factorisation of a symmetric positive definite matrix unrolled
in SX is, and it never forms an inverse.

>>> import casadi as ca, numpy as np
>>> A = ca.SX.sym("A", 2, 2); b = ca.SX.sym("b", 2)
>>> f = ca.Function("f", [A, b], [cholesky_solve(A, b)])
>>> np.round(np.array(f(np.array([[4.0, 2.0], [2.0, 3.0]]), [2.0, 1.0])).ravel(), 12).tolist()
[0.5, 0.0]
"""
from __future__ import annotations

import casadi as ca


def cholesky(A: ca.SX, floor: float | None = None) -> list[list]:
    """Lower-triangular L with A = L Lᵀ (A symmetric positive definite; only its lower half is read).

    Pivots below `floor` are replaced by it (a comparison, no libm call): used where A may be
    singular and only a finite determinant estimate is wanted. One division per column.
    """
    n = A.size1()
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s = s - L[j][k] * L[j][k]
        if floor is not None:
            s = ca.if_else(s > floor, s, floor)
        L[j][j] = ca.sqrt(s)
        inv = 1.0 / L[j][j]
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s = s - L[i][k] * L[j][k]
            L[i][j] = s * inv
    return L


def cholesky_solve_factored(L: list[list], b: ca.SX) -> ca.SX:
    """x with L Lᵀ x = b, by forward then backward substitution; b may have several columns."""
    n = len(L)
    cols = []
    for c in range(b.size2()):
        y = [None] * n
        for i in range(n):
            s = b[i, c]
            for k in range(i):
                s = s - L[i][k] * y[k]
            y[i] = s / L[i][i]
        x = [None] * n
        for i in reversed(range(n)):
            s = y[i]
            for k in range(i + 1, n):
                s = s - L[k][i] * x[k]
            x[i] = s / L[i][i]
        cols.append(ca.vertcat(*x))
    return ca.horzcat(*cols)


def symmetric_from_upper(A: ca.SX) -> ca.SX:
    """A 3 x 3 symmetric SX matrix from A's upper triangle (6 distinct entries)."""
    out = ca.SX.zeros(3, 3)
    for r in range(3):
        for c in range(r, 3):
            out[r, c] = A[r, c]
            out[c, r] = A[r, c]
    return out


def cholesky_solve(A: ca.SX, b: ca.SX) -> ca.SX:
    """A⁻¹ b for symmetric positive definite A, without forming A⁻¹."""
    return cholesky_solve_factored(cholesky(A), b)


def inverse_from_cholesky(L: list[list]) -> ca.SX:
    """A⁻¹ = L⁻ᵀ L⁻¹ from the Cholesky factor L of A (symmetric: each entry once): W = L⁻¹ by
    forward substitution on the unit columns (lower triangular), then (A⁻¹)_ij = Σ_(k ≥ max(i, j))
    W_ki W_kj (for the forward-dynamics derivatives, measured 10,632 -> 10,285 instructions on
    cobot7 at -O3 against n solves with the unit columns)."""
    n = len(L)
    W = [[None] * n for _ in range(n)]
    for j in range(n):
        W[j][j] = 1.0 / L[j][j]
    for j in range(n):
        for i in range(j + 1, n):
            s = L[i][j] * W[j][j]
            for k in range(j + 1, i):
                s = s + L[i][k] * W[k][j]
            W[i][j] = -s * W[i][i]
    out = ca.SX.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            s = W[j][i] * W[j][j]
            for k in range(j + 1, n):
                s = s + W[k][i] * W[k][j]
            out[i, j] = s
            out[j, i] = s
    return out
