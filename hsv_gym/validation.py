"""Validation studies of the structural ROM (Sec. V, Table 5) and the coupling (Sec. VI.A).

* :func:`validate_coupling` — cases P1 (monolithic, full order), P2 (partitioned, full
  order) and P3 (partitioned, production ROM) of Table 6: M_f = 222,222 kg,
  K_f = 8.77e8 N/m, thermal loads held at the 400 s pre-heat state (M 6.5, α_net 2°,
  h 35 km), no aerodynamic loads, Δt = 1 ms, 1 s. Our reading of "the simulation is
  started by releasing the mass from its equilibrium position": the mass starts at rest
  with the spring unstretched (z = 0), so its weight sets it oscillating about
  z = −M_f g / K_f; the control surface starts in thermal equilibrium.
* :func:`validate_loads` — the interface loads of the reduced models at static
  equilibrium against the aerodynamic resultant they must balance (E3 and E2, over a few
  Table 3 flights), the rigid mass and hinge inertia the ROM passes to the fuselage
  against the full-order rigid-body values, and the Sec. VI.B free fuselage oscillation
  with the full-order and the E3 control surface.
* :func:`rom_accuracy_study` — cases E1 (full order), E2 (ROM, exact K*(T), F^H(T)) and
  E3 (ROM, kriging, reference-state right-hand sides) of Table 5 under the base
  excitation of Eq. (33) (Table 4: ω = 6.9, 43.2, 121.1 rad/s, μ = 0.015 m), thermal
  load held at the 400 s state, unsteady aero on, 1 s at Δt = 1 ms. The surface starts
  in static aeroelastic equilibrium, at rest relative to the attachment, and the
  attachment follows Eq. (33) at every time level including t = −Δt, so the Eq. (20)
  enforced acceleration starts at ẅ_a(0) = 0 as Eq. (19a)'s "zero initial
  acceleration" assumes. (Taking w_a(−Δt) = w_a(0) instead would start the attachment
  with a velocity jump of ẇ_a(0) = Σ μ_i ω_i = 2.6 m/s, a ~260 g one-step pulse that
  rings every mode of the undamped surface: with it the ROM error is dominated by the
  modes above 120 Hz left out of the basis and by phase drift, E3 vs E1 ≈ 14 % instead
  of 2.3 % on the paper config.)

Both return plain dicts of numbers and time histories; plotting and file output live in
:mod:`hsv_gym.plots` and the CLI.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse.linalg as spla

from hsv_gym.aero.panels import panel_set
from hsv_gym.aero.piston import LinearizedPiston, PistonFlow
from hsv_gym.atmosphere import freestream
from hsv_gym.dynamics.operators import PanelSample
from hsv_gym.dynamics.reference import FullOrderSetup, full_order_setup, march_full_order
from hsv_gym.dynamics.reference.control_surface import FullOrderCS
from hsv_gym.dynamics.reference.monolithic import MonolithicSystem
from hsv_gym.dynamics.simulation import FlightCondition, Simulation, SimulationError
from hsv_gym.hyperreduction import load_or_build as load_hr
from hsv_gym.paper_cases import VIB_ALPHA, VIB_ALTITUDE, VIB_MACH
from hsv_gym.paper_data import TABLE4
from hsv_gym.rom.bundle import RomBundle

__all__ = ["validate_coupling", "rom_accuracy_study", "validate_loads", "LOAD_CHECK_FLIGHTS",
           "heated_state", "dominant_frequency", "free_oscillation_hz",
           "TABLE4"]



def heated_state(bundle: RomBundle, mach: float = 6.5, altitude: float = 35000.0,
                 alpha_net: float = math.radians(2.0), duration: float | None = None):
    """POD coordinates after the pre-heat (default 400 s from 293 K) at a flight condition."""
    cfg = bundle.cfg
    duration = cfg.time.preheat if duration is None else duration
    hist = bundle.thermal.march(293.0, duration, cfg.time.preheat_dt,
                                (mach, altitude, alpha_net), reconstruct=False)
    return hist.a[-1]


def dominant_frequency(x: np.ndarray, dt: float) -> float:
    """Frequency of the largest non-DC FFT peak, refined by parabolic interpolation [Hz]."""
    x = np.asarray(x, float) - np.mean(x)
    n = x.size
    A = np.abs(np.fft.rfft(x * np.hanning(n)))
    k = int(np.argmax(A[1:]) + 1)
    if 1 <= k < A.size - 1:
        a, b, c = np.log(A[k - 1] + 1e-300), np.log(A[k] + 1e-300), np.log(A[k + 1] + 1e-300)
        shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
    else:
        shift = 0.0
    return float((k + shift) / (n * dt))


@dataclass(frozen=True, eq=False)
class FullOrderStatic(FullOrderSetup):
    """Full-order model at a thermal state (the :class:`FullOrderSetup`: partitioned M,
    K*(T), constraint modes U G, thermal loads, x_T = K*_uu⁻¹ F^H_u) and its static
    aeroelastic equilibrium (:func:`full_order_static`): the full-order piston theory
    ``lin`` and the equilibrium elastic displacement x_E (attachment at rest, δ = 0)."""

    lin: LinearizedPiston
    xE: np.ndarray

    def interface_load(self) -> tuple[np.ndarray, np.ndarray]:
        """(F^{W/B} by Eq. 25 plus the aerodynamic load on the attachment, the
        aerodynamic resultants Rᵀ F_A) at the equilibrium [N, N·m]; pressure loads only
        (the full-order path carries no skin friction)."""
        sm = self.structure
        full = np.zeros(sm.n_dof)
        full[sm.u_dofs] = self.xE
        FA = self.lin.generalized_force(full, None)
        eq25 = sm.G.T @ FA[sm.r_dofs] - sm.G.T @ (self.Kb["ru"] @ (self.xE - self.xT))
        return eq25, sm.rigid_field().T @ FA


def full_order_static(bundle: RomBundle, a: np.ndarray, mach: float, altitude: float,
                      alpha_net: float) -> FullOrderStatic:
    """Full-order static aeroelastic equilibrium K*_uu x = F^H_u + F_A,u(x) at the thermal
    state of POD coordinates ``a`` (fixed point on the piston-theory loads; raises
    FloatingPointError when it does not converge: no stable equilibrium)."""
    fo = full_order_setup(bundle, a)
    sm, Mb, Kb, UG, FHu, FHr, xT = fo.structure, fo.Mb, fo.Kb, fo.UG, fo.FHu, fo.FHr, fo.xT
    fs = freestream(mach, altitude)
    flow = PistonFlow(p_inf=fs.p, rho_inf=fs.rho, a_inf=fs.a, U=fs.U, gamma=fs.gamma,
                      alpha=alpha_net)
    mesh = sm.mesh
    lin = LinearizedPiston(panel_set(mesh.nodes, mesh.quads[mesh.skin_elements]), flow,
                           hinge_point=mesh.hinge_point)
    u = sm.u_dofs
    xE = xT.copy()
    full = np.zeros(sm.n_dof)
    lu_uu = spla.splu(Kb["uu"].tocsc())
    for _ in range(100):
        full[:] = 0.0
        full[u] = xE
        FA = lin.generalized_force(full, None)
        x_new = lu_uu.solve(FHu + FA[u])
        # 1e-7: the iteration stagnates at the sparse solve's round-off (~1e-11 relative on
        # the test mesh, 4e-9 to 2e-8 on the paper mesh); converged states agree to it
        converged = np.max(np.abs(x_new - xE)) <= 1e-7 * np.max(np.abs(x_new))
        xE = x_new
        if converged:
            break
    else:
        raise FloatingPointError(
            "E1: the full-order static aeroelastic equilibrium did not converge in 100 "
            f"fixed-point iterations at M {mach}, h {altitude:.0f} m (no stable equilibrium)")
    return FullOrderStatic(sm, fo.thermal, Mb, Kb, UG, FHu, FHr, xT, lin, xE)


def validate_coupling(bundle: RomBundle, duration: float = 1.0) -> dict:
    """Cases P1/P2/P3 (Table 6). Returns metrics and probe time histories."""
    cfg = bundle.cfg
    dt = cfg.time.dt_ae
    n = int(round(duration / dt))
    fz = cfg.fuselage
    a = heated_state(bundle)
    fo = full_order_setup(bundle, a)
    sm, Mb, Kb, FHu, FHr, xT = fo.structure, fo.Mb, fo.Kb, fo.FHu, fo.FHr, fo.xT
    probes = sm.mesh.probes
    pos = {int(d): i for i, d in enumerate(sm.u_dofs)}
    pidx = np.array([pos[node * 6 + 2] for node in probes.values()])
    names = ["fuselage"] + list(probes)

    # P1: monolithic
    t0 = time.perf_counter()
    mono = MonolithicSystem(Mb, Kb, sm.G[:, 0], fz.mass, fz.stiffness, fz.gravity, dt, FHr, FHu)
    Y = mono.run(np.concatenate([[0.0], xT]), n)
    w1 = time.perf_counter() - t0
    p1 = np.column_stack([Y[:, 0], Y[:, 1:][:, pidx]])

    # P2: partitioned, full order (black boxes + Table 2 secant)
    t0 = time.perf_counter()
    m2 = march_full_order(fo, n, dt, fuselage_mass=fz.mass, fuselage_stiffness=fz.stiffness,
                          gravity=fz.gravity, tol=cfg.coupling.tol,
                          max_iter=cfg.coupling.max_iter, probes=pidx)
    assert m2.probes is not None  # probes were asked for
    p2 = np.column_stack([m2.x_r, m2.probes])
    max_upd = m2.max_secant_updates
    w2 = time.perf_counter() - t0

    # P3: production ROM (E3) through the Simulation
    sim = Simulation(bundle, n=1, cs_model="rom", fuselage="spring", aero=False,
                     freeze_thermal=True)
    sim.reset(FlightCondition(6.5, 35000.0, math.radians(2.0)), thermal_state=a[None, :],
              fuselage_mass=fz.mass, fuselage_stiffness=fz.stiffness)
    s = sim.state
    s.z[:] = 0.0  # released at rest from the unstretched-spring position
    s.z_prev[:] = 0.0
    t0 = time.perf_counter()
    rows3 = []
    upd3 = 0
    for k in range(n + 1):
        pz = sim.probe_z("total")
        rows3.append([float(sim.state.z[0])] + [float(pz[p][0]) for p in probes])
        if k < n:
            sim.step(0.0)
            upd3 = max(upd3, int(sim.state.secant_updates.max()))
    p3 = np.array(rows3)
    w3 = time.perf_counter() - t0

    rel12 = float(np.max(np.abs(p1 - p2)) / np.max(np.abs(p1)))
    rms = lambda x: np.sqrt(np.mean(x**2, axis=0))  # noqa: E731
    nrmse23 = rms(p3 - p2) / np.maximum(rms(p2), 1e-300)
    # stricter: error of the motion about the start state, relative to that motion
    nrmse23_dyn = rms((p3 - p3[0]) - (p2 - p2[0])) / np.maximum(rms(p2 - p2[0]), 1e-300)
    f_fus = dominant_frequency(p2[:, 0], dt)
    return {
        "p1_vs_p2_max_rel_diff": rel12,
        "p2_vs_p3_nrmse": float(np.max(nrmse23)),
        "p2_vs_p3_nrmse_per_probe": dict(zip(names, map(float, nrmse23))),
        "p2_vs_p3_nrmse_motion_per_probe": dict(zip(names, map(float, nrmse23_dyn))),
        "max_secant_updates": int(max(max_upd, upd3)),
        "fuselage_freq_hz": f_fus,
        "fuselage_uncoupled_freq_hz": math.sqrt(fz.stiffness / fz.mass) / (2 * math.pi),
        "wall_time_s": {"P1": w1, "P2": w2, "P3": w3},
        "t": (np.arange(n + 1) * dt).tolist(),
        "probes": names,
        "P1": p1.tolist(), "P2": p2.tolist(), "P3": p3.tolist(),
    }


def _base_motion(t):
    """Eq. (33) attachment motion w_a(t) [m] (Table 4), for scalar or array t [s]."""
    return sum(mu * np.sin(w * np.asarray(t, dtype=float)) for w, mu in TABLE4)


def rom_accuracy_study(bundle: RomBundle, duration: float = 1.0, mach: float = 6.5,
                       altitude: float = 35000.0, alpha_net: float = math.radians(2.0)) -> dict:
    """Cases E1/E2/E3 (Table 5) under the Eq. (33) base excitation. See module doc."""
    cfg = bundle.cfg
    dt = cfg.time.dt_ae
    n = int(round(duration / dt))
    a = heated_state(bundle, mach, altitude, alpha_net)
    fc = FlightCondition(mach, altitude, alpha_net)
    out: dict = {"t": (np.arange(n + 1) * dt).tolist()}
    sm = bundle.structure
    probes = sm.mesh.probes
    names = list(probes)

    # E2 / E3: reduced, prescribed attachment motion, thermal state held; E3_HR: E3 with
    # the envs' hyper-reduced pressure loads (hsv_gym.hyperreduction), when it passed

    hr = load_hr(bundle)
    hr_sample = hr.sample if hr.accepted else None
    cases: list[tuple[str, Literal["rom", "rom_exact"], PanelSample | None]] = [
        ("E2", "rom_exact", None), ("E3", "rom", None)]
    if hr_sample is not None:
        cases.append(("E3_HR", "rom", hr_sample))
    for case, model, panels in cases:
        sim = Simulation(bundle, n=1, cs_model=model, fuselage="prescribed",
                         base_motion=_base_motion, freeze_thermal=True, panels=panels)
        sim.reset(fc, thermal_state=a[None, :])
        load0 = sim.state.F_wb[0].copy()
        tot0 = [float(v[0]) for v in sim.probe_z("total").values()]
        el0 = [float(v[0]) for v in sim.probe_z("elastic").values()]
        sim.warm_up()
        start = sim.get_state()
        wall = math.inf
        for _ in range(3 if model == "rom" else 1):  # E3: best of three (shared machine)
            sim.set_state(start)
            t0 = time.perf_counter()
            rec = sim.advance(0.0, n)  # compiled path where available (E3)
            wall = min(wall, time.perf_counter() - t0)
        tot = [tot0] + np.column_stack([v[:, 0] for v in
                                         sim.probe_history(rec, "total").values()]).tolist()
        el = [el0] + np.column_stack([v[:, 0] for v in
                                       sim.probe_history(rec, "elastic").values()]).tolist()
        loads = np.vstack([load0, np.column_stack([rec["F_z"][:, 0], rec["M_y"][:, 0]])])
        out[case] = {"total": tot, "elastic": el, "wall_time_s": wall,
                     "loads": loads.tolist()}

    # E1: full order, same schedule (aero from the previous elastic state, Fig. 3)
    fo = full_order_static(bundle, a, mach, altitude, alpha_net)
    sm, Mb, Kb, UG, FHu, xT, lin, xE = (fo.structure, fo.Mb, fo.Kb, fo.UG, fo.FHu, fo.xT, fo.lin,
                                        fo.xE)
    n_dof = sm.n_dof
    u, r = sm.u_dofs, sm.r_dofs
    full = np.zeros(n_dof)
    cs = FullOrderCS(Mb, Kb, sm.G, UG, dt, n_interface=1)
    cs.initialise(xE, np.array([_base_motion(0.0), 0.0]), np.zeros(2),
                  q_prev=np.array([_base_motion(-dt), 0.0]))  # as the Simulation does
    pos = {int(d): i for i, d in enumerate(u)}
    pidx = np.array([pos[node * 6 + 2] for node in probes.values()])
    t0 = time.perf_counter()
    tot, el = [[*(UG[pidx] @ cs.state.q_n + xE[pidx])]], [list(xE[pidx])]
    x_prev = xE.copy()
    # F^{W/B} of the full-order model, Eq. (25) plus the aerodynamic load on the
    # attachment, in the three-level form of Eq. (24) (centred at level n like the
    # scheme): −Gᵀ K*_ru (x̄_u^E − x_{u,T}^E) + Gᵀ F̄_A,r. Levels: x_u^E and Gᵀ F_A,r.
    full[:] = 0.0
    full[u] = xE
    GKru = sm.G.T @ Kb["ru"]
    x_lev = [xE.copy(), xE.copy()]
    g_lev = [sm.G.T @ lin.generalized_force(full, None)[r]] * 2
    loads_fo = [GKru @ (xT - xE) + g_lev[-1]]
    for k in range(n):
        xn = cs.state.d_n
        full[:] = 0.0
        full[u] = xn
        vel = np.zeros(n_dof)
        vel[u] = (xn - x_prev) / dt
        zdot = (cs.state.q_n[0] - cs.state.q_nm1[0]) / dt
        FA = lin.generalized_force(full, vel, zdot=zdot)
        cs.set_next_loads(FHu + FA[u], np.zeros(2), 0.0)
        cs.trial(np.array([_base_motion((k + 1) * dt)]))
        cs.accept()
        x_prev = xn
        xE1 = cs.state.d_n
        x_lev.append(xE1.copy())
        g_lev.append(sm.G.T @ FA[r])
        xbar = (x_lev[-1] + x_lev[-2] + x_lev[-3]) / 3.0
        loads_fo.append(GKru @ (xT - xbar) + (g_lev[-1] + g_lev[-2] + g_lev[-3]) / 3.0)
        del x_lev[0], g_lev[0]
        tot.append(list(UG[pidx] @ cs.state.q_n + xE1[pidx]))
        el.append(list(xE1[pidx]))
    out["E1"] = {"total": tot, "elastic": el, "wall_time_s": time.perf_counter() - t0,
                 "loads": np.array(loads_fo).tolist()}

    def per_probe(case: str, kind: str) -> np.ndarray:
        ref = np.array(out["E1"][kind])
        x = np.array(out[case][kind])
        return (np.sqrt(np.mean((x - ref) ** 2, 0))
                / np.maximum(np.sqrt(np.mean(ref**2, 0)), 1e-300))

    def nrmse(case: str, kind: str) -> float:
        return float(np.max(per_probe(case, kind)))

    def load_nrmse(case: str) -> list[float]:
        """NRMSE of (F_z, M_y) of F^{W/B} against E1's Eq. (25) loads."""
        ref, x = np.array(out["E1"]["loads"]), np.array(out[case]["loads"])
        return (np.sqrt(np.mean((x - ref) ** 2, 0))
                / np.maximum(np.sqrt(np.mean(ref**2, 0)), 1e-300)).tolist()

    out.update({
        "probes": names,
        "e2_vs_e1_nrmse": nrmse("E2", "total"),
        "e3_vs_e1_nrmse": nrmse("E3", "total"),
        "e2_vs_e1_nrmse_elastic": nrmse("E2", "elastic"),
        "e3_vs_e1_nrmse_elastic": nrmse("E3", "elastic"),
        "e2_vs_e1_nrmse_per_probe": dict(zip(names, per_probe("E2", "total").tolist())),
        # interface load F^{W/B} (F_z, M_y) of the reduced models vs full order
        "e2_vs_e1_load_nrmse": load_nrmse("E2"),
        "e3_vs_e1_load_nrmse": load_nrmse("E3"),
        "e3_vs_e1_nrmse_per_probe": dict(zip(names, per_probe("E3", "total").tolist())),
        "speedup_e3_vs_e1": out["E1"]["wall_time_s"] / max(out["E3"]["wall_time_s"], 1e-12),
    })
    if "E3_HR" in out and hr_sample is not None:
        out.update({
            "e3hr_vs_e1_nrmse": nrmse("E3_HR", "total"),
            "e3hr_panels": int(hr_sample.index.size),
            "speedup_e3hr_vs_e1": (out["E1"]["wall_time_s"]
                                   / max(out["E3_HR"]["wall_time_s"], 1e-12)),
        })
    return out


#: (Mach, altitude [m], α_net [rad]) of :func:`validate_loads`: the Sec. VI.B flight and
#: four Table 3 corners/edges away from the full-order-buckled hot, high-q corner
LOAD_CHECK_FLIGHTS: tuple[tuple[float, float, float], ...] = (
    (6.5, 35000.0, math.radians(2.0)), (5.0, 25000.0, math.radians(4.0)),
    (5.0, 45000.0, 0.0), (8.0, 45000.0, math.radians(4.0)), (6.5, 40000.0, 0.0))


def free_oscillation_hz(bundle, a: np.ndarray, M_f: float, n_steps: int = 1024) -> dict:
    """Fuselage frequency of the free coupled oscillation (no aero, thermal state held,
    released from the unstretched spring as in Sec. VI.A, at the Sec. VI.B flight
    condition) with the full-order control surface (the P2 path of
    :func:`validate_coupling`) and with the E3 ROM: isolates how much CS inertia each
    model passes to the fuselage [Hz]."""
    cfg = bundle.cfg
    dt = cfg.time.dt_ae
    K_f = M_f * (2 * math.pi * 10.0) ** 2
    fo = march_full_order(full_order_setup(bundle, a), n_steps, dt, fuselage_mass=M_f,
                          fuselage_stiffness=K_f, gravity=cfg.fuselage.gravity,
                          tol=cfg.coupling.tol, max_iter=cfg.coupling.max_iter)
    z_fo = fo.x_r[:, 0]
    sim = Simulation(bundle, n=1, cs_model="rom", fuselage="spring", aero=False,
                     freeze_thermal=True)
    sim.reset(FlightCondition(VIB_MACH, VIB_ALTITUDE, VIB_ALPHA), thermal_state=a[None, :],
              fuselage_mass=M_f, fuselage_stiffness=K_f)
    sim.state.z[:] = 0.0
    sim.state.z_prev[:] = 0.0
    z_rom = [0.0]
    for _ in range(n_steps):
        sim.step(0.0)
        z_rom.append(float(sim.state.z[0]))
    return {"full_order": dominant_frequency(z_fo, dt),
            "rom": dominant_frequency(np.array(z_rom), dt)}


def validate_loads(bundle: RomBundle,
                   flights: tuple[tuple[float, float, float], ...] = LOAD_CHECK_FLIGHTS,
                   *, exact: bool = True, free_oscillation: bool = True,
                   full_order: bool = True) -> dict:
    """Interface-load consistency of the reduced models.

    For each flight (pre-heat 400 s from 293 K, elastic equilibrium at rest, rigid
    mount): the relative differences of the interface load F^{W/B} (z force F_z, hinge
    moment M_y) from the aerodynamic resultant it must balance, for E3 (kriged k*) and,
    with ``exact``, E2 (exact k* at the state; full-order assembly, ~5 s per flight).
    Then the z mass and hinge inertia the ROM's interface load carries below the CS
    modes (A_qq) against the full-order rigid-body values Rᵀ M R, and, with
    ``free_oscillation``, the Sec. VI.B fuselage frequency (M_f g = CS lift, K_f for
    10 Hz, no aero, released from the unstretched spring) with the full-order and the E3
    control surface (:func:`free_oscillation_hz`). With
    ``full_order``, the first flight's loads are also compared with the full-order
    model's (Eq. 25 at its own static equilibrium, :func:`full_order_static`; pressure
    loads only, the reduced ones without their skin-friction part): ``full_order``
    holds them and the relative differences ``e3_fz_rel_err`` … — the error of the
    reduced static deformation, not of the load recovery. Flights whose equilibrium
    does not exist (thermally buckled) are listed under ``skipped``.
    """
    cfg = bundle.cfg
    per_flight: list[dict] = []
    skipped: list[dict] = []
    worst = {"fz_rel_err": 0.0, "my_rel_err": 0.0}
    for mach, alt, an in flights:
        fc = FlightCondition(mach, alt, an)
        a = heated_state(bundle, mach, alt, an)
        row: dict = {"mach": mach, "altitude_km": alt / 1e3, "alpha_net_deg": math.degrees(an)}
        try:
            models: tuple[tuple[str, Literal["rom", "rom_exact"]], ...] = (
                ("E3", "rom"), ("E2", "rom_exact"))
            for case, model in models[: 2 if exact else 1]:
                sim = Simulation(bundle, n=1, cs_model=model, fuselage="rigid",
                                 freeze_thermal=True)
                sim.reset(fc, thermal_state=a[None, :])
                F = sim.state.F_wb[0]
                res = sim.state.aero_res[0]
                err = np.abs(F - res) / np.maximum(np.abs(res), 1e-300)
                tau = sim.state.rtau[0]
                row[case] = {"F_z_N": float(F[0]), "M_y_Nm": float(F[1]),
                             "resultant_F_z_N": float(res[0]),
                             "resultant_M_y_Nm": float(res[1]),
                             "friction_F_z_N": float(tau[0]), "friction_M_y_Nm": float(tau[1]),
                             "fz_rel_err": float(err[0]), "my_rel_err": float(err[1])}
                worst["fz_rel_err"] = max(worst["fz_rel_err"], float(err[0]))
                worst["my_rel_err"] = max(worst["my_rel_err"], float(err[1]))
        except SimulationError as exc:
            skipped.append({**row, "reason": str(exc)})
            continue
        per_flight.append(row)
    sm = bundle.structure
    R = sm.rigid_field()
    rigid = R.T @ (sm.M @ R)
    A = bundle.ops_ref.A_qq
    out: dict = {
        "fz_rel_err": worst["fz_rel_err"], "my_rel_err": worst["my_rel_err"],
        "cases": ["E3", "E2"] if exact else ["E3"],
        "cs_mass_seen_kg": float(A[0, 0]), "cs_mass_rigid_kg": float(rigid[0, 0]),
        "cs_mass_rel_err": float(abs(A[0, 0] - rigid[0, 0]) / rigid[0, 0]),
        "hinge_inertia_seen_kgm2": float(A[1, 1]),
        "hinge_inertia_rigid_kgm2": float(rigid[1, 1]),
        "hinge_inertia_rel_err": float(abs(A[1, 1] - rigid[1, 1]) / rigid[1, 1]),
        "flights": per_flight, "skipped": skipped,
    }
    if full_order and per_flight:
        row = per_flight[0]
        fl = flights[0]
        fo = full_order_static(bundle, heated_state(bundle, *fl), *fl)
        eq25, res_fo = fo.interface_load()
        cmp: dict = {"mach": fl[0], "altitude_km": fl[1] / 1e3,
                     "alpha_net_deg": math.degrees(fl[2]),
                     "F_z_N": float(eq25[0]), "M_y_Nm": float(eq25[1]),
                     "resultant_F_z_N": float(res_fo[0]), "resultant_M_y_Nm": float(res_fo[1])}
        for case in out["cases"]:
            r = row[case]
            p = np.array([r["F_z_N"] - r["friction_F_z_N"], r["M_y_Nm"] - r["friction_M_y_Nm"]])
            e = np.abs(p - eq25) / np.maximum(np.abs(eq25), 1e-300)
            cmp[f"{case.lower()}_fz_rel_err"] = float(e[0])
            cmp[f"{case.lower()}_my_rel_err"] = float(e[1])
        out["full_order"] = cmp
    if free_oscillation:  # the Sec. VI.B setup: M 6.5, 35 km, α_net 2°, M_f g = CS lift
        a = heated_state(bundle)
        sim = Simulation(bundle, n=1, cs_model="rom", fuselage="rigid", freeze_thermal=True)
        sim.reset(FlightCondition(6.5, 35000.0, math.radians(2.0)), thermal_state=a[None, :])
        M_f = max(float(sim.state.F_wb[0, 0]) / cfg.fuselage.gravity, 1.0)
        f = free_oscillation_hz(bundle, a, M_f)
        out["vib_fuselage_mass_kg"] = M_f
        out["vib_fuselage_freq_full_order_hz"] = f["full_order"]
        out["vib_fuselage_freq_rom_hz"] = f["rom"]
        out["vib_fuselage_freq_rel_err"] = abs(f["rom"] - f["full_order"]) / f["full_order"]
    return out
