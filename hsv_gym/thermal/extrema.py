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

__all__ = ["AffineMax", "AffineMaxima"]

Array = NDArray[np.float64]


class AffineMaxima:
    """Maxima of several affine fields ``max_p (mean_f,p + R_f,p·a)`` for batches of ``a``
    (N, r), all fields in one gather (returns (N, F)) [field units, e.g. K].

    Parameters
    ----------
    fields : sequence of (mean (n_f,), R (n_f, r)) pairs, one per field (same r).
    margin : 2 ρ c_max, the band below each anchor maximum that stays a candidate [field
        units]; the radius ρ is the smallest over the fields. > 0.
    """

    def __init__(self, fields, margin: float = 4.0):
        fields = [(np.ascontiguousarray(m, dtype=float), np.ascontiguousarray(R, dtype=float))
                  for m, R in fields]
        if not fields:
            raise ValueError("fields must hold at least one (mean, R) pair")
        r = fields[0][1].shape[1] if fields[0][1].ndim == 2 else -1
        for j, (m, R) in enumerate(fields):
            if R.ndim != 2 or m.shape != (R.shape[0],) or R.shape[1] != r or m.size == 0:
                raise ValueError(f"fields[{j}]: mean {m.shape} and R {R.shape} must be (n,) "
                                 f"and (n, {r}) with n >= 1")
        if not (np.isfinite(margin) and margin > 0):
            raise ValueError(f"margin = {margin!r} must be a positive number")
        self.margin = float(margin)
        self.mean = np.concatenate([m for m, _ in fields])
        self.R = np.concatenate([R for _, R in fields])
        sizes = [m.size for m, _ in fields]
        self._bounds = np.concatenate([[0], np.cumsum(sizes)])
        c_max = max(float(np.max(np.linalg.norm(R, axis=1))) for _, R in fields)
        self.rho = np.inf if c_max == 0.0 else self.margin / (2.0 * c_max)
        self.n_fields = len(fields)
        self._a0: Array | None = None
        self._cand: list[list[NDArray[np.int64]]] = []
        self._idx: NDArray[np.int64] | None = None
        self._Rc: Array = np.zeros((0, 0, r))
        self._mc: Array = np.zeros((0, 0))

    def _anchor(self, a: Array, i: int) -> None:
        T0 = self.mean + np.einsum("k,pk->p", a[i], self.R)
        self._a0[i] = a[i]
        cands = []
        for f in range(self.n_fields):
            lo, hi = self._bounds[f], self._bounds[f + 1]
            seg = T0[lo:hi]
            top = np.max(seg) if np.all(np.isfinite(seg)) else np.inf
            c = (np.flatnonzero(seg >= top - self.margin) if np.isfinite(top)
                 else np.arange(seg.size))
            cands.append(lo + c)
        self._cand[i] = cands

    def __call__(self, a: Array) -> Array:
        """Maxima (N, F) for the reduced states ``a`` (N, r); NaN where ``a`` is not finite."""
        a = np.asarray(a, dtype=float)
        N, F = a.shape[0], self.n_fields
        if self._a0 is None or self._a0.shape != a.shape:
            self._a0 = np.full(a.shape, np.inf)
            self._cand = [[np.zeros(1, dtype=np.int64)] * F for _ in range(N)]
            self._idx = None
        far = ~(np.linalg.norm(a - self._a0, axis=1) <= self.rho)
        if self._idx is None or self._idx.shape[0] != N:
            far[:] = True
            self._idx = np.zeros((N, F, 1), dtype=np.int64)
        rows = np.flatnonzero(far)
        for i in rows:
            self._anchor(a, i)
        if rows.size:
            width = max(c.size for cs in self._cand for c in cs)
            if width != self._idx.shape[2]:  # the widest set changed: rebuild every row
                self._idx = np.zeros((N, F, width), dtype=np.int64)
                rows = np.arange(N)
            for i in rows:  # padding repeats the field's own candidate: same maximum
                for f, c in enumerate(self._cand[i]):
                    self._idx[i, f, :c.size] = c
                    self._idx[i, f, c.size:] = c[0]
            self._Rc = self.R[self._idx]
            self._mc = self.mean[self._idx]
        return np.max(self._mc + np.einsum("nk,nfwk->nfw", a, self._Rc), axis=2)


class AffineMax(AffineMaxima):
    """One field: ``max_p (mean_p + R_p·a)`` (N,) for batches of ``a`` (N, r); see
    :class:`AffineMaxima`."""

    def __init__(self, mean: Array, R: Array, margin: float = 4.0):
        mean = np.asarray(mean, dtype=float)
        R = np.asarray(R, dtype=float)
        if R.ndim != 2 or mean.shape != (R.shape[0],):
            raise ValueError(f"mean {mean.shape} and R {R.shape} must be (n,) and (n, r)")
        super().__init__([(mean, R)], margin=margin)

    def __call__(self, a: Array) -> Array:
        return super().__call__(a)[:, 0]
