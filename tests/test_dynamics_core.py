"""Verification of the time integrator, actuator and secant coupling (paper Sec. IV)."""

from __future__ import annotations

import numpy as np
import pytest

from hsv_gym.dynamics.actuator import Actuator, actuator_step_response
from hsv_gym.dynamics.reference.coupling import CouplingError, secant_couple
from hsv_gym.dynamics.reference.fuselage import PointMassFuselage
from hsv_gym.dynamics.reference.integrator import startup_history, three_level_coefficients


def march_sdof(m, k, dt, n, x0=1.0):
    c = three_level_coefficients(np.array([[m]]), np.array([[k]]), dt)
    xm1, fm1, f0 = startup_history(np.array([[k]]) * 0, np.array([x0]), np.array([0.0]), dt)
    xs = [xm1[0], x0]
    for _ in range(n):
        xs.append(c.step(np.zeros(1), np.array([xs[-1]]), np.array([xs[-2]]))[0])
    return np.array(xs[1:])


def measured_period(x, dt):
    s = np.sign(x)
    idx = np.flatnonzero((s[:-1] > 0) & (s[1:] <= 0))  # downward zero crossings
    frac = x[idx] / (x[idx] - x[idx + 1])
    tc = (idx + frac) * dt
    return np.mean(np.diff(tc))


def test_sdof_period_second_order_and_no_growth():
    """Newmark β=1/3, γ=1/2 has period error O(Δt²) and no amplitude growth (Hughes,
    'The Finite Element Method', §9.1: (T̄−T)/T = ½(β − 1/12) ω²Δt² + O(Δt⁴), γ = ½; β = ¼ gives the
    familiar Ω²/12)."""
    m, k = 2.0, 800.0
    w = np.sqrt(k / m)
    T = 2 * np.pi / w
    errs = []
    dts = [T / 40, T / 80, T / 160]
    for dt in dts:
        x = march_sdof(m, k, dt, int(20 * T / dt))
        errs.append(measured_period(x, dt) / T - 1.0)
    order = np.polyfit(np.log(dts), np.log(np.abs(errs)), 1)[0]
    assert 1.9 < order < 2.1
    predicted = 0.5 * (1.0 / 3.0 - 1.0 / 12.0) * (w * dts[-1]) ** 2
    assert abs(errs[-1] - predicted) < 0.05 * predicted
    x = march_sdof(m, k, T / 50, 10_000)
    a_first, a_last = np.max(np.abs(x[:500])), np.max(np.abs(x[-500:]))
    assert abs(a_last / a_first - 1.0) < 1e-4  # non-dissipative (peak sampling ~1e-6)


def test_static_limit_with_zero_mass():
    """With M = 0 the scheme returns K x = f at every step (paper Sec. IV.B, Ref. 34)."""
    rng = np.random.default_rng(0)
    A = rng.normal(size=(4, 4))
    K = A @ A.T + 4 * np.eye(4)
    dt = 1e-3
    c = three_level_coefficients(np.zeros((4, 4)), K, dt)
    f = lambda t: np.array([np.sin(3 * t), np.cos(t), t, 1.0])  # noqa: E731
    x0 = np.linalg.solve(K, f(0.0))
    xm1, fm1, f0 = startup_history(K, x0, np.zeros(4), dt)
    xn, xnm1, fn, fnm1 = x0, xm1, f0, fm1
    for n in range(50):
        fnp1 = f((n + 1) * dt)
        xnp1 = c.step((fnp1 + fn + fnm1) / 3, xn, xnm1)
        np.testing.assert_allclose(xnp1, np.linalg.solve(K, fnp1), rtol=1e-9, atol=1e-12)
        xn, xnm1, fn, fnm1 = xnp1, xn, fnp1, fn


def test_actuator_matches_analytic_critically_damped_step():
    """Eq. (36) with ζ=1: δ(t) = (δ_cmd/ω)(1 − (1+ωt)e^{−ωt}); steady state δ_cmd/ω."""
    act = Actuator(zeta=1.0, omega=20.0, dt=1e-3)
    cmd = 20.0 * np.radians(3.9)
    s = np.zeros(2)
    out = []
    for _ in range(2000):
        s = act.step(s, cmd)
        out.append(s[0])
    t = np.arange(1, 2001) * 1e-3
    np.testing.assert_allclose(out, actuator_step_response(t, cmd, 20.0), atol=1e-12)
    assert abs(out[-1] - np.radians(3.9)) < 1e-6
    assert act.steady_state(cmd) == pytest.approx(np.radians(3.9))


def test_actuator_rejects_bad_parameters():
    with pytest.raises(ValueError, match="omega"):
        Actuator(zeta=1.0, omega=-1.0, dt=1e-3)


class SpringMassDriven:
    """Driven black box: mass m2 tied to the interface coordinate by a spring k2, with an
    optional cubic term k3 (x2 − x1)³ (evaluated at the three-level average)."""

    def __init__(self, m2, k2, dt, k3=0.0):
        self.m2, self.k2, self.k3, self.dt = m2, k2, k3, dt
        self.x = [0.0, 0.0]  # x2^(n-1), x2^(n)
        self.x1 = [0.0, 0.0]  # interface history
        self._trial = None

    def spring(self, s):
        return self.k2 * s + self.k3 * s**3

    def trial(self, x1_next):
        x1n1 = float(x1_next[0])
        a = self.m2 / self.dt**2
        xm, xn = self.x
        um, un = self.x1

        def res(x2):
            avg = (self.spring(x2 - x1n1) + self.spring(xn - un) + self.spring(xm - um)) / 3
            return a * (x2 - 2 * xn + xm) + avg

        # Newton on the driven side (its own black-box solve)
        x2 = 2 * xn - xm
        for _ in range(50):
            h = 1e-9 * (1 + abs(x2))
            d = (res(x2 + h) - res(x2)) / h
            step = res(x2) / d
            x2 -= step
            if abs(step) < 1e-15 * (1 + abs(x2)):
                break
        self._trial = (x2, x1n1)
        avg = (self.spring(x2 - x1n1) + self.spring(xn - un) + self.spring(xm - um)) / 3
        return np.array([avg])  # force of the driven spring on the fuselage

    def accept(self):
        x2, x1n1 = self._trial
        self.x = [self.x[1], x2]
        self.x1 = [self.x1[1], x1n1]


def test_partitioned_equals_monolithic_two_mass_chain():
    """Two-mass chain split into black boxes ≡ monolithic three-level solution."""
    m1, k1, m2, k2, g, dt = 1000.0, 4e6, 50.0, 2e5, 9.81, 1e-3
    fus = PointMassFuselage(mass=m1, stiffness=k1, gravity=g, dt=dt)
    drv = SpringMassDriven(m2, k2, dt)
    M = np.diag([m1, m2])
    K = np.array([[k1 + k2, -k2], [-k2, k2]])
    c = three_level_coefficients(M, K, dt)
    F = np.array([-m1 * g, 0.0])
    xn = np.zeros(2)
    xnm1 = np.zeros(2)
    max_updates = 0
    for n in range(300):
        res = secant_couple(fus, drv, (n + 1) * dt, tol=1e-12, max_iter=10)
        drv.accept()
        fus.accept(res.x_r, fus.applied_load((n + 1) * dt))
        max_updates = max(max_updates, res.n_updates)
        xnp1 = c.step(F, xn, xnm1)
        xnm1, xn = xn, xnp1
        assert abs(res.x_r[0] - xn[0]) <= 1e-12 * (1e-3 + abs(xn[0]))
        assert abs(drv.x[1] - xn[1]) <= 1e-10 * (1e-3 + abs(xn[1]))
    assert max_updates == 1  # linear coupling: one secant update (paper Sec. VI.A)


def test_secant_superlinear_on_cubic_interface_spring():
    """Secant method converges superlinearly: observed order ≈ golden ratio 1.618."""
    dt = 1e-3
    fus = PointMassFuselage(mass=10.0, stiffness=1e5, gravity=9.81, dt=dt, z0=0.02)
    drv = SpringMassDriven(5.0, 1e4, dt, k3=5e10)
    res = secant_couple(fus, drv, dt, tol=1e-14, max_iter=30, perturbation=1e-3)
    e = np.array(res.history)
    e = e[e > 1e-13]
    assert res.n_updates >= 3
    # ratio-of-logs estimate of the order on the last iterations
    q = np.log(e[2:] / e[1:-1])
    p = q[1:] / q[:-1]
    assert np.max(p[-2:]) > 1.3, (e, p)


def test_coupling_failure_is_reported_with_history():
    dt = 1e-3
    fus = PointMassFuselage(mass=10.0, stiffness=1e5, gravity=9.81, dt=dt, z0=0.02)
    drv = SpringMassDriven(5.0, 1e4, dt, k3=5e10)
    with pytest.raises(CouplingError) as ei:
        secant_couple(fus, drv, dt, tol=1e-30, max_iter=2, perturbation=1e-3)
    assert len(ei.value.history) >= 3
    res = secant_couple(fus, drv, dt, tol=1e-30, max_iter=2, perturbation=1e-3, on_failure="flag")
    assert not res.converged
