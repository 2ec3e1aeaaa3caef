"""Simulation verification: batching, exact save/restore, static model, actuator, coupling,
equilibrium start, error reporting, and the batched aero maps vs the reference piston."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsv_gym.aero.panels import panel_set
from hsv_gym.aero.piston import LinearizedPiston, PistonFlow
from hsv_gym.atmosphere import freestream
from hsv_gym.dynamics.actuator import actuator_step_response
from hsv_gym.dynamics.simulation import AlphaPulse, FlightCondition, Simulation, SimulationError

FC = FlightCondition(6.5, 35000.0, math.radians(0.1))
STEP = 20.0 * math.radians(3.9)


def run(sim, n, cmd=STEP, t_on=0.01):
    out = []
    for k in range(n):
        sim.step(cmd if (k + 1) * sim.dt >= t_on - 1e-12 else 0.0)
        out.append(np.concatenate([sim.state.F_wb.ravel(), sim.state.d_n.ravel(),
                                   sim.state.q_n.ravel()]))
    return np.array(out)


@pytest.fixture(scope="module")
def heated(test_bundle):
    sim = Simulation(test_bundle, n=1, fuselage="rigid")
    sim.reset(FC, preheat=30.0)
    return sim.state.a.copy()


def test_batch_equals_single_runs(test_bundle, heated):
    flights = [FC, FlightCondition(5.5, 30000.0, math.radians(1.0)),
               FlightCondition(7.5, 40000.0, math.radians(0.5))]
    batch = Simulation(test_bundle, n=3, fuselage="spring")
    batch.reset(flights, thermal_state=np.repeat(heated, 3, 0), fuselage_mass="balance",
                fuselage_frequency_hz=10.0)
    ref = run(batch, 150)
    for i, fc in enumerate(flights):
        one = Simulation(test_bundle, n=1, fuselage="spring")
        one.reset(fc, thermal_state=heated, fuselage_mass="balance", fuselage_frequency_hz=10.0)
        single = run(one, 150)
        m = test_bundle.n_modes
        cols = np.r_[2 * i:2 * i + 2, 6 + m * i:6 + m * (i + 1),
                     6 + 3 * m + 2 * i:6 + 3 * m + 2 * i + 2]
        np.testing.assert_allclose(ref[:, cols], single, rtol=1e-12, atol=1e-12)


def test_get_set_state_is_exact(test_bundle, heated):
    sim = Simulation(test_bundle, n=2, fuselage="spring")
    sim.reset([FC, FC], thermal_state=np.repeat(heated, 2, 0), fuselage_mass="balance",
              fuselage_frequency_hz=10.0)
    run(sim, 95)
    saved = sim.get_state()
    a = run(sim, 120)  # crosses a Δt_AT refresh (stiffness + heating update)
    sim.set_state(saved)
    b = run(sim, 120)
    np.testing.assert_array_equal(a, b)


def test_actuator_drives_deflection_analytically(test_bundle, heated):
    sim = Simulation(test_bundle, n=1, fuselage="rigid")
    sim.reset(FC, thermal_state=heated)
    d = []
    for k in range(600):
        sim.step(STEP if (k + 1) * sim.dt >= 0.01 - 1e-12 else 0.0)
        d.append(sim.state.act[0, 0])
    t = (np.arange(1, 601) - 9) * sim.dt  # the command acts over the step ending at 10 ms
    np.testing.assert_allclose(d, actuator_step_response(t, STEP, 20.0), atol=1e-12)


def test_static_model_moment_is_quasi_static_and_dynamic_oscillates(test_bundle, heated):
    """CS Static (Eqs. 34-35): M_y equals its quasi-static value at every step; the
    dynamic model oscillates about it (the 'tail wags dog' moment)."""
    out = {}
    for model in ("static", "rom"):
        sim = Simulation(test_bundle, n=1, cs_model=model, fuselage="rigid")
        sim.reset(FC, thermal_state=heated)
        my, qs = [], []
        for k in range(800):
            sim.step(STEP if k >= 9 else 0.0)
            my.append(sim.state.F_wb[0, 1])
            qs.append(sim.state.M_qs[0])
        out[model] = (np.array(my), np.array(qs))
    my, qs = out["static"]
    np.testing.assert_allclose(my, qs, rtol=1e-12, atol=1e-9)
    my_d, qs_d = out["rom"]
    osc = np.sqrt(np.mean((my_d[300:] - qs_d[300:]) ** 2))
    step = abs(qs[-1] - qs[0])
    assert osc > 0.5 * step


def test_balanced_fuselage_starts_at_rest_and_couples_linearly(test_bundle, heated):
    sim = Simulation(test_bundle, n=1, fuselage="spring")
    sim.reset(FlightCondition(6.5, 35000.0, math.radians(2.0)), thermal_state=heated,
              fuselage_mass="balance", fuselage_frequency_hz=10.0)
    assert sim.state.q_n[0, 0] == pytest.approx(0.0, abs=1e-12)
    zs = []
    for _ in range(99):  # before the first Δt_AT refresh
        sim.step(0.0)
        zs.append(sim.state.q_n[0, 0])
        assert sim.state.secant_updates[0] <= 1  # linear coupling: ≤ one secant update
    assert np.max(np.abs(zs)) < 1e-6  # equilibrium start (paper Sec. VI.B)
    sim.reset(FlightCondition(6.5, 35000.0, math.radians(2.0)), thermal_state=heated,
              fuselage_mass="balance", fuselage_frequency_hz=10.0,
              pulse=AlphaPulse(0.01, 0.03, math.radians(8.0)))
    for _ in range(100):
        sim.step(0.0)
    assert abs(sim.state.q_n[0, 0]) > 1e-5  # the α_net pulse excites the fuselage


def test_bad_inputs_and_divergence_are_reported(test_bundle, heated):
    sim = Simulation(test_bundle, n=1, fuselage="rigid")
    with pytest.raises(ValueError, match="mach"):
        sim.reset(FlightCondition(9.0, 35000.0, 0.0))
    with pytest.raises(ValueError, match="cs_model"):
        Simulation(test_bundle, cs_model="magic")
    sim.reset(FC, thermal_state=heated)
    with pytest.raises(ValueError, match="finite"):
        sim.step(float("nan"))
    sim.state.d_n[0, 0] = np.inf
    with pytest.raises(SimulationError):
        sim.step(0.0)


def test_batched_piston_matches_reference_piston(test_bundle):
    """BatchedPiston ≡ Φᵀ of the reference LinearizedPiston loads (round-off)."""
    b = test_bundle
    sm = b.structure
    mesh = sm.mesh
    fs = freestream(6.5, 35000.0)
    alpha, delta, ddot, zdot = math.radians(1.0), math.radians(2.0), 0.3, -0.2
    flow = PistonFlow(p_inf=fs.p, rho_inf=fs.rho, a_inf=fs.a, U=fs.U, gamma=fs.gamma, alpha=alpha)
    lin = LinearizedPiston(panel_set(mesh.nodes, mesh.quads[mesh.skin_elements]), flow,
                           hinge_point=mesh.hinge_point)
    rng = np.random.default_rng(1)
    d = 1e-3 * rng.normal(size=b.n_modes)
    dd = 1e-2 * rng.normal(size=b.n_modes)
    x = np.zeros(sm.n_dof)
    v = np.zeros(sm.n_dof)
    x[sm.u_dofs] = b.basis.Phi @ d
    v[sm.u_dofs] = b.basis.Phi @ dd
    F = lin.generalized_force(x, v, delta=delta, delta_dot=ddot, zdot=zdot)
    A = b.aero
    vn = A.normal_velocity(np.array([fs.U]), np.array([alpha + delta]), np.array([delta]),
                           np.array([ddot]), np.array([zdot]), d[None], dd[None])
    f, g, _ = A.loads(A.pressure_jump(vn, np.array([fs.p]), np.array([fs.a])))
    np.testing.assert_allclose(f[0], b.basis.Phi.T @ F[sm.u_dofs], rtol=1e-9,
                               atol=1e-9 * np.abs(f).max())
    np.testing.assert_allclose(g[0], sm.G.T @ F[sm.r_dofs], rtol=1e-9,
                               atol=1e-9 * np.abs(g).max())


def test_structural_damping_option_decays_oscillation(test_bundle, heated):
    """rom.structural_damping (modal ζ) damps the moment oscillation; ζ = 0 is the paper."""
    rms = {}
    for zeta in (0.0, 0.05):
        b = test_bundle
        cfg = b.cfg.replace(rom={"structural_damping": zeta})
        import dataclasses

        bz = dataclasses.replace(b, cfg=cfg)
        sim = Simulation(bz, n=1, fuselage="rigid")
        sim.reset(FC, thermal_state=heated)
        my, qs = [], []
        for k in range(600):
            sim.step(STEP if k >= 9 else 0.0)
            my.append(sim.state.F_wb[0, 1])
            qs.append(sim.state.M_qs[0])
        e = np.array(my) - np.array(qs)
        rms[zeta] = np.sqrt(np.mean(e[400:] ** 2))
    assert rms[0.05] < 0.3 * rms[0.0]


def test_refresh_happens_once_at_the_start_of_the_due_step(test_bundle):
    """Δt_AT refresh: heating/stiffness change at the step t_n → t_n+1 with n = j·n_at
    (j ≥ 1), never in between; staggered members refresh on their own clocks."""
    sim = Simulation(test_bundle, n=2, fuselage="spring")
    sim.reset(FlightCondition(6.5, 35000.0, math.radians(2.0)), preheat=10.0,
              fuselage_mass="balance", fuselage_frequency_hz=10.0)
    n_at = sim.n_at
    sim.state.step[1] = 3  # member 1 is 3 steps ahead: due 3 steps earlier
    changes = []
    g_prev = sim.state.g_th.copy()
    for _ in range(2 * n_at + 1):
        sim.advance(0.3, 1)
        g = sim.state.g_th
        changes.append([not np.array_equal(g[i], g_prev[i]) for i in range(2)])
        g_prev = g.copy()
    changed = np.array(changes)
    # the step that starts at count n_at (the (n_at+1)-th step for member 0) refreshes
    assert np.flatnonzero(changed[:, 0]).tolist() == [n_at, 2 * n_at]
    assert np.flatnonzero(changed[:, 1]).tolist() == [n_at - 3, 2 * n_at - 3]


def test_prescribed_constant_velocity_excites_no_elastic_response(test_bundle, heated):
    """Galilean check of the prescribed-motion start: an attachment that moves at a
    constant velocity from t = −Δt on (z⁽⁻¹⁾ = z(−Δt)) has zero enforced acceleration
    (Eq. 20), so without aero the surface rides along rigidly and its elastic
    coordinates stay at the static equilibrium; a start from rest would ring them."""
    v0 = 2.5  # m/s, the size of ẇ_a(0) of Eq. (33) / Table 4

    def motion(t):
        return v0 * np.asarray(t, dtype=float)

    sim = Simulation(test_bundle, n=1, cs_model="rom", fuselage="prescribed",
                     base_motion=motion, aero=False, freeze_thermal=True)
    sim.reset(FC, thermal_state=heated)
    assert sim.state.q_nm1[0, 0] == pytest.approx(-v0 * sim.dt)
    d0 = sim.state.d_n.copy()
    rec = sim.advance(0.0, 200)
    assert np.abs(rec["z"][:, 0] - v0 * sim.dt * np.arange(1, 201)).max() < 1e-12
    drift = np.abs(rec["d"][:, 0, :] - d0[0]).max() / np.abs(d0).max()
    assert drift < 1e-9
    # the same run started from rest (z⁽⁻¹⁾ = z(0)) does ring the surface
    sim.reset(FC, thermal_state=heated)
    sim.state.q_nm1[0, 0] = 0.0
    rec = sim.advance(0.0, 200)
    assert np.abs(rec["d"][:, 0, :] - d0[0]).max() / np.abs(d0).max() > 1e-4


def test_state_named_views_write_through_the_arena(test_bundle):
    sim = Simulation(test_bundle, n=2, fuselage="spring")
    sim.reset(FC, preheat=5.0, fuselage_mass="balance", fuselage_frequency_hz=10.0)
    s = sim.state
    assert np.shares_memory(s.moment_y, s.X) and np.array_equal(s.moment_y, s.F_wb[:, 1])
    assert np.array_equal(s.force_z, s.F_wb[:, 0]) and np.array_equal(s.z, s.q_n[:, 0])
    assert np.array_equal(s.delta, s.act[:, 0]) and s.k.shape == (2, sim.m, sim.m)
    s.a = np.zeros_like(s.a)  # assigning a field copies into the arena
    assert not np.any(s.X[:, s.layout.slice("a")])
    s.z[:] = 0.25
    assert np.all(s.q_n[:, 0] == 0.25)
    with pytest.raises(AttributeError, match="no field 'moment'"):
        s.moment = 1.0
    copy = s.copy()
    copy.d_n[:] = 7.0
    assert not np.any(s.d_n == 7.0)
