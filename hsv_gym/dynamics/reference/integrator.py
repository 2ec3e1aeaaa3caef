"""Three-level, load-averaged time integration (paper Eqs. 18-22, 28-29; Ref. 34).

For a linear system ``M ẍ + C ẋ + K x = f(t)`` the central differences of Eq. (18) and
loads and stiffness averaged over the three instants n−1, n, n+1 give::

    H1 x⁽ⁿ⁺¹⁾ = ⟨f⟩ + H3 x⁽ⁿ⁾ + H4 x⁽ⁿ⁻¹⁾,
    H1 = M/Δt² + C/(2Δt) + K/3,  H3 = 2M/Δt² − K/3,  H4 = −M/Δt² + C/(2Δt) − K/3,
    ⟨f⟩ = (f⁽ⁿ⁺¹⁾ + f⁽ⁿ⁾ + f⁽ⁿ⁻¹⁾)/3.

(C = 0 in the paper.) This is Newmark's method with β = 1/3, γ = 1/2 written in
displacement form: unconditionally stable, second-order accurate, non-dissipative for
C = 0, and with M = C = 0 it returns the static solution K x = f exactly once the
start-up of Eq. (19) seeds consistent past loads (the design property the paper cites).

Start-up (Eq. 19): x⁽⁻¹⁾ = x⁽⁰⁾ − ẋ⁽⁰⁾Δt, f⁽⁻¹⁾ = K x⁽⁻¹⁾, f⁽⁰⁾ = K x⁽⁰⁾ (zero initial
acceleration).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

__all__ = ["ThreeLevelCoefficients", "three_level_coefficients", "startup_history"]


@dataclass(frozen=True)
class ThreeLevelCoefficients:
    """Dense coefficient matrices of Eqs. (22)/(29) and the LU factor of H1."""

    H1: np.ndarray
    H3: np.ndarray
    H4: np.ndarray
    lu: tuple[np.ndarray, np.ndarray]
    dt: float

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """x = H1⁻¹ rhs (rhs may be (n,) or (n, k))."""
        return sla.lu_solve(self.lu, rhs, check_finite=False)

    def step(self, f_avg: np.ndarray, x_n: np.ndarray, x_nm1: np.ndarray) -> np.ndarray:
        """x⁽ⁿ⁺¹⁾ from the averaged load and the two past states."""
        return self.solve(f_avg + self.H3 @ x_n + self.H4 @ x_nm1)


def three_level_coefficients(M: np.ndarray, K: np.ndarray, dt: float,
                             C: np.ndarray | None = None) -> ThreeLevelCoefficients:
    """Build H1, H3, H4 (dense, small systems) and factor H1.

    Parameters
    ----------
    M, K : (n, n) mass [kg] and stiffness [N/m] (or generalised) matrices.
    dt : time step Δt [s], > 0.
    C : optional (n, n) viscous damping [N s/m].
    """
    if not np.isfinite(dt) or dt <= 0.0:
        raise ValueError(f"dt = {dt} must be a positive finite time step [s]")
    M = np.atleast_2d(np.asarray(M, dtype=float))
    K = np.atleast_2d(np.asarray(K, dtype=float))
    Cm = np.zeros_like(M) if C is None else np.atleast_2d(np.asarray(C, dtype=float))
    H1 = M / dt**2 + Cm / (2.0 * dt) + K / 3.0
    H3 = 2.0 * M / dt**2 - K / 3.0
    H4 = -M / dt**2 + Cm / (2.0 * dt) - K / 3.0
    lu = sla.lu_factor(H1, check_finite=True)
    return ThreeLevelCoefficients(H1=H1, H3=H3, H4=H4, lu=lu, dt=float(dt))


def startup_history(K: np.ndarray, x0: np.ndarray, v0: np.ndarray, dt: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (19): returns (x⁽⁻¹⁾, f⁽⁻¹⁾, f⁽⁰⁾) for a start at zero acceleration."""
    x0 = np.asarray(x0, dtype=float)
    xm1 = x0 - np.asarray(v0, dtype=float) * dt
    return xm1, K @ xm1, K @ x0
