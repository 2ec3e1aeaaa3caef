"""Fuselage models behind one interface (the *driving* system of Table 2).

``PointMassFuselage`` is the paper's single-DOF oscillator (Sec. IV.C, Eqs. 26-29): a
mass M_f on a spring K_f moving in z (z up), loaded by its weight F_r = −M_f g (the
paper writes F_r = M_f g with z down) and by the control-surface interface force
F_r^W (Eq. 24), marched with the same three-level scheme:

    I1 x⁽ⁿ⁺¹⁾ = I2 + I3 x⁽ⁿ⁾ + I4 x⁽ⁿ⁻¹⁾,   I2 = ⟨F_r⟩ + F_r^W.

``RigidMount`` has no degrees of freedom (Sec. VI.C).

:class:`Fuselage` is the driving-system protocol of the *full-order reference* path only
(E1, P1/P2: :mod:`hsv_gym.dynamics.reference`, the validation and the studies): a new
fuselage that implements it runs in :func:`~hsv_gym.dynamics.reference.march_full_order`,
not in the simulator or the envs. The production step has its own, compiled, fuselage
drive: the fuselage modes (``FUSELAGE_MODES``) of :mod:`hsv_gym.dynamics.operators` and
the coupling branch of :mod:`hsv_gym.dynamics.kernels` (``secant_fuselage``); a richer
fuselage for the envs (rigid pitch plus free-free bending modes) is a new mode there.

Interface coordinates: each fuselage exposes ``n_interface`` coordinates ``x_r`` that the
control surface's rigid map turns into restrained-DOF motion; for the point mass this is
the z translation of the attachment [m].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from hsv_gym.dynamics.reference.integrator import ThreeLevelCoefficients, three_level_coefficients

__all__ = ["Fuselage", "PointMassFuselage", "RigidMount", "FuselageState"]


@dataclass
class FuselageState:
    """Two time levels of the interface coordinates and of the applied load."""

    x_n: np.ndarray
    x_nm1: np.ndarray
    F_n: np.ndarray
    F_nm1: np.ndarray

    def copy(self) -> FuselageState:
        return FuselageState(self.x_n.copy(), self.x_nm1.copy(), self.F_n.copy(), self.F_nm1.copy())


class Fuselage(Protocol):
    """What the coupling needs from a driving system."""

    n_interface: int
    state: FuselageState

    def applied_load(self, t: float) -> np.ndarray:
        """External load F_r(t) on the interface coordinates [N] (weight etc.)."""
        ...

    def residual(self, x_next: np.ndarray, F_w: np.ndarray, F_next: np.ndarray) -> np.ndarray:
        """R = I1 x − I2(F_w) − I3 x⁽ⁿ⁾ − I4 x⁽ⁿ⁻¹⁾ (Eq. 32) [N]."""
        ...

    def predict(self) -> np.ndarray:
        """First initial guess x_{r,0}⁽ⁿ⁺¹⁾ (linear extrapolation)."""
        ...

    def residual_scale(self) -> float:
        """Force scale that makes the secant tolerance dimensionless [N]."""
        ...

    def accept(self, x_next: np.ndarray, F_next: np.ndarray) -> None:
        ...

    def velocity(self) -> np.ndarray:
        ...


@dataclass
class PointMassFuselage:
    """Mass-spring fuselage (Eq. 26). ``z`` up, weight −M_f g.

    Parameters
    ----------
    mass : M_f [kg]; stiffness : K_f [N/m]; gravity : g [m/s²]; dt : Δt_AE [s].
    z0, v0 : initial displacement [m] (spring unstretched at z = 0) and velocity [m/s].
    """

    mass: float
    stiffness: float
    gravity: float
    dt: float
    z0: float = 0.0
    v0: float = 0.0
    n_interface: int = 1
    state: FuselageState = field(init=False)
    coef: ThreeLevelCoefficients = field(init=False)

    def __post_init__(self) -> None:
        for name in ("mass", "stiffness", "dt"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"PointMassFuselage.{name} = {v} must be positive")
        self.coef = three_level_coefficients(np.array([[self.mass]]),
                                             np.array([[self.stiffness]]), self.dt)
        F = self.applied_load(0.0)
        x0 = np.array([self.z0])
        self.state = FuselageState(x0, x0 - self.v0 * self.dt, F.copy(), F.copy())

    @property
    def natural_frequency_hz(self) -> float:
        return float(np.sqrt(self.stiffness / self.mass) / (2 * np.pi))

    def applied_load(self, t: float) -> np.ndarray:
        return np.array([-self.mass * self.gravity])

    def residual(self, x_next: np.ndarray, F_w: np.ndarray, F_next: np.ndarray) -> np.ndarray:
        s = self.state
        I2 = (F_next + s.F_n + s.F_nm1) / 3.0 + F_w
        return self.coef.H1 @ x_next - I2 - self.coef.H3 @ s.x_n - self.coef.H4 @ s.x_nm1

    def predict(self) -> np.ndarray:
        return 2.0 * self.state.x_n - self.state.x_nm1

    def residual_scale(self) -> float:
        return max(self.mass * max(self.gravity, 1.0), 1.0)

    def accept(self, x_next: np.ndarray, F_next: np.ndarray) -> None:
        s = self.state
        self.state = FuselageState(np.asarray(x_next, float).copy(), s.x_n, F_next.copy(), s.F_n)

    def velocity(self) -> np.ndarray:
        return (self.state.x_n - self.state.x_nm1) / self.dt


@dataclass
class RigidMount:
    """Fixed attachment (Sec. VI.C): zero interface coordinates, nothing to iterate."""

    dt: float
    n_interface: int = 0
    state: FuselageState = field(init=False)

    def __post_init__(self) -> None:
        e = np.zeros(0)
        self.state = FuselageState(e, e, e, e)

    def applied_load(self, t: float) -> np.ndarray:
        return np.zeros(0)

    def residual(self, x_next: np.ndarray, F_w: np.ndarray, F_next: np.ndarray) -> np.ndarray:
        return np.zeros(0)

    def predict(self) -> np.ndarray:
        return np.zeros(0)

    def residual_scale(self) -> float:
        return 1.0

    def accept(self, x_next: np.ndarray, F_next: np.ndarray) -> None:
        return None

    def velocity(self) -> np.ndarray:
        return np.zeros(0)
