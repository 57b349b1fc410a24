"""Matrix products and norms that give the same bits on every machine.

NumPy's ``@``, ``dot`` and ``linalg.norm`` hand float64 work to OpenBLAS, which picks its kernel
for the CPU at run time (``OPENBLAS_CORETYPE``: Haswell, SkylakeX, ...). The kernels sum in
different orders and with or without fused multiply-add, so the last bit of a product can differ
between two machines: measured on cobot7, the SkylakeX kernel turns the centre-of-mass term
0.01906 of ``cobot7_computed_torque.c`` into 0.019059999999999997. The robot model's constants
(link placements, centres of mass, inertia tensors) are printed into the generated C to the last
bit, so every product on their way goes through here: plain Python floats, each entry the
left-to-right sum of its products, no fused multiply-add, whatever the CPU.

>>> matmul([[1.0, 2.0], [3.0, 4.0]], [5.0, 6.0]).tolist()
[17.0, 39.0]
>>> matmul([0.1, 0.2, 0.3], [0.4, 0.5, 0.6]) == (0.1 * 0.4 + 0.2 * 0.5) + 0.3 * 0.6
True
>>> norm([3.0, 4.0])
5.0
"""
from __future__ import annotations

import math

import numpy as np


def _dot(a, b) -> float:
    total = 0.0
    for x, y in zip(a, b):
        total += x * y
    return total


def matmul(a, b):
    """``a @ b`` for vectors and matrices (NumPy's shapes rules for 1-D and 2-D operands), summed
    in a fixed order: a float for two vectors, else an array."""
    A, B = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if A.ndim not in (1, 2) or B.ndim not in (1, 2):
        raise ValueError(f"matmul of {A.ndim}-D and {B.ndim}-D operands: only vectors and matrices")
    if A.shape[-1] != B.shape[0]:
        raise ValueError(f"matmul of shapes {A.shape} and {B.shape}: inner dimensions differ")
    rows = A.tolist() if A.ndim == 2 else [A.tolist()]
    cols = B.T.tolist() if B.ndim == 2 else [B.tolist()]
    out = np.array([[_dot(r, c) for c in cols] for r in rows])
    if A.ndim == 1 and B.ndim == 1:
        return float(out[0, 0])
    if A.ndim == 1:
        return out[0]
    if B.ndim == 1:
        return out[:, 0]
    return out


def norm(v) -> float:
    """The Euclidean length of a vector: √(Σ vᵢ²), summed in a fixed order."""
    x = np.asarray(v, dtype=float).ravel().tolist()
    return math.sqrt(_dot(x, x))
