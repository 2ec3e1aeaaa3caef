"""Linear aeroelastic stability of the heated control surface (flutter / divergence).

About the static aeroelastic equilibrium d₀ of a flight condition (pre-heated thermal
state, δ and α held, attachment fixed), the production ROM's elastic equations

    d̈ + k* d = Φᵀ F^H + f_A(d, ḋ)          (mass-orthonormal basis, Eq. 14 with q fixed)

are linearised in d and ḋ. Third-order piston theory gives per panel
Δp = p∞ P(v/a∞), P(s) = γ s + γ(γ+1)/4 s² + γ(γ+1)/12 s³, with the piston velocity v
linear in (d, ḋ) (see :class:`hsv_gym.aero.reduced.BatchedPiston`), so

    ∂f_A/∂d = −Ψ_dᵀ diag(A p∞ P′(s₀)/a∞) (Vₜ Ψ_rot + V_b Ψ_b),
    ∂f_A/∂ḋ = −Ψ_dᵀ diag(A p∞ P′(s₀)/a∞) Ψ_d,

exactly (the panels clipped at vacuum contribute nothing). The eigenvalues λ of
[[0, I], [−k* + ∂f/∂d, ∂f/∂ḋ]] give the aeroelastic modes: Re λ > 0 is an instability
(complex pair: flutter; real: static divergence — or thermal buckling when k* itself is
indefinite, which is what the hot, high-q∞ corner of Table 3 shows after a 400 s
pre-heat, there with the kriging surrogate extrapolating beyond its training box; the
full-order K*_uu confirms the buckling). The simulator's time integrator adds its own
small numerical effects (three-level scheme, aerodynamic loads lagged by one step);
``tests/test_stability.py`` compares the predicted growth rate with the simulated one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hsv_gym.atmosphere import freestream

__all__ = ["StabilityResult", "aeroelastic_stability", "aero_derivatives"]


@dataclass(frozen=True)
class StabilityResult:
    """Aeroelastic modes at one flight condition (sorted by frequency).

    eigenvalues [1/s] (complex, one per conjugate pair with Im ≥ 0, real roots included);
    frequencies_hz, damping_ratios (ζ = −Re λ/|λ|); growth_rate [1/s] = max Re λ;
    dynamic_pressure [Pa]; stable = growth_rate ≤ tol·max|λ| (see
    :func:`aeroelastic_stability`).
    """

    mach: float
    altitude_m: float
    alpha_net: float
    dynamic_pressure: float
    eigenvalues: np.ndarray
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    growth_rate: float
    stable: bool
    structural_min_eigenvalue: float
    surrogate_extrapolating: bool

    @property
    def status(self) -> str:
        """"stable"; "thermal buckling" (k* itself indefinite: the thermal stresses have
        buckled the surface, with or without air loads); "static divergence" (a real
        root from the aerodynamic stiffness); or "flutter" (a complex pair)."""
        if self.stable:
            return "stable"
        if self.structural_min_eigenvalue <= 0.0:
            return "thermal buckling"
        lam = self.eigenvalues[int(np.argmax(self.eigenvalues.real))]
        return "static divergence" if abs(lam.imag) <= 1e-6 * abs(lam) else "flutter"

    def as_dict(self) -> dict:
        return {"mach": self.mach, "altitude_m": self.altitude_m,
                "alpha_net_deg": math.degrees(self.alpha_net),
                "dynamic_pressure_pa": self.dynamic_pressure,
                "growth_rate_per_s": self.growth_rate, "stable": self.stable,
                "status": self.status,
                "structural_min_eigenvalue": self.structural_min_eigenvalue,
                "surrogate_extrapolating": self.surrogate_extrapolating,
                "frequencies_hz": self.frequencies_hz.tolist(),
                "damping_ratios": self.damping_ratios.tolist()}


def aero_derivatives(aero, U: float, p_inf: float, a_inf: float, alpha_net: float,
                     delta: float, d0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(∂f_A/∂d, ∂f_A/∂ḋ) (m, m) of the reduced piston-theory loads at rest at d₀
    (:meth:`~hsv_gym.aero.reduced.BatchedPiston.elastic_jacobians` of one state)."""
    one = lambda x: np.array([float(x)])  # noqa: E731
    Jd, Jv = aero.elastic_jacobians(one(U), one(p_inf), one(a_inf), one(alpha_net),
                                    one(delta), np.asarray(d0, float)[None, :])
    return Jd[0], Jv[0]


def aeroelastic_stability(bundle, mach: float, altitude_m: float, alpha: float,
                          preheat: float | None = None, delta0: float = 0.0,
                          tol: float = 1e-7) -> StabilityResult:
    """Linear aeroelastic modes at a flight condition (see the module doc).

    ``stable`` when max Re λ ≤ ``tol`` · max |λ|: the structure is undamped and piston
    theory damps its modes only weakly, so neutral modes sit at Re λ ≈ 0 up to round-off
    (1e-7 · 2π·700 Hz ≈ 4e-4 /s, a doubling time of half an hour)."""
    from hsv_gym.dynamics.simulation import FlightCondition, Simulation

    sim = Simulation(bundle, n=1, fuselage="rigid", freeze_thermal=True)
    fc = FlightCondition(float(mach), float(altitude_m), float(alpha), delta0=float(delta0))
    sim.reset(fc, preheat=preheat)
    s = sim.state
    U, p_inf, a_inf = (float(x) for x in s.fs[0])
    an = float(sim.alpha_net()[0])
    Ad, Av = aero_derivatives(bundle.aero, U, p_inf, a_inf, an, float(s.delta[0]), s.d_n[0])
    m = Ad.shape[0]
    k = s.k[0]
    zeta = bundle.cfg.rom.structural_damping  # modal viscous damping option (paper: 0)
    C = np.diag(2.0 * zeta * np.sqrt(np.clip(np.diag(k), 0.0, None)))
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-k + Ad, Av - C]])
    lam = np.linalg.eigvals(A)
    if not np.all(np.isfinite(lam)):
        raise FloatingPointError("non-finite aeroelastic eigenvalues")
    lam = lam[lam.imag >= -1e-9 * np.abs(lam).max()]
    lam = lam[np.argsort(np.abs(lam.imag) + 1e-12 * np.abs(lam.real))]
    growth = float(np.max(lam.real))
    mag = np.abs(lam)
    fs = freestream(float(mach), float(altitude_m))
    nd = bundle.kriging_dims
    extrap = bool(bundle.surrogate.gp.extrapolating(s.a[0, :nd])[0])
    return StabilityResult(
        mach=float(mach), altitude_m=float(altitude_m), alpha_net=an,
        dynamic_pressure=0.5 * fs.rho * fs.U**2, eigenvalues=lam,
        frequencies_hz=np.abs(lam.imag) / (2 * math.pi),
        damping_ratios=np.where(mag > 0, -lam.real / np.maximum(mag, 1e-300), 0.0),
        growth_rate=growth, stable=growth <= tol * float(mag.max()),
        structural_min_eigenvalue=float(np.linalg.eigvalsh(0.5 * (k + k.T))[0]),
        surrogate_extrapolating=extrap)
