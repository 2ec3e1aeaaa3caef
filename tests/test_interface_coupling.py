"""The interface drive of the compiled step: the Table 2 secant in vector form (Broyden
quasi-Newton on nq driven coordinates, kernels.secant_interface) against the monolithic
solve and against the scalar secant at nq = 1, the Broyden good update, one drive branch
per FuselageMode, and the typed SimState fields."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from hsv_gym.dynamics import kernels as K
from hsv_gym.dynamics import layout as L
from hsv_gym.dynamics.modes import FUSELAGE_MODES, FuselageMode
from hsv_gym.dynamics.state import SimState

DT = 1e-4
G = 9.81


def spring_problem(nq, seed):
    """A linear multi-DOF spring-mass interface: diagonal fuselage masses and springs
    coupled through a synthetic surface response F(q) = F0 + A q."""
    rng = np.random.default_rng(seed)
    Mf = 10.0 ** rng.uniform(1.5, 3.0, nq)
    Kf = Mf * (2 * np.pi * rng.uniform(5.0, 15.0, nq)) ** 2
    A = rng.normal(0.0, 0.3, (nq, nq)) * Kf[:, None]
    F0 = rng.normal(0.0, 1e3, nq)
    qn = rng.normal(0.0, 1e-3, nq)
    qnm1 = qn + rng.normal(0.0, 1e-5, nq)
    Fext = -Mf * G
    scale = max(float(np.max(Mf)) * max(G, 1.0), 1.0)
    return Mf, Kf, A, F0, qn, qnm1, Fext, scale


def run_secant(nq, prob, tol=1e-10, max_iter=20):
    Mf, Kf, A, F0, qn, qnm1, Fext, scale = prob
    x = np.empty(nq)
    wk = np.empty(K.secant_work_size(nq))
    n = K.secant_interface(F0, A, qn, qnm1, Mf, Kf, Fext, scale, DT, tol, max_iter, nq, x, wk)
    return x, n


def monolithic(prob):
    """The coupled linear system (Eq. 29 per coordinate with F = F0 + A q) solved at once."""
    Mf, Kf, A, F0, qn, qnm1, Fext, _ = prob
    I1 = Mf / DT**2 + Kf / 3.0
    I3 = 2.0 * Mf / DT**2 - Kf / 3.0
    I4 = -Mf / DT**2 - Kf / 3.0
    return np.linalg.solve(np.diag(I1) - A, Fext + F0 + I3 * qn + I4 * qnm1)


@pytest.mark.parametrize("nq", [1, 2, 3])
@pytest.mark.parametrize("seed", range(5))
def test_vector_secant_linear_one_update_equals_monolithic(nq, seed):
    prob = spring_problem(nq, seed)
    x, n = run_secant(nq, prob)
    ref = monolithic(prob)
    assert n == 1  # the start's Jacobian is exact for a linear surface: one update
    np.testing.assert_allclose(x, ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))


def test_vector_secant_reports_no_convergence():
    prob = spring_problem(2, 0)
    _, n = run_secant(2, prob, tol=0.0, max_iter=3)
    assert n == -1


def _scalar_cases(n):
    rng = np.random.default_rng(7)
    return np.column_stack([rng.normal(0, 1e4, n), rng.normal(0, 1e5, n) * rng.choice([0, 1], n),
                            rng.normal(0, 1e-3, n), rng.normal(0, 1e-3, n),
                            10 ** rng.uniform(1, 4, n), 10 ** rng.uniform(4, 8, n)])


def _compare_with_scalar(P, tol, max_iter):
    """(z_scalar, n_scalar, z_vector, n_vector) per case."""
    out = []
    for F00, Fz0, zn, znm1, Mf, Kf in P:
        z, n = K.secant_fuselage(F00, Fz0, zn, znm1, Mf, Kf, G, DT, tol, max_iter)
        x = np.empty(1)
        nv = K.secant_interface(np.array([F00]), np.array([[Fz0]]), np.array([zn]),
                                np.array([znm1]), np.array([Mf]), np.array([Kf]),
                                np.array([-Mf * G]), max(Mf * max(G, 1.0), 1.0), DT, tol,
                                max_iter, 1, x, np.empty(K.secant_work_size(1)))
        out.append((float(z), int(n), float(x[0]), int(nv)))
    return out


def test_nq1_is_the_scalar_secant_compiled():
    """Compiled (fast-math), the vector form at nq = 1 takes the scalar secant's updates
    and lands on its numbers to round-off (LLVM reassociates the two differently)."""
    for tol, max_iter in ((1e-6, 20), (1e-8, 20)):  # (tolerances above round-off)
        for z, n, zv, nv in _compare_with_scalar(_scalar_cases(400), tol, max_iter):
            assert nv == n
            if n >= 0:
                assert zv == pytest.approx(z, rel=1e-13, abs=1e-300)


def test_nq1_is_the_scalar_secant_bitwise_in_ieee_arithmetic():
    """Without the compiler (NUMBA_DISABLE_JIT: plain IEEE double arithmetic in the order
    the source writes) the vector form at nq = 1 *is* the scalar secant: the same bits."""
    code = textwrap.dedent("""
        import json, sys
        sys.path.insert(0, {here!r})
        from test_interface_coupling import _compare_with_scalar, _scalar_cases
        rows = []
        for tol, mi in ((1e-8, 20), (1e-14, 20), (0.0, 4)):
            rows += _compare_with_scalar(_scalar_cases(60), tol, mi)
        print(json.dumps([r[0].hex() == r[2].hex() and r[1] == r[3] for r in rows]))
    """).format(here=os.path.dirname(__file__))
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=300, check=True)
    same = json.loads(res.stdout.strip().splitlines()[-1])
    assert len(same) == 180 and all(same)


def test_broyden_good_update():
    """The difference-pair update equals B + (ΔR − B Δx) Δxᵀ / (Δxᵀ Δx) for B = DR DX⁻¹."""
    rng = np.random.default_rng(3)
    for nq in (1, 2, 3):
        for _ in range(20):
            DX = rng.normal(size=(nq, nq)) + 3 * np.eye(nq)
            DR = rng.normal(size=(nq, nq))
            dx, dR = rng.normal(size=nq), rng.normal(size=nq)
            B = DR @ np.linalg.inv(DX)
            B_good = B + np.outer(dR - B @ dx, dx) / (dx @ dx)
            DX2, DR2 = DX.copy(), DR.copy()
            s = np.empty((4, nq))
            K.broyden_update(DX2, DR2, dx, dR, nq, s[0], s[1], np.empty((nq, nq)),
                             np.empty((nq, nq)))
            np.testing.assert_allclose(DR2 @ np.linalg.inv(DX2), B_good, rtol=1e-10,
                                       atol=1e-10 * np.max(np.abs(B_good)))


def test_det_and_cramer():
    rng = np.random.default_rng(4)
    for n in (1, 2, 3, 4):
        M = rng.normal(size=(n, n))
        b = rng.normal(size=n)
        w = np.empty((n, n))
        assert K.det_small(M, n, w) == pytest.approx(np.linalg.det(M), rel=1e-12)
        num = np.empty(n)
        K.cramer_numerators(M, b, n, num, np.empty((n, n)), w)
        np.testing.assert_allclose(num / K.det_small(M, n, w), np.linalg.solve(M, b),
                                   rtol=1e-10)
    assert K.det_small(np.array([[2.5]]), 1, np.empty((1, 1))) == 2.5


def test_fuselage_mode_names():
    assert set(FUSELAGE_MODES) == {m.name.lower() for m in FuselageMode}
    assert [int(m) for m in FuselageMode] == list(range(len(FuselageMode)))


#: what each fuselage mode's drive does (a new FuselageMode member fails
#: test_every_fuselage_mode_has_a_drive until it has an entry here and a drive branch)
EXPECTED_DRIVE = {FuselageMode.SPRING: "secant", FuselageMode.RIGID: "fixed",
                  FuselageMode.PRESCRIBED: "enforced"}


@pytest.mark.parametrize("mode", list(FuselageMode))
def test_every_fuselage_mode_has_a_drive(test_bundle, mode):
    """Every member builds and steps as its drive should (a member without a drive
    branch in kernels.substep_nq fails its first step with a coupling error)."""
    from hsv_gym.dynamics.simulation import FlightCondition, Simulation

    assert mode in EXPECTED_DRIVE, f"{mode!r}: no drive expectation (and drive branch?)"
    name = mode.name.lower()
    kw = {"base_motion": lambda t: 1e-3 * np.sin(30.0 * np.asarray(t))} \
        if mode == FuselageMode.PRESCRIBED else {}
    sim = Simulation(test_bundle, fuselage=name, **kw)
    assert sim.operators.dims["fus_mode"] == int(mode)
    assert sim.operators.dims["nq"] == 1
    sim.reset(FlightCondition(6.5, 35000.0, math.radians(0.1)), preheat=5.0)
    rec = sim.advance(0.05, 20)
    assert np.all(np.isfinite(rec["M_y"])) and np.all(sim.state.status == L.STATUS_OK)
    assert sim.state.q_n.shape == (1, 2) and sim.state.Fz.shape == (1, 2, 1)
    kind = EXPECTED_DRIVE[mode]
    if kind == "fixed":
        assert np.all(rec["z"] == 0.0)
    elif kind == "enforced":
        t = sim.dt * np.arange(1, 21)
        np.testing.assert_array_equal(rec["z"][:, 0], 1e-3 * np.sin(30.0 * t))
    else:
        assert np.all(sim.state.secant_updates >= 1)


def test_a_mode_without_a_drive_fails_the_step(test_bundle):
    from hsv_gym.dynamics.operators import Operators
    from hsv_gym.dynamics.simulation import FlightCondition, Simulation, SimulationError

    sim = Simulation(test_bundle, fuselage="rigid")
    sim.reset(FlightCondition(6.5, 35000.0, math.radians(0.1)), preheat=5.0)
    o = sim.operators
    WI = o.WI.copy()
    WI[o.wi_layout.slice("dims")][L.D_FUS] = len(FuselageMode)
    sim.operators = Operators(o.W.copy(), WI, o.w_layout, o.wi_layout, dict(o.dims))
    with pytest.raises(SimulationError, match="secant coupling"):
        sim.step(0.0)


def _with_interface_size_2(sim, bundle, fuselage, **kw):
    """``sim`` re-built on operators with a second driven coordinate that couples to
    nothing (zero columns in C_q, A_qq, A_wq): the run-time-nq step."""
    from types import SimpleNamespace

    from hsv_gym.dynamics.operators import build_operators

    ops = bundle.ops_ref
    pad = lambda a: np.insert(np.asarray(a, float), 1, 0.0, axis=1)  # noqa: E731
    ops2 = SimpleNamespace(C_q=pad(ops.C_q), A_qq=pad(ops.A_qq), A_qd=ops.A_qd,
                           A_wq=pad(ops.A_wq), A_wd=ops.A_wd)
    sim.operators = build_operators(bundle, fuselage=fuselage, structure_ops=ops2,
                                    coupling_tol=sim.tol, coupling_max_iter=sim.max_iter,
                                    **kw)
    sim._offs = sim.operators.offsets()
    sim.state = SimState.zeros(sim.n, sim.operators.state_layout,
                               sim.operators.state_int_layout)
    return sim


@pytest.mark.parametrize("fuselage", ["rigid", "prescribed"])
def test_run_time_nq_step_equals_the_nq1_step(test_bundle, fuselage):
    """nq = 2 with an uncoupled second coordinate (the run-time-nq instance of the step)
    reproduces the nq = 1 production step to round-off."""
    from hsv_gym.dynamics.simulation import FlightCondition, Simulation

    kw = {"base_motion": lambda t: 1e-3 * np.sin(30.0 * np.asarray(t))} \
        if fuselage == "prescribed" else {}
    fc = FlightCondition(6.5, 35000.0, math.radians(0.1))
    recs = []
    for nq in (1, 2):
        sim = Simulation(test_bundle, fuselage=fuselage, **kw)
        if nq == 2:
            _with_interface_size_2(sim, test_bundle, fuselage)
            assert sim.operators.dims["nq"] == 2 and sim.state.q_n.shape == (1, 3)
        sim.reset(fc, preheat=5.0)
        recs.append(sim.advance(0.05, 60))
        if nq == 2:
            assert np.all(sim.state.q_n[:, 1] == 0.0)
            np.testing.assert_array_equal(sim.state.q_n[:, 2], sim.state.delta)
    for key in ("M_y", "F_z", "z", "delta"):
        np.testing.assert_allclose(recs[1][key], recs[0][key], rtol=1e-9,
                                   atol=1e-12 * np.max(np.abs(recs[0][key])) + 1e-300)


def test_spring_drive_rejects_more_coordinates(test_bundle):
    from types import SimpleNamespace

    from hsv_gym.dynamics.operators import _interface_size

    m = test_bundle.n_modes
    two = SimpleNamespace(C_q=np.zeros((m, 3)), A_qq=np.zeros((2, 3)), A_wq=np.zeros((2, 3)))
    assert _interface_size(two, m, FuselageMode.RIGID) == 2
    with pytest.raises(ValueError, match="heave only"):
        _interface_size(two, m, FuselageMode.SPRING)
    three = SimpleNamespace(C_q=np.zeros((m, 4)), A_qq=np.zeros((2, 4)), A_wq=np.zeros((2, 4)))
    with pytest.raises(ValueError, match="nq <= 2"):
        _interface_size(three, m, FuselageMode.RIGID)
    bad = SimpleNamespace(C_q=np.zeros((m, 2)), A_qq=np.zeros((2, 3)), A_wq=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="A_qq"):
        _interface_size(bad, m, FuselageMode.SPRING)


def test_simstate_declares_the_layout_fields():
    from hsv_gym.dynamics.state import _Field

    declared = tuple(n for n, v in vars(SimState).items() if isinstance(v, _Field))
    assert declared == tuple(n for n, _ in L.STATE_FIELDS) + tuple(
        n for n, _ in L.STATE_INT_FIELDS)
    assert "nq" in L.DIM_NAMES and L.DIM_NAMES[L.D_NQ] == "nq"
    shapes = dict(L.STATE_FIELDS)
    assert shapes["q_n"] == ("nq1",) and shapes["dz"] == ("nq", "m")
    assert shapes["Fz"] == (2, "nq") and shapes["F_wb"] == (2,)
