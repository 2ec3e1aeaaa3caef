"""Exact running maxima of reconstructed ROM fields, without full reconstruction per step.

A POD field is affine in the reduced coordinates, ``T_p(a) = T̄_p + R_p·a`` over nodes p.
Its maximum changes slowly, and only a few nodes can hold it. :class:`AffineMax` keeps,
per batch member, the full field ``T⁰`` at an anchor state ``a⁰`` and the candidate set

    C = {p : T⁰_p ≥ max T⁰ − 2 ρ c_max},   c_p = ‖R_p‖₂,  c_max = max_p c_p.

While ``‖a − a⁰‖₂ ≤ ρ`` the maximum lies in C: for p ∉ C,
``T_p(a) ≤ T⁰_p + c_p ρ < max T⁰ − ρ c_max ≤ T_{p*}(a)`` with p* the anchor's argmax (by
Cauchy–Schwarz). Beyond ρ the member is re-anchored with one full reconstruction. The
result is the exact maximum (the same node values as a full reconstruction, to round-off)
at the cost of |C| dot products instead of n_nodes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["AffineMax"]

Array = NDArray[np.float64]


class AffineMax:
    """``max_p (mean_p + R_p·a)`` for batches of ``a`` (N, r) [field units, e.g. K].

    Parameters
    ----------
    mean : (n_nodes,) field at a = 0.
    R : (n_nodes, r) reduced-coordinate map.
    margin : 2 ρ c_max, the band below the anchor maximum that stays a candidate [field
        units]; larger means fewer re-anchorings and more candidates. > 0.
    """

    def __init__(self, mean: Array, R: Array, margin: float = 4.0):
        mean = np.ascontiguousarray(mean, dtype=float)
        R = np.ascontiguousarray(R, dtype=float)
        if R.ndim != 2 or mean.shape != (R.shape[0],):
            raise ValueError(f"mean {mean.shape} and R {R.shape} must be (n,) and (n, r)")
        if not (np.isfinite(margin) and margin > 0):
            raise ValueError(f"margin = {margin!r} must be a positive number")
        self.mean, self.R = mean, R
        c_max = float(np.max(np.linalg.norm(R, axis=1))) if R.size else 0.0
        self.margin = float(margin)
        self.rho = np.inf if c_max == 0.0 else self.margin / (2.0 * c_max)
        self._a0: Array | None = None
        self._cand: list[NDArray[np.int64]] = []
        self._idx: NDArray[np.int64] | None = None
        self._Rc: Array = np.zeros((0, 0, R.shape[1]))
        self._mc: Array = np.zeros((0, 0))

    def _anchor(self, a: Array, i: int) -> None:
        T0 = self.mean + np.einsum("k,pk->p", a[i], self.R)
        self._a0[i] = a[i]
        top = np.max(T0) if np.all(np.isfinite(T0)) else np.inf
        self._cand[i] = (np.flatnonzero(T0 >= top - self.margin) if np.isfinite(top)
                         else np.arange(T0.size))

    def __call__(self, a: Array) -> Array:
        """Maxima (N,) for the reduced states ``a`` (N, r); NaN where ``a`` is not finite."""
        a = np.asarray(a, dtype=float)
        N = a.shape[0]
        if self._a0 is None or self._a0.shape != a.shape:
            self._a0 = np.full(a.shape, np.inf)
            self._cand = [np.zeros(1, dtype=np.int64)] * N
            self._idx = None
        far = ~(np.linalg.norm(a - self._a0, axis=1) <= self.rho)
        if self._idx is None or self._idx.shape[0] != N:
            far[:] = True
            self._idx = np.zeros((N, 1), dtype=np.int64)
        rows = np.flatnonzero(far)
        for i in rows:
            self._anchor(a, i)
        if rows.size:
            width = max(c.size for c in self._cand)
            if width != self._idx.shape[1]:  # the widest set changed: rebuild every row
                self._idx = np.zeros((N, width), dtype=np.int64)
                rows = np.arange(N)
            for i in rows:  # a member's padding repeats its own candidate: same maximum
                c = self._cand[i]
                self._idx[i, :c.size] = c
                self._idx[i, c.size:] = c[0]
            self._Rc = self.R[self._idx]
            self._mc = self.mean[self._idx]
        return np.max(self._mc + np.einsum("nk,nck->nc", a, self._Rc), axis=1)
