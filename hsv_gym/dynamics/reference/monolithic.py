"""Monolithic reference: fuselage + full-order control surface as one system (Eq. 3), case P1.

Unknowns y = (z, x_u): the fuselage translation z drives the restrained DOFs through the
first column g of the rigid map (x_r = g z, δ = 0), and

    [M_f + gᵀM_rr g   gᵀM_ru] ÿ + [K_f + gᵀK*_rr g   gᵀK*_ru] y = [−M_f g₀ + gᵀF_r]
    [M_ur g            M_uu  ]     [K*_ur g            K*_uu  ]     [F_u            ]

marched with the same three-level scheme (Eqs. 18-22), sparse, factor once. The first row
is the fuselage equation (26) with the interface load F_r^W of Eq. (24) written out,
which makes it the exact monolithic counterpart of the partitioned P2 solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["MonolithicSystem"]


@dataclass
class MonolithicSystem:
    """Sparse combined system. ``F_ext`` = (F_r (n_r,), F_u (n_u,)) constant loads [N]."""

    Mb: dict
    Kb: dict
    g: np.ndarray  # (n_r,) rigid map column for z
    mass: float
    stiffness: float
    gravity: float
    dt: float
    F_r: np.ndarray
    F_u: np.ndarray

    def __post_init__(self) -> None:
        gs = sp.csr_matrix(self.g[:, None])
        M = sp.bmat([[sp.csr_matrix([[self.mass]]) + gs.T @ self.Mb["rr"] @ gs,
                      gs.T @ self.Mb["ru"]],
                     [self.Mb["ur"] @ gs, self.Mb["uu"]]]).tocsc()
        K = sp.bmat([[sp.csr_matrix([[self.stiffness]]) + gs.T @ self.Kb["rr"] @ gs,
                      gs.T @ self.Kb["ru"]],
                     [self.Kb["ur"] @ gs, self.Kb["uu"]]]).tocsc()
        dt2 = self.dt**2
        self._H1 = spla.splu((M / dt2 + K / 3.0).tocsc())
        self._H3 = (2 * M / dt2 - K / 3.0).tocsr()
        self._H4 = (-M / dt2 - K / 3.0).tocsr()
        self.F = np.concatenate([[-self.mass * self.gravity + float(self.g @ self.F_r)], self.F_u])
        self.K = K

    def run(self, y0: np.ndarray, n_steps: int) -> np.ndarray:
        """March from rest at y0 (zero initial velocity, Eq. 19); returns (n_steps+1, n) states."""
        out = np.empty((n_steps + 1, y0.size))
        out[0] = y0
        y_nm1, y_n = y0.copy(), y0.copy()
        for n in range(n_steps):
            y1 = self._H1.solve(self.F + self._H3 @ y_n + self._H4 @ y_nm1)
            out[n + 1] = y1
            y_nm1, y_n = y_n, y1
        return out
