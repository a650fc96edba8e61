"""Dot products whose floating-point order is fixed by this code, not by the CPU.

BLAS (``@``, ``np.dot``, ``np.matmul``, ``np.einsum``, ``np.linalg.norm``) picks its
kernel at run time from the CPU (OpenBLAS: ``OPENBLAS_CORETYPE``), and each kernel adds
the products in its own order (2, 4 or 8 partial sums), so the last bit of a dot
product depends on the machine. Most of the planner's decisions are exact ties (two
paths through the same done-sets), broken by candidate order only while their costs
are bit-equal, so one ulp picks the robot's step, and one ulp changes a CDP table's
bytes. Every sum of products on a decision or artifact path goes through
:func:`dot` or :func:`row_dots` instead: the products are elementwise (one correctly
rounded IEEE multiplication each, on every CPU) and are added strictly left to right
(``np.add.accumulate``: each partial sum is an output, so no kernel can reorder
it).

What stays CPU-independent around these: ``+ - * /`` and ``sqrt`` elementwise (correctly
rounded), ``np.sort``, and numpy's own ``sum`` (pairwise, with its order fixed in numpy's
C source, not dispatched by CPU). Transcendental functions (``np.log2``, ``np.exp``)
are not correctly rounded and numpy has SIMD variants of some of them; no CDP
table or TV-based M uses one (see ``tests/test_determinism.py``).
"""

from __future__ import annotations

import numpy as np

_accumulate = np.add.accumulate  # np.cumsum without its wrapper (dot runs per leaf)


def dot(a: np.ndarray, b: np.ndarray) -> float:
    """sum_i a_i b_i for two float vectors, the products added left to right (the same
    bits on every CPU; about 1.3x the time of ``a @ b`` on 30 goals)."""
    prod = a * b
    return float(_accumulate(prod)[-1]) if prod.size else 0.0


def row_dots(m: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``[dot(row, w) for row in m]`` for a 2-D ``m``, vectorised, with the same bits."""
    prod = m * w[None, :]
    if not prod.shape[1]:
        return np.zeros(prod.shape[0])
    return _accumulate(prod, axis=1)[:, -1]
