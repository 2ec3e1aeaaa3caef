"""Verification of the aerothermal BC (hsv_gym.thermal.heating) and the full-order
conduction model (hsv_gym.thermal.model) on the coarse ``test`` configuration."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from scipy.optimize import brentq

from hsv_gym.atmosphere import freestream
from hsv_gym.config import load_config
from hsv_gym.flow import SIGMA_SB, eckert_heating, local_edge_state
from hsv_gym.materials import load_materials
from hsv_gym.structure.mesh import PART_BOTTOM, PART_TOP
from hsv_gym.thermal.heating import surface_heating
from hsv_gym.thermal.model import (
    ThermalDivergenceError,
    ThermalLayer,
    build_slab,
    build_thermal_model,
    table1_layers,
)

ALPHA = math.radians(2.0)
PAPER_FLIGHT = (6.5, 35000.0, ALPHA)


@pytest.fixture(scope="module")
def cfg():
    return load_config("test")


@pytest.fixture(scope="module")
def model(cfg):
    return build_thermal_model(cfg)


# ------------------------------------------------------------------ heating
def test_turning_angles_and_shock_expansion(model, cfg):
    """Facet angles of the double wedge: bottom front θ = α+φ, top front φ−α, ridge −2φ;
    front facets reproduce flow.local_edge_state, aft facets expand (p, T drop)."""
    s = model.surface
    phi = math.atan(cfg.geometry.thickness_ratio)
    th = s.turning_angles(ALPHA)
    bf = s.front & (s.surface == PART_BOTTOM)
    tf = s.front & (s.surface == PART_TOP)
    # the straight-tapered wedge facets are slightly swept: compare the x-z projection
    assert np.allclose(th[bf], ALPHA + phi, atol=2e-4)
    assert np.allclose(th[tf], phi - ALPHA, atol=2e-4)
    aft = ~s.front
    assert np.allclose(th[aft] - th[s.partner[aft]], -2 * phi, atol=4e-4)
    fs = freestream(6.5, 35000.0)
    Tw = np.full(s.n_panels, 600.0)
    res = surface_heating(s, fs, ALPHA, Tw)
    q_net, cf, q_edge, edge = res
    ref = local_edge_state(fs, th[s.front])
    assert np.allclose(edge.p_e[s.front], ref.p_e, rtol=1e-12)
    assert np.all(edge.p_e[aft] < edge.p_e[s.partner[aft]])
    assert np.all(edge.T_e[aft] < edge.T_e[s.partner[aft]])
    assert edge.p_e[bf].min() > edge.p_e[tf].max()  # windward side at α > 0
    assert np.all(cf > 0) and np.all(q_edge > 0) and np.all(np.isfinite(q_net))
    assert q_edge.shape == (s.n_panels,)


def test_prepared_fast_path_matches_reference(model):
    """The refresh fast path equals the flow.eckert_heating-based reference to 1e-12,
    and reproduces flow.eckert_heating's abrupt switch where γ ∈ {0, 1}."""
    s = model.surface
    fs = freestream(7.0, 30000.0)
    Tw = np.linspace(300.0, 1400.0, s.n_panels)
    prep = s.prepare(fs, math.radians(3.0))
    ref = surface_heating(s, fs, math.radians(3.0), Tw)
    assert np.allclose(prep.net_flux(Tw), ref.q_net, rtol=1e-12, atol=1e-9)
    cf, tau = prep.skin_friction(Tw)
    assert np.allclose(cf, ref.cf, rtol=1e-12)
    assert np.allclose(tau, cf * ref.q_edge, rtol=1e-12)
    pure = (prep.gamma_tr == 0.0) | (prep.gamma_tr == 1.0)
    ab = eckert_heating(ref.edge, s.x_run, Tw, Re_transition=s.transition_reynolds)
    assert np.allclose(ref.heating.q_conv[pure], ab.q_conv[pure], rtol=1e-12)


# ------------------------------------------------------------------ 1-D verification
def _slab_exact(x, t, L, k, a, q0, n_terms=400):
    """Carslaw & Jaeger (1959) §3.3: slab 0<x<L, flux q0 into x=0, x=L insulated, T(0)=0:
    T = q0 L/k [a t/L² + 1/3 − x/L + x²/(2L²) − 2/π² Σ exp(−n²π² a t/L²) cos(nπx/L)/n²]."""
    n = np.arange(1, n_terms + 1)[:, None]
    s = (np.exp(-(n**2) * np.pi**2 * a * t / L**2) * np.cos(n * np.pi * x[None, :] / L)
         / n**2).sum(0)
    return q0 * L / k * (a * t / L**2 + 1 / 3 - x / L + x**2 / (2 * L**2) - 2 / np.pi**2 * s)


def test_slab_step_flux_vs_carslaw_jaeger():
    """Single René-41-like slab, step flux, insulated back: < 1 % of the rise (t ≥ 0.05 τ)."""
    L, k, rho, c, q0 = 0.01, 10.0, 8000.0, 500.0, 1.0e5
    a = k / (rho * c)
    tau = L * L / a
    slab = build_slab([ThermalLayer("slab", L, k, rho, c, 20)])
    hist = slab.march(300.0, 2.0 * tau, 0.05, lambda t, Ts: q0)
    errs = []
    for t, T in zip(hist.t, hist.T):
        if t < 0.05 * tau:
            continue
        ex = _slab_exact(slab.z, t, L, k, a, q0)
        errs.append(np.max(np.abs(T - 300.0 - ex)) / ex.max())
    err = max(errs)
    print(f"\n1-D slab vs Carslaw & Jaeger: max error {100 * err:.3f} % of the rise")
    assert err < 0.01
    # energy: stored = q0 t exactly
    assert abs(slab.C @ (hist.T[-1] - 300.0) / (q0 * hist.t[-1]) - 1.0) < 1e-10


def _two_layer(n_shield, n_ins):
    mats = load_materials()
    r, m = mats["rene41"], mats["min_k"]
    return build_slab([ThermalLayer("shield", 0.0038, r.kappa, r.rho, r.cp, n_shield),
                       ThermalLayer("ins", 0.0038, m.kappa, m.rho, m.cp, n_ins)])


def test_two_layer_slab_mesh_convergence():
    """René 41 + Min-K, step flux 50 kW/m²: coarse meshes converge to a 32+64-element
    reference (same dt); error decreases monotonically, ~2nd order, and the paper
    discretisation (2 + 4 elements) is within 3 % of the rise of the reference."""
    dt, dur, q0 = 0.05, 60.0, 5.0e4
    ref = _two_layer(32, 64)
    Tr = ref.march(293.0, dur, dt, lambda t, T: q0, record_every=5.0).T
    zr = ref.z
    errs = []
    for ns, ni in ((1, 2), (2, 4), (4, 8), (8, 16)):
        sl = _two_layer(ns, ni)
        T = sl.march(293.0, dur, dt, lambda t, T: q0, record_every=5.0).T
        Ti = np.array([np.interp(sl.z, zr, row) for row in Tr])
        errs.append(np.max(np.abs(T - Ti)) / np.max(Ti - 293.0))
    print("\ntwo-layer slab errors vs fine grid:", ", ".join(f"{100 * e:.3f}%" for e in errs))
    assert all(e2 < e1 for e1, e2 in zip(errs, errs[1:]))
    assert errs[-1] < 0.5 * errs[-2]
    assert errs[1] < 0.03


def test_steady_radiative_equilibrium_vs_brentq(model, cfg):
    """Convection + radiation, adiabatic back: the steady wall temperature of the 3-layer
    stack equals the root of q_conv(T_w) = ε σ T_w⁴ (brentq) to 0.05 K."""
    s = model.surface
    prep = s.prepare(freestream(6.5, 35000.0), ALPHA)
    j = int(np.argmax(prep.convective_flux(np.full(s.n_panels, 293.0))))
    eps = cfg.layup.emissivity

    def qc(Tw):
        return float(prep.convective_flux(np.full(s.n_panels, Tw))[j])

    T_eq = brentq(lambda Tw: qc(Tw) - eps * SIGMA_SB * Tw**4, 300.0, 3000.0, xtol=1e-10)
    sl = build_slab(table1_layers(cfg)[:3])
    hist = sl.march(293.0, 20000.0, 5.0,
                    lambda t, Tw: float(prep.net_flux(np.full(s.n_panels, Tw))[j]),
                    record_every=20000.0)
    T_end = hist.T[-1]
    print(f"\nsteady equilibrium: brentq {T_eq:.3f} K, marched {T_end[0]:.3f} K")
    assert abs(T_end[0] - T_eq) < 0.05
    assert np.ptp(T_end) < 0.05  # isothermal at steady state with adiabatic back


# ------------------------------------------------------------------ full model
def test_assembly_properties(model):
    """K symmetric with zero row sums (conservation), C > 0, B columns sum to panel areas."""
    one = np.ones(model.n_dof)
    assert np.max(np.abs(model.K @ one)) < 1e-9 * abs(model.K).max()
    assert abs(model.K - model.K.T).max() < 1e-12
    assert np.all(model.C > 0)
    assert np.allclose(np.asarray(model.B.sum(axis=0)).ravel(), model.surface.area)
    lt = model.layer_temperatures(model.uniform(321.0))
    assert lt["shield"].shape == (model.mesh.n_nodes,) == lt["skin"].shape
    assert np.allclose(lt["shield"], 321.0) and np.allclose(lt["skin"], 321.0)
    assert np.allclose(model.wall_temperature(model.uniform(400.0)), 400.0)


@pytest.mark.parametrize("scheme,dt,refresh", [("backward_euler", 0.5, 0.1),
                                               ("crank_nicolson", 0.25, 1.0)])
def test_energy_balance(model, scheme, dt, refresh):
    """ΔE = ∫ net surface heat input (flux held over each refresh): 1e-9 relative."""
    T0 = model.uniform(293.0)
    h = model.march(T0, 40.0, dt, PAPER_FLIGHT, refresh_dt=refresh, record_every=40.0,
                    scheme=scheme)
    dE = model.energy(h.T[-1]) - model.energy(T0)
    assert h.heat_input > 0
    assert abs(dE / h.heat_input - 1.0) < 1e-9


def test_divergence_raises(model):
    """Non-finite or absurd temperatures raise ThermalDivergenceError, never NaN."""
    T0 = model.uniform(293.0)
    T0[3] = np.nan
    with pytest.raises(ThermalDivergenceError):
        model.march(T0, 1.0, 0.5, PAPER_FLIGHT)
    with pytest.raises(ThermalDivergenceError):
        model.march(model.uniform(6000.0), 1.0, 0.5, PAPER_FLIGHT)


def test_paper_condition_400s(model, cfg, record_property):
    """M 6.5, α_net 2°, h 35 km, 400 s from 293 K (Sec. V/VI pre-heat): skin below its
    T_max 873 K and shield below 1500 K (Table 1)."""
    h = model.march(293.0, 400.0, cfg.time.preheat_dt, PAPER_FLIGHT, record_every=400.0)
    mm = model.min_max(h.T[-1])
    print("\n400 s at M 6.5/α 2°/35 km (test config): " + ", ".join(
        f"{k} [{lo:.1f}, {hi:.1f}] K" for k, (lo, hi) in mm.items()))
    record_property("skin_max_K", mm["skin"][1])
    record_property("shield_max_K", mm["shield"][1])
    assert mm["skin"][1] < 873.0
    assert mm["shield"][1] < 1500.0
    assert mm["all"][0] > 293.0


_BUILD_WITH_WORKERS = """
import sys
import numpy as np
from hsv_gym.config import load_config
from hsv_gym.thermal.pod import build_thermal_model, collect_snapshots
model = build_thermal_model(load_config("test"))
cases = np.array([[6.5, 0.03, 35000.0, 293.0]] * 8)
print("ready", flush=True)
collect_snapshots(model, cases, 1.0e5, 0.05, None, n_workers=2, progress=False)
"""


def _children(pid: int) -> list[int]:
    import pathlib

    out = []
    for p in pathlib.Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                stat = (p / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(p.name))
    return out


def _alive(pid: int) -> bool:
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (dead, not yet reaped by init) counts as gone
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux")
@pytest.mark.parametrize("sig", ["SIGKILL", "SIGTERM"])
def test_a_killed_build_leaves_no_worker_alive(sig):
    """Regression: a ROM build stopped by SIGTERM or SIGKILL during the thermal snapshots
    left its two worker processes alive (~176 MB each, one pair still alive after 28
    minutes). The workers now die with the building process."""
    import os
    import signal
    import subprocess
    import time

    proc = subprocess.Popen([sys.executable, "-c", _BUILD_WITH_WORKERS],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    workers: list[int] = []
    try:
        assert proc.stdout.readline().strip() == "ready"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(workers) < 2:
            time.sleep(0.2)
            workers = _children(proc.pid)
        assert len(workers) >= 2, workers
        time.sleep(1.0)  # the workers are inside their runs
        os.kill(proc.pid, getattr(signal, sig))
        proc.wait(timeout=30)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.2)
        assert not any(_alive(w) for w in workers), [w for w in workers if _alive(w)]
    finally:
        if proc.poll() is None:
            proc.kill()
        for w in set(workers) | set(_children(proc.pid)):  # never leave one behind
            if _alive(w):
                os.kill(w, signal.SIGKILL)
