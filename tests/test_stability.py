"""Linear aeroelastic stability (hsv_gym.studies.stability) against the simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla

from hsv_gym.dynamics.simulation import FlightCondition, Simulation
from hsv_gym.studies.stability import aero_derivatives, aeroelastic_stability

FLIGHT = (6.5, 30000.0, math.radians(2.0))


def _equilibrium(bundle, mach, alt, alpha, preheat=20.0):
    sim = Simulation(bundle, n=1, fuselage="rigid", freeze_thermal=True)
    sim.reset(FlightCondition(mach, alt, alpha), preheat=preheat)
    return sim


def test_aero_derivatives_equal_finite_differences_of_the_loads(test_bundle):
    sim = _equilibrium(test_bundle, *FLIGHT)
    s, A = sim.state, test_bundle.aero
    U, p, a = s.fs[0]
    an = float(sim.alpha_net()[0])
    d0 = s.d_n[0]
    Ad, Av = aero_derivatives(A, U, p, a, an, 0.0, d0)

    def f(d, dd):
        v = A.normal_velocity(np.array([U]), np.array([an]), np.zeros(1), np.zeros(1),
                              np.zeros(1), d[None, :], dd[None, :])
        return A.loads(A.pressure_jump(v, np.array([p]), np.array([a])))[0][0]

    m = d0.size
    h = 1e-5 * max(1.0, np.abs(d0).max())
    E = np.eye(m) * h
    fd_d = np.column_stack([(f(d0 + e, np.zeros(m)) - f(d0 - e, np.zeros(m))) / (2 * h)
                            for e in E])
    fd_v = np.column_stack([(f(d0, e) - f(d0, -e)) / (2 * h) for e in E])
    np.testing.assert_allclose(Ad, fd_d, rtol=1e-5, atol=1e-5 * np.abs(Ad).max())
    np.testing.assert_allclose(Av, fd_v, rtol=1e-5, atol=1e-5 * np.abs(Av).max())


def test_low_aeroelastic_mode_matches_the_simulated_free_response(test_bundle):
    """A small perturbation along the lowest aeroelastic mode evolves in the simulator as
    exp(A t) of the linearised system predicts (to the time-integration error)."""
    sim = _equilibrium(test_bundle, *FLIGHT)
    r = aeroelastic_stability(test_bundle, *FLIGHT, preheat=20.0)
    s = sim.state
    m = s.d_n.shape[1]
    U, p, a = s.fs[0]
    Ad, Av = aero_derivatives(test_bundle.aero, U, p, a, float(sim.alpha_net()[0]), 0.0,
                              s.d_n[0])
    Asys = np.block([[np.zeros((m, m)), np.eye(m)], [-s.k[0] + Ad, Av]])
    # start at rest along the first structural mode: it excites (almost only) the lowest
    # aeroelastic mode pair, which the 1 ms three-level scheme resolves well (ωΔt ≈ 0.15)
    w, V = np.linalg.eigh(s.k[0])
    x0 = np.concatenate([1e-6 * V[:, 0] / np.abs(V[:, 0]).max(), np.zeros(m)])
    # the three-level scheme starts from two levels: t = 0 and the exact t = −Δt, with the
    # past load levels (Eq. 19) of the perturbed states (thermal + linearised aero loads)
    xm1 = sla.expm(-Asys * sim.dt) @ x0
    d_eq = s.d_n[0].copy()
    s.d_n[0] += x0[:m]
    s.d_nm1[0] += xm1[:m]
    s.f_n[0] += Ad @ x0[:m] + Av @ x0[m:]
    s.f_nm1[0] += Ad @ xm1[:m] + Av @ xm1[m:]
    n = 60
    rec = sim.advance(0.0, n)
    got = rec["d"][:, 0, :] - d_eq
    ref = np.array([(sla.expm(Asys * (k + 1) * sim.dt) @ x0)[:m] for k in range(n)])
    err = np.abs(got - ref).max() / np.abs(ref).max()
    # measured 2.5 %: the period elongation of the three-level (β = 1/3) scheme,
    # ≈ (ωΔt)²/8 = 0.3 % at 25 Hz, accumulated over 1.5 cycles
    assert err < 0.03, err
    lam = np.linalg.eigvals(Asys)
    np.testing.assert_allclose(np.sort(lam.imag[lam.imag > 0]) / (2 * math.pi),
                               np.sort(r.frequencies_hz[r.frequencies_hz > 0]), rtol=1e-9)
    assert r.stable


def test_result_fields_and_bad_input(test_bundle):
    r = aeroelastic_stability(test_bundle, *FLIGHT, preheat=20.0)
    d = r.as_dict()
    assert d["stable"] is True and d["dynamic_pressure_pa"] == pytest.approx(r.dynamic_pressure)
    assert np.all(np.diff(r.frequencies_hz) >= -1e-9)
    with pytest.raises(ValueError, match="mach"):
        aeroelastic_stability(test_bundle, 12.0, 30000.0, 0.0)


@pytest.mark.slow
def test_paper_hot_corner_stable_in_rom_and_full_order():
    """The hot, high-q∞ corner of Table 3 at α 2° (M 8 and M 7 at 25 km, 400 s pre-heat).
    On the earlier 20×12 structure it was thermally buckled and statically divergent; the
    calibrated structure (5 ribs, 2,194 kg) is neither at α 2° (it buckles at α_net 4°,
    M 8, 25 km: the envs' buckling map, test_envelope): the ROM's aeroelastic
    eigenvalues are stable and the full-order heated K* is positive definite, its lowest
    mode within 10 % of the ROM's (inside the kriging box since the ROM's envelope design)."""
    from hsv_gym.config import load_config
    from hsv_gym.modes import compute_modes
    from hsv_gym.rom.bundle import load_or_build

    cfg = load_config("paper")
    b = load_or_build(cfg)
    for mach in (7.0, 8.0):
        r = aeroelastic_stability(b, mach, 25000.0, math.radians(2.0))
        assert r.stable and r.structural_min_eigenvalue > 0.0, (mach, r)
        full = compute_modes(cfg.replace(flight={"mach": mach, "altitude": 25000.0}), n=1,
                             thermal_state="heated", preheat_dt=2.0)
        f_rom = math.sqrt(r.structural_min_eigenvalue) / (2 * math.pi)
        assert f_rom == pytest.approx(float(full["frequencies_hz"][0]), rel=0.10), mach
