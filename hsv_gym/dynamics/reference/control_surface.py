"""Full-order control surface as a *driven* black box of the Table 2 coupling (E1/P2).

:class:`FullOrderCS` marches Eq. (12) in the physical elastic displacements x_u^E with
the three-level scheme (Eqs. 18-23), sparse, factored once, and returns the interface
load of Eq. (24) on the driver coordinates q = (z, δ) of the rigid map x_r = G q. The
reduced (E2/E3/P3) and static (Eqs. 34-35) models live, batched, in the production
step (:mod:`hsv_gym.dynamics.kernels`, driven through :mod:`hsv_gym.dynamics.simulation`).

The external generalised loads for the new level (f_u⁽ⁿ⁺¹⁾ and the load on the
restrained DOFs projected on q, ``g⁽ⁿ⁺¹⁾ = Gᵀ F_r,ext``) are set with
:meth:`set_next_loads` before the coupling iterations; they do not depend on the trial
fuselage motion (aerodynamic loads use the converged elastic state of the previous
level, Fig. 3), so the coupling is linear and one secant update converges.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["CSState", "FullOrderCS"]


@dataclass
class CSState:
    """Two time levels of the control-surface state (d may be modal or physical)."""

    d_n: np.ndarray
    d_nm1: np.ndarray
    q_n: np.ndarray
    q_nm1: np.ndarray
    f_n: np.ndarray
    f_nm1: np.ndarray
    g_n: np.ndarray
    g_nm1: np.ndarray

    def copy(self) -> CSState:
        return CSState(*(np.array(v, copy=True) for v in
                         (self.d_n, self.d_nm1, self.q_n, self.q_nm1, self.f_n, self.f_nm1,
                          self.g_n, self.g_nm1)))


@dataclass
class _Trial:
    d: np.ndarray
    q: np.ndarray
    F_w: np.ndarray  # generalised on q (2,)


@dataclass
class FullOrderCS:
    """Full-order control surface (Eq. 12) in physical elastic displacements x_u^E.

    Parameters: sparse partitioned matrices ``M`` / ``K`` blocks (dicts with rr, ru, ur,
    uu), rigid map G (n_r, 2), constraint modes UG (n_u, 2), Δt.
    """

    Mb: dict
    Kb: dict
    G: np.ndarray
    UG: np.ndarray
    dt: float
    n_interface: int = 1
    state: CSState = field(init=False)
    _trial: _Trial | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        n_u = self.Kb["uu"].shape[0]
        dt2 = self.dt**2
        Muu, Kuu = self.Mb["uu"].tocsc(), self.Kb["uu"].tocsc()
        self._H1 = spla.splu((Muu / dt2 + Kuu / 3.0).tocsc())
        self._H3 = (2 * Muu / dt2 - Kuu / 3.0).tocsr()
        self._H4 = (-Muu / dt2 - Kuu / 3.0).tocsr()
        self._Cq = -(Muu @ self.UG) - self.Mb["ur"] @ self.G
        self._Mqq = self.G.T @ (self.Mb["rr"] @ self.G)
        self._Kqq = self.G.T @ (self.Kb["rr"] @ self.G)
        self._GMru = sp.csr_matrix(self.G.T @ self.Mb["ru"])
        self._GKru = sp.csr_matrix(self.G.T @ self.Kb["ru"])
        self._Kuu_lu = None
        z = np.zeros(n_u)
        self.state = CSState(z, z.copy(), np.zeros(2), np.zeros(2), z.copy(), z.copy(),
                             np.zeros(2), np.zeros(2))
        self._f_next, self._g_next, self._delta_next = z.copy(), np.zeros(2), 0.0

    def initialise(self, xE0: np.ndarray, q0: np.ndarray, g0: np.ndarray,
                   q_prev: np.ndarray | None = None) -> None:
        """Start at rest relative to the attachment (d⁽⁻¹⁾ = d⁽⁰⁾ = ``xE0``, Eq. 19a with
        ḋ⁽⁰⁾ = 0); the driver history level q⁽⁻¹⁾ is ``q_prev`` (default q⁽⁰⁾, at rest)."""
        Kuu = self.Kb["uu"]
        qm1 = q0.copy() if q_prev is None else np.asarray(q_prev, dtype=float).copy()
        self.state = CSState(xE0.copy(), xE0.copy(), q0.copy(), qm1, Kuu @ xE0,
                             Kuu @ xE0, g0.copy(), g0.copy())

    def set_next_loads(self, f_next: np.ndarray, g_next: np.ndarray, delta_next: float) -> None:
        self._f_next, self._g_next, self._delta_next = f_next, g_next, float(delta_next)

    def trial(self, x_r_next: np.ndarray) -> np.ndarray:
        s = self.state
        q1 = np.array([0.0, self._delta_next])
        q1[: self.n_interface] = np.asarray(x_r_next, dtype=float)[: self.n_interface]
        dt2 = self.dt**2
        qdd = (q1 - 2 * s.q_n + s.q_nm1) / dt2
        rhs = ((self._f_next + s.f_n + s.f_nm1) / 3.0 + self._Cq @ qdd
               + self._H3 @ s.d_n + self._H4 @ s.d_nm1)
        x1 = self._H1.solve(rhs)
        # total unrestrained motion x_u = U G q + x^E (Eq. 23)
        xu = [self.UG @ q1 + x1, self.UG @ s.q_n + s.d_n, self.UG @ s.q_nm1 + s.d_nm1]
        xu_dd = (xu[0] - 2 * xu[1] + xu[2]) / dt2
        xu_bar = (xu[0] + xu[1] + xu[2]) / 3.0
        qbar = (q1 + s.q_n + s.q_nm1) / 3.0
        gbar = (self._g_next + s.g_n + s.g_nm1) / 3.0
        F_w = -(self._Mqq @ qdd + self._GMru @ xu_dd + self._Kqq @ qbar
                + self._GKru @ xu_bar) + gbar
        self._trial = _Trial(x1, q1, F_w)
        return F_w[: self.n_interface]

    def accept(self) -> None:
        s, t = self.state, self._trial
        if t is None:
            raise RuntimeError("accept() called before trial()")
        self.state = CSState(t.d, s.d_n, t.q, s.q_n, np.asarray(self._f_next).copy(), s.f_n,
                             self._g_next.copy(), s.g_n)

    @property
    def last_interface_load(self) -> np.ndarray:
        return self._trial.F_w if self._trial is not None else np.zeros(2)
