"""Partitioned fuselage / control-surface coupling by secant iterations (Table 2).

The fuselage is the *driving* system, the control surface the *driven* one. Each side
is a black box that is only evaluated:

* driven: ``F_w = driven.trial(x_r_next)`` marches the control surface one step for a
  trial interface motion x_r⁽ⁿ⁺¹⁾ and returns the interface load F_r^W (Eq. 24);
* driving: ``R = fuselage.residual(x_r_next, F_w, F_r_next)`` evaluates Eq. (32).

Table 2 starts from two guesses x_{r,0}, x_{r,1}, then applies secant updates
x₂ = x₁ − R₁ (x₁ − x₀)/(R₁ − R₀) until |R| ≤ tol. For a vector of interface coordinates
we use the same two-guess idea per coordinate: the initial Jacobian is built from one
perturbation per coordinate and refined by Broyden's ("good") update, which is exactly
the scalar secant method of Table 2 when there is one coordinate. For a linear coupling
the first update is exact, so the paper's "one iteration" is recovered.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from hsv_gym.dynamics.reference.fuselage import Fuselage

__all__ = ["DrivenSystem", "CouplingResult", "CouplingError", "secant_couple"]


class CouplingError(RuntimeError):
    """Secant iterations did not converge; carries the residual history."""

    def __init__(self, message: str, history: list[float]):
        super().__init__(message)
        self.history = history


class DrivenSystem(Protocol):
    def trial(self, x_r_next: np.ndarray) -> np.ndarray:
        """March one step for trial interface coordinates; return F_r^W [N]."""
        ...

    def accept(self) -> None:
        """Commit the last trial as the new time level."""
        ...


@dataclass
class CouplingResult:
    x_r: np.ndarray
    F_w: np.ndarray
    n_updates: int
    converged: bool
    history: list[float] = field(default_factory=list)


def secant_couple(fuselage: Fuselage, driven: DrivenSystem, t_next: float, *, tol: float,
                  max_iter: int, on_failure: str = "raise",
                  perturbation: float | None = None) -> CouplingResult:
    """Bring fuselage and control surface into equilibrium at t⁽ⁿ⁺¹⁾ (Table 2).

    Parameters
    ----------
    tol : tolerance on |R| / fuselage.residual_scale() (dimensionless).
    max_iter : maximum number of secant updates after the two initial evaluations.
    on_failure : "raise" → :class:`CouplingError`; "flag" → return converged=False.
    perturbation : offset of the second initial guess [m]; default 1e-6·(1 + |x|).

    The driven system's last ``trial`` corresponds to the returned state; the caller
    commits both sides (``driven.accept()``, ``fuselage.accept(...)``).
    """
    F_next = fuselage.applied_load(t_next)
    n = fuselage.n_interface
    if n == 0:
        F_w = driven.trial(np.zeros(0))
        return CouplingResult(np.zeros(0), F_w, 0, True, [0.0])
    scale = fuselage.residual_scale()

    def evaluate(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        F_w = driven.trial(x)
        R = fuselage.residual(x, F_w, F_next)
        if not np.all(np.isfinite(R)):
            raise CouplingError(f"non-finite coupling residual at t = {t_next:.6g} s", [])
        return R, F_w

    x0 = fuselage.predict()
    h = perturbation if perturbation is not None else 1e-6 * (1.0 + np.abs(x0))
    h = np.broadcast_to(np.asarray(h, dtype=float), x0.shape)
    R0, F0 = evaluate(x0)
    # Initial guesses x_{r,1} = x_{r,0} + h e_i (one per interface coordinate; n = 1 is
    # Table 2's pair of guesses) give the secant slope / initial Jacobian.
    J = np.empty((n, n))
    x1, R1, F1 = x0, R0, F0
    for i in range(n):
        xi = x0.copy()
        xi[i] += h[i]
        Ri, Fi = evaluate(xi)
        J[:, i] = (Ri - R0) / h[i]
        x1, R1, F1 = xi, Ri, Fi
    history = [float(np.max(np.abs(R0)) / scale), float(np.max(np.abs(R1)) / scale)]
    updates = 0
    while history[-1] > tol:
        if updates >= max_iter:
            msg = (f"secant coupling did not converge at t = {t_next:.6g} s after {updates} "
                   f"updates: |R|/scale history = {history}")
            if on_failure == "raise":
                raise CouplingError(msg, history)
            return CouplingResult(x1, F1, updates, False, history)
        dx = -np.linalg.solve(J, R1)
        x2 = x1 + dx
        R2, F2 = evaluate(x2)
        # Broyden update (exact secant for n = 1)
        dR = R2 - R1
        J = J + np.outer(dR - J @ dx, dx) / float(dx @ dx) if np.any(dx) else J
        x1, R1, F1 = x2, R2, F2
        updates += 1
        history.append(float(np.max(np.abs(R1)) / scale))
    return CouplingResult(x1, F1, updates, True, history)
