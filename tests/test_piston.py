"""Verification of the panel operators and third-order piston theory.

References
----------
[AZ56] Ashley & Zartarian, "Piston theory — a new aerodynamic tool for the
       aeroelastician", J. Aeronaut. Sci. 23(12), 1956: p/p∞ = 1 + γw + γ(γ+1)/4 w² +
       γ(γ+1)/12 w³, w = v_n/a∞; flat-plate C_Lα = 4/M and pitch damping.
[Ack]  Ackeret linearised supersonic theory: C_Lα = 4/√(M² − 1) (e.g. Anderson,
       "Modern Compressible Flow", §9.7).
[NACA1135] Ames Research Staff, NACA Report 1135 (1953): oblique-shock relations
       (θ-β-M, pressure ratio), used as the exact wedge reference.
[ZYY09] Zhang, Ye & Ye, Acta Mech. Sinica 25 (2009): local piston theory.

Measured wedge table (third-order piston Cp vs exact oblique-shock Cp, relative error
in %, γ = 1.4; first-order piston theory shown for contrast at θ = 5°, 10°)::

    θ (deg)   1      2      3      4      5      6      7      8      9      10
    M=5    -1.98  -1.92  -1.84  -1.73  -1.60  -1.45  -1.27  -1.06  -0.83  -0.57
    M=6    -1.36  -1.28  -1.16  -1.02  -0.83  -0.61  -0.35  -0.04  +0.32  +0.73
    M=6.5  -1.14  -1.06  -0.93  -0.76  -0.55  -0.28  +0.04  +0.41  +0.84  +1.33
    M=7    -0.98  -0.88  -0.74  -0.54  -0.29  +0.02  +0.39  +0.83  +1.35  +1.93
    M=8    -0.73  -0.61  -0.43  -0.17  +0.16  +0.57  +1.08  +1.67  +2.37  +3.15
    first order, M=5: -24.3 (5°), -40.5 (10°);  M=8: -33.9 (5°), -53.5 (10°)

The small-θ limit is the piston/Ackeret ratio √(M²−1)/M − 1 (−2.0 % at M = 5); the
error then grows with Mθ through the neglected entropy rise. Bands asserted:
|err| ≤ 2.2 % for Mθ ≤ 1 and ≤ 3.5 % for 1 < Mθ ≤ 1.4 (all cases M 5–8, θ 1°–10°).
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.optimize import brentq

from hsv_gym.aero.panels import (
    panel_set,
    panel_slopes_operator,
    rigid_rotation_incidence,
)
from hsv_gym.aero.piston import (
    LinearizedPiston,
    PistonFlow,
    friction_forces,
    integrate_loads,
    panel_forces,
    piston_pressure,
)
from tests.piston_oracle import evaluate_full, local_edge, rigid_surface_velocity

GAMMA = 1.4


# ----------------------------------------------------------------------------- meshes
def flat_plate(nx=20, ny=4, c=1.0, b=2.0, x0=0.0):
    """Zero-thickness plate in z = 0: top quads (n = +z) and bottom quads (n = −z)
    sharing the nodes."""
    xs = x0 + np.linspace(0.0, c, nx + 1)
    ys = np.linspace(0.0, b, ny + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    nodes = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    idx = np.arange(nodes.shape[0]).reshape(nx + 1, ny + 1)
    q = np.column_stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(),
                         idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()])
    return nodes, np.vstack([q, q[:, ::-1]])


def double_wedge(nx=50, ny=20, c=1.0, b=1.5, tau=0.04, taper=0.3):
    """Tapered double-wedge skins (separate top and bottom node sheets), planar facets."""
    xi = np.linspace(0.0, 1.0, nx + 1)
    eta = np.linspace(0.0, 1.0, ny + 1)
    XI, ETA = np.meshgrid(xi, eta, indexing="ij")
    chord = c * (1.0 - taper * ETA)
    x = 0.2 * c * ETA + XI * chord
    y = b * ETA
    zt = 0.5 * tau * chord * (1.0 - np.abs(2.0 * XI - 1.0))
    top = np.column_stack([x.ravel(), y.ravel(), zt.ravel()])
    bot = np.column_stack([x.ravel(), y.ravel(), -zt.ravel()])
    nodes = np.vstack([top, bot])
    idx = np.arange(top.shape[0]).reshape(nx + 1, ny + 1)
    q = np.column_stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(),
                         idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()])
    return nodes, np.vstack([q, (q + top.shape[0])[:, ::-1]])


def _flow(M, alpha=0.0, order=3):
    return PistonFlow.from_mach(M, 1200.0, 225.0, gamma=GAMMA, alpha=alpha, order=order)


# --------------------------------------------------------------- independent references
def exact_wedge_pressure_ratio(M, theta, g=GAMMA):
    """Weak oblique shock by root-finding the θ-β-M relation [NACA1135, eq. 138]."""
    mu = np.arcsin(1.0 / M)

    def f(beta):
        return (2.0 / np.tan(beta) * (M**2 * np.sin(beta) ** 2 - 1.0)
                / (M**2 * (g + np.cos(2 * beta)) + 2.0) - np.tan(theta))

    # weak branch lies between the Mach angle and the maximum-deflection angle
    betas = np.linspace(mu + 1e-9, 0.5 * np.pi, 4000)
    bmax = betas[np.argmax([f(bb) for bb in betas])]
    beta = brentq(f, mu + 1e-12, bmax)
    mn2 = (M * np.sin(beta)) ** 2
    return 1.0 + 2.0 * g / (g + 1.0) * (mn2 - 1.0)


# ------------------------------------------------------------------------ panel operators
def test_panel_geometry_and_operators():
    nodes, quads = flat_plate(nx=4, ny=3, c=2.0, b=3.0)
    ps = panel_set(nodes, quads)
    n_top = ps.n_panels // 2
    assert np.allclose(ps.normals[:n_top], [0, 0, 1])
    assert np.allclose(ps.normals[n_top:], [0, 0, -1])
    assert np.isclose(ps.areas.sum(), 2 * 6.0)
    # rigid translation: normal displacement = n·u
    x = np.zeros(ps.n_dof)
    x[2::6] = 0.3
    assert np.allclose(ps.N_to_panel @ x, 0.3 * ps.normals[:, 2])
    # linear field w = a x + b y (u_z): streamwise slope of w_n = n_z a exactly
    W_rot, W_cross, t, bvec = panel_slopes_operator(ps, (1.0, 0.0, 0.0), cross=True)
    x = np.zeros(ps.n_dof)
    x[2::6] = 0.01 * nodes[:, 0] - 0.02 * nodes[:, 1]
    assert np.allclose(W_rot @ x, 0.01 * ps.normals[:, 2], atol=1e-15)
    # b = n × t: top (+z)×x = +y, bottom −y → slope along b of w_n = n_z(−0.02) n_z…
    assert np.allclose(W_cross @ x, -0.02 * ps.normals[:, 2] * bvec[:, 1], atol=1e-15)
    # rigid LE-up rotation δ about +y through (1, 0, 0): bottom +δ, top −δ
    d = 1e-3
    u = d * np.cross([0.0, 1.0, 0.0], nodes - [1.0, 0.0, 0.0])
    x = np.zeros(ps.n_dof)
    for k in range(3):
        x[k::6] = u[:, k]
    inc = W_rot @ x
    assert np.allclose(inc[:n_top], -d) and np.allclose(inc[n_top:], d)
    assert np.allclose(rigid_rotation_incidence(ps, t) * d, inc)


def test_slope_operator_general_quads():
    """Gradient exact for a linear field on skewed, non-parallelogram quads."""
    rng = np.random.default_rng(0)
    nodes, quads = double_wedge(nx=6, ny=4)
    nodes = nodes + 0.0  # copy
    ps = panel_set(nodes, quads)
    W_rot = panel_slopes_operator(ps, (np.cos(0.1), 0.0, np.sin(0.1)))
    g = rng.normal(size=3)          # u = n-independent linear field: u = a (g·r)
    a = rng.normal(size=3)
    u = np.outer(nodes @ g, a) * 1e-3
    x = np.zeros(ps.n_dof)
    for k in range(3):
        x[k::6] = u[:, k]
    # w_n = (n·a)(g·r) on each (planar) panel, slope along t: (n·a)(g·t)
    _, _, t, _ = panel_slopes_operator(ps, (np.cos(0.1), 0.0, np.sin(0.1)), cross=True)
    expect = 1e-3 * (ps.normals @ a) * np.sum(t * g, axis=1)
    assert np.allclose(W_rot @ x, expect, rtol=1e-10, atol=1e-15)


# ------------------------------------------------------------------ lift slope [AZ56/Ack]
@pytest.mark.parametrize("M, expected_dev", [(5.0, -0.0202), (6.5, -0.0119), (8.0, -0.00784)])
def test_flat_plate_lift_slope(M, expected_dev):
    """First-order piston theory: C_Lα = 4/M exactly [AZ56]; Ackeret gives 4/√(M²−1), so
    the deviation is √(M²−1)/M − 1 (−2.0 % at M 5, −1.2 % at 6.5, −0.8 % at 8)."""
    nodes, quads = flat_plate()
    ps = panel_set(nodes, quads)
    S = 2.0 * 1.0
    cl = []
    da = 1e-4
    for a in (-da, da):
        f = _flow(M, alpha=a, order=1)
        p = piston_pressure(f, ps.normals)
        loads = integrate_loads(ps, panel_forces(p, ps.normals, ps.areas, f.p_inf), alpha=a)
        cl.append(loads["lift_n"] / (f.q_inf * S))
    cla = (cl[1] - cl[0]) / (2 * da)
    assert cla == pytest.approx(4.0 / M, rel=1e-7)
    dev = cla / (4.0 / np.sqrt(M * M - 1.0)) - 1.0
    analytic = np.sqrt(M * M - 1.0) / M - 1.0
    assert dev == pytest.approx(analytic, rel=1e-6)
    assert abs(dev - expected_dev) <= 0.005 * abs(expected_dev)
    # third order: odd in α, same slope at α = 0
    cl3 = []
    for a in (-da, da):
        f = _flow(M, alpha=a, order=3)
        p = piston_pressure(f, ps.normals)
        cl3.append(integrate_loads(ps, panel_forces(p, ps.normals, ps.areas, f.p_inf),
                                   alpha=a)["lift_n"] / (f.q_inf * S))
    assert (cl3[1] - cl3[0]) / (2 * da) == pytest.approx(4.0 / M, rel=1e-6)


# --------------------------------------------------------------------- wedge [NACA1135]
@pytest.mark.parametrize("M", [5.0, 6.0, 6.5, 7.0, 8.0])
@pytest.mark.parametrize("theta_deg", list(range(1, 11)))
def test_wedge_third_order_vs_oblique_shock(M, theta_deg):
    """Third-order piston Cp on a wedge face vs exact oblique-shock Cp (table in the module
    docstring); bands widen with Mθ."""
    th = np.radians(theta_deg)
    # upper face of a wedge: z = x tanθ, from geometry (two panels along the span)
    nodes = np.array([[0, 0, 0], [1, 0, np.tan(th)], [1, 1, np.tan(th)], [0, 1, 0.0]])
    ps = panel_set(nodes, np.array([[0, 1, 2, 3]]))
    assert np.allclose(ps.normals[0], [-np.sin(th), 0, np.cos(th)])
    f = _flow(M)
    p = piston_pressure(f, ps.normals)[0]
    cp = (p - f.p_inf) / f.q_inf
    cp_ex = 2.0 / (GAMMA * M * M) * (exact_wedge_pressure_ratio(M, th) - 1.0)
    err = cp / cp_ex - 1.0
    band = 0.022 if M * th <= 1.0 else 0.035
    assert abs(err) <= band, f"M={M} θ={theta_deg}° err={100 * err:.2f}%"
    # first order is far worse at the same point (the cubic matters)
    p1 = piston_pressure(f, ps.normals, order=1)[0]
    if theta_deg >= 3:
        assert abs((p1 - f.p_inf) / f.q_inf / cp_ex - 1.0) > 3 * abs(err)


def test_reference_solvers_against_pygasflow():
    """Cross-check the in-test wedge solver and the local-piston edge state (the package's
    gas dynamics, hsv_gym.flow) with pygasflow."""
    pgf = pytest.importorskip("pygasflow.solvers")
    pgi = pytest.importorskip("pygasflow.isentropic")
    for M in (5.0, 8.0):
        f = _flow(M)
        th = np.radians(np.array([2.0, 7.0, -4.0, -12.0]))
        normals = np.column_stack([-np.sin(th), np.zeros(4), np.cos(th)])
        edge = local_edge(f, normals)
        for k, t in enumerate(th):
            if t > 0:
                r = pgf.oblique_shockwave_solver("mu", M, "theta", np.degrees(t),
                                                 gamma=GAMMA, to_dict=True)
                assert edge.p[k] / f.p_inf == pytest.approx(r["pr"], rel=1e-9)
                assert exact_wedge_pressure_ratio(M, t) == pytest.approx(r["pr"], rel=1e-9)
                assert edge.mach[k] == pytest.approx(r["md"], rel=1e-8)
            else:
                nu = float(pgi.prandtl_meyer_angle(M, gamma=GAMMA)) - np.degrees(t)
                M2 = float(pgi.m_from_prandtl_meyer_angle(nu, gamma=GAMMA))
                assert edge.mach[k] == pytest.approx(M2, rel=1e-8)


def test_local_piston_theory():
    """[ZYY09]: base state reproduces the shock-expansion pressure; the first-order
    perturbation slope is ρ_e a_e; classic and local coincide for a panel aligned with
    the freestream."""
    M = 6.0
    f = _flow(M)
    th = np.radians(np.array([0.0, 4.0, -3.0]))
    normals = np.column_stack([-np.sin(th), np.zeros(3), np.cos(th)])
    edge = local_edge(f, normals)
    assert np.allclose(np.sum(edge.velocity * normals, 1), 0.0, atol=1e-9)
    p0 = piston_pressure(f, normals, model="local", edge=edge)
    assert np.allclose(p0, edge.p, rtol=1e-13)
    assert p0[1] > f.p_inf > p0[2]
    dv = 1e-3
    vel = dv * normals
    dp = (piston_pressure(f, normals, vel, model="local", edge=edge)
          - piston_pressure(f, normals, -vel, model="local", edge=edge)) / (2 * dv)
    assert np.allclose(dp, edge.rho * edge.a, rtol=1e-6)
    pc = piston_pressure(f, normals, vel)
    pl = piston_pressure(f, normals, vel, model="local", edge=edge)
    assert pl[0] == pytest.approx(pc[0], rel=1e-12)


# -------------------------------------------------------------- pitch damping [AZ56]
@pytest.mark.parametrize("M", [5.0, 8.0])
@pytest.mark.parametrize("order", [1, 3])
def test_pitch_damping_mid_chord(M, order):
    """Flat plate pitching about mid-chord, first-order piston theory [AZ56]:
    Δp_bottom − Δp_top = 2ρ∞a∞ θ̇ (x − x_h) ⇒ M_y = −ρ∞a∞ θ̇ b c³/6, i.e.
    C_m = M_y/(q∞ S c) = −(2/(3M)) · θ̇c/(2U): C_mq = −2/(3M) (damping, negative).
    At α = 0 the quadratic terms cancel between faces and the cubic is O(θ̇³), so
    order 3 has the same derivative."""
    c, b = 1.0, 2.0
    nodes, quads = flat_plate(nx=40, ny=2, c=c, b=b)
    ps = panel_set(nodes, quads)
    f = _flow(M, order=order)
    hinge = np.array([0.5 * c, 0.0, 0.0])
    qhat = 1e-4
    qdot = qhat * 2 * f.U / c
    cm = []
    for s in (-1, 1):
        vel = rigid_surface_velocity(ps.centroids, omega_y=s * qdot, pivot=hinge)
        p = piston_pressure(f, ps.normals, vel)
        m = integrate_loads(ps, panel_forces(p, ps.normals, ps.areas, f.p_inf),
                            ref_point=hinge)["moment_y_nm"]
        cm.append(m / (f.q_inf * b * c * c))
    cmq = (cm[1] - cm[0]) / (2 * qhat)
    analytic = -2.0 / (3.0 * M)
    assert cmq < 0
    assert cmq == pytest.approx(analytic, rel=0.01)
    # the same through the linearised model (δ̇ input) and the exact-geometry path
    lin = LinearizedPiston(ps, f, hinge_point=hinge)
    F, Mv = lin.resultants(lin.panel_pressure(delta_dot=qdot))
    F2, Mv2 = lin.resultants(lin.panel_pressure(delta_dot=-qdot))
    assert (Mv[1] - Mv2[1]) / (2 * qhat) / (f.q_inf * b * c * c) == pytest.approx(cmq, rel=1e-9)
    pf, psf = evaluate_full(ps, f, delta_dot=qdot, hinge_point=hinge)
    assert np.allclose(pf, lin.panel_pressure(delta_dot=qdot), rtol=1e-13)


def test_lift_moment_signs():
    """α > 0: positive lift, bottom compressed; centre of pressure at mid-chord gives a
    nose-down (negative M_y) moment about the leading edge; δ LE-up acts like α."""
    nodes, quads = flat_plate()
    ps = panel_set(nodes, quads)
    f = _flow(6.0, alpha=np.radians(3.0))
    p = piston_pressure(f, ps.normals)
    n_top = ps.n_panels // 2
    assert np.all(p[n_top:] > f.p_inf) and np.all(p[:n_top] < f.p_inf)
    L = integrate_loads(ps, panel_forces(p, ps.normals, ps.areas, f.p_inf),
                        ref_point=(0, 0, 0), alpha=f.alpha)
    assert L["lift_n"] > 0 and L["drag_n"] > 0 and L["moment_y_nm"] < 0
    assert L["moment_y_nm"] == pytest.approx(-0.5 * L["normal_force_n"], rel=1e-12)
    # δ = 3° at α = 0 (surface frame) equals α = 3° at δ = 0
    p_d, _ = evaluate_full(ps, _flow(6.0), delta=np.radians(3.0), hinge_point=(0.5, 0, 0))
    assert np.allclose(p_d, p, rtol=1e-13)


# ------------------------------------------------------------------------ consistency
def test_nodal_loads_sum_to_resultants():
    rng = np.random.default_rng(1)
    nodes, quads = double_wedge(nx=10, ny=6)
    ps = panel_set(nodes, quads)
    F = rng.normal(size=(ps.n_panels, 3))
    r0 = np.array([0.3, -0.2, 0.1])
    fg = ps.nodal_loads(F)
    assert fg.shape == (ps.n_dof,)
    assert np.all(fg[3::6] == 0) and np.all(fg[4::6] == 0) and np.all(fg[5::6] == 0)
    fn = fg.reshape(-1, 6)[:, :3]
    res = integrate_loads(ps, F, ref_point=r0)
    scale = np.abs(F).sum()
    assert np.allclose(fn.sum(0), res["force"], atol=1e-13 * scale)
    assert np.allclose(np.cross(nodes - r0, fn).sum(0), res["moment"], atol=1e-13 * scale)
    # pressure loads: Cᵀ F equals −W_dispᵀ (Δp A)
    dp = rng.normal(size=ps.n_panels)
    Fp = panel_forces(dp, ps.normals, ps.areas)
    assert np.allclose(ps.nodal_loads(Fp), -(ps.N_to_panel.T @ (dp * ps.areas)),
                       atol=1e-14 * np.abs(Fp).sum())


def _setup_reduced(model="classic", n_modes=15, nx=50, ny=20):
    rng = np.random.default_rng(2)
    nodes, quads = double_wedge(nx=nx, ny=ny)
    ps = panel_set(nodes, quads)
    f = _flow(6.0, alpha=np.radians(2.0))
    hinge = np.array([0.5, 0.0, 0.0])
    edge = local_edge(f, ps.normals) if model == "local" else None
    lin = LinearizedPiston(ps, f, hinge_point=hinge, model=model, edge=edge,
                           rotation_point=(-3.0, 0.0, 0.2))
    Phi = rng.normal(size=(ps.n_dof, n_modes)) * 1e-3
    return rng, ps, f, lin, Phi, hinge, edge


@pytest.mark.parametrize("model", ["classic", "local"])
def test_reduced_equals_projected_full(model):
    """Q = Φᵀ(Cᵀ F(Φη, Φη̇)) from the pre-multiplied Ψ maps equals the full-order
    evaluation projected with Φᵀ to round-off."""
    rng, ps, f, lin, Phi, hinge, _ = _setup_reduced(model)
    red = lin.reduce(Phi)
    eta = rng.normal(size=Phi.shape[1]) * 0.1
    eta_dot = rng.normal(size=Phi.shape[1]) * 5.0
    rigid = dict(delta=np.radians(4.0), delta_dot=0.3, zdot=2.0, q=0.05)
    p_full = lin.panel_pressure(Phi @ eta, Phi @ eta_dot, **rigid)
    p_red = red.panel_pressure(eta, eta_dot, **rigid)
    assert np.allclose(p_red, p_full, rtol=1e-13)
    Q_full = Phi.T @ lin.generalized_force(Phi @ eta, Phi @ eta_dot, **rigid)
    Q_red = red.generalized_force(eta, eta_dot, **rigid)
    assert np.allclose(Q_red, Q_full, rtol=1e-10, atol=1e-12 * np.abs(Q_full).max())
    # also equals Φᵀ · nodal_loads(panel forces)
    Fp = lin.panel_forces(p_full)
    assert np.allclose(Q_red, Phi.T @ ps.nodal_loads(Fp), rtol=1e-10,
                       atol=1e-12 * np.abs(Q_full).max())
    # friction projection
    Ff = friction_forces(np.full(ps.n_panels, 2e-3), np.full(ps.n_panels, 4e4),
                         (1.0, 0.0, 0.0), ps.normals, ps.areas)
    assert np.allclose(red.project_forces(Ff), Phi.T @ ps.nodal_loads(Ff), rtol=1e-12)


@pytest.mark.parametrize("model", ["classic", "local"])
def test_linearized_kinematics_vs_exact_geometry(model):
    """Rigid inputs (δ, δ̇, ż, q) are exact; elastic kinematics converge as O(ε²)."""
    rng, ps, f, lin, Phi, hinge, edge = _setup_reduced(model, nx=12, ny=6)
    rigid = dict(delta=np.radians(6.0), delta_dot=0.4, zdot=-3.0, q=0.08)
    p_lin = lin.panel_pressure(**rigid)
    p_ex, _ = evaluate_full(ps, f, hinge_point=hinge, rotation_point=(-3.0, 0.0, 0.2),
                            model=model, edge=edge, **rigid)
    assert np.allclose(p_lin, p_ex, rtol=1e-12)
    # smooth elastic field (bending + twist) of amplitude ε
    xn, yn = ps.nodes[:, 0], ps.nodes[:, 1]
    shape = np.zeros(ps.n_dof)
    shape[2::6] = 0.02 * yn**2 + 0.03 * (xn - 0.5) * yn
    shape_dot = 50.0 * shape
    errs = []
    for eps in (0.5, 0.25, 0.125):
        pl = lin.panel_pressure(eps * shape, eps * shape_dot, **rigid)
        pe, _ = evaluate_full(ps, f, eps * shape, eps * shape_dot, hinge_point=hinge,
                              rotation_point=(-3.0, 0.0, 0.2), model=model, edge=edge,
                              **rigid)
        errs.append(np.max(np.abs(pl - pe)) / np.max(np.abs(pe - p_ex)))
    # relative error of the perturbation pressure halves with ε (second-order remainder)
    assert errs[0] < 0.01
    assert 1.5 < errs[0] / errs[1] < 2.5 and 1.5 < errs[1] / errs[2] < 2.5


def test_friction_forces():
    nodes, quads = flat_plate(nx=2, ny=2)
    ps = panel_set(nodes, quads)
    cf = np.full(ps.n_panels, 1.5e-3)
    qe = np.linspace(1e4, 2e4, ps.n_panels)
    d = np.array([np.cos(0.2), 0.0, np.sin(0.2)])
    F = friction_forces(cf, qe, d, ps.normals, ps.areas)
    assert np.allclose(np.sum(F * ps.normals, 1), 0.0, atol=1e-12)
    assert np.allclose(np.linalg.norm(F, axis=1), cf * qe * ps.areas)
    assert np.all(F[:, 0] > 0)


# ----------------------------------------------------------------------------- cost
def test_reduced_cost():
    """~2,000 panels, 15 modes: one ReducedPiston.generalized_force call (all rigid inputs)
    measured at ≈ 50–90 µs on the shared 2-core development container (numpy 2.4,
    OpenBLAS); asserted < 2 ms. Building the operators for 2,000 panels takes ≈ 10 ms
    (no Python loop over panels)."""
    t0 = time.perf_counter()
    rng, ps, f, lin, Phi, hinge, _ = _setup_reduced("classic", n_modes=15, nx=50, ny=20)
    build = time.perf_counter() - t0
    assert ps.n_panels == 2000
    red = lin.reduce(Phi)
    eta = rng.normal(size=15) * 0.1
    eta_dot = rng.normal(size=15)
    rigid = dict(delta=0.05, delta_dot=0.1, zdot=1.0, q=0.02)
    red.generalized_force(eta, eta_dot, **rigid)
    n = 300
    t0 = time.perf_counter()
    for _ in range(n):
        red.generalized_force(eta, eta_dot, **rigid)
    per_call = (time.perf_counter() - t0) / n
    print(f"\nreduced piston: {1e6 * per_call:.1f} us/call, build {1e3 * build:.1f} ms")
    assert per_call < 2e-3
    assert build < 2.0

