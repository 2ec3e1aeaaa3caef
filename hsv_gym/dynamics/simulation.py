"""Multi-rate aerothermoelastic simulation of N control-surface/fuselage systems at once.

Schedule (paper Fig. 3), per aeroelastic step Δt_AE:

1. actuator (Eq. 36) → δ⁽ⁿ⁺¹⁾, δ̇⁽ⁿ⁺¹⁾; α_net = α + α_disturbance(t) + δ (Eq. 37);
2. thermal ROM marched every Δt_HT with the surface flux held; every Δt_AT the Eckert
   heating and the skin friction are re-evaluated from the instantaneous wall temperature
   and flow, and the stiffness state (k*(T), Φᵀ F^H, Gᵀ F^H_r) is updated (kriging, E3;
   or exact assembly, E2) — "structural stiffness/thermal load updated from the current
   thermal state on the Δt_AT schedule";
3. unsteady aero loads (third-order piston theory) at the new rigid kinematics and the
   converged elastic state of the previous level;
4. partitioned coupling (Table 2): the fuselage drives, the control surface (dynamic
   Eqs. 21-23 or static Eqs. 34-35) is driven;
5. outputs: F_r^W (Eq. 24), F_r^{W/B} (Eq. 25 plus the aerodynamic load acting directly on
   the attachment), both by force summation, the pitching moment M_y^{W/B} about the
   hinge line (positive nose-up) and its quasi-static value (the CS-static solution for
   the same loads).

Initialisation (:meth:`Simulation.reset`): pre-heat with the thermal ROM (default 400 s
from T0 at the initial α_net), elastic equilibrium under thermal + aerodynamic loads,
fuselage at its static equilibrium, then time marching.

This class is a thin façade for the studies: every step runs in the compiled kernels of
:mod:`hsv_gym.dynamics.kernels` through :func:`hsv_gym.dynamics.step.advance_batch` (the
same member routine the envs call through :func:`hsv_gym.envs.kernel.control_step`); the state
is a :class:`~hsv_gym.dynamics.state.SimState` over preallocated arenas, the operators an
immutable :class:`~hsv_gym.dynamics.operators.Operators`. The batch dimension is the
first axis of every state array; N = 1 is the single simulation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from hsv_gym.atmosphere import freestream
from hsv_gym.dynamics import layout as L
from hsv_gym.dynamics.actuator import Actuator
from hsv_gym.dynamics.modes import FUSELAGE_MODES
from hsv_gym.dynamics.operators import Operators, PanelSample, build_operators
from hsv_gym.dynamics.state import SimState
from hsv_gym.dynamics.step import (
    REC_COLUMNS,
    advance_batch,
    advance_batch_serial,
    refresh_batch,
)
from hsv_gym.paper_data import CS_FUSELAGE_MASS_RATIO
from hsv_gym.rom.bundle import RomBundle

__all__ = ["Simulation", "SimState", "FlightCondition", "AlphaPulse", "SimulationError"]

CSModel = Literal["rom", "rom_exact", "static"]

_STATUS_TEXT = {L.STATUS_SECANT: "secant coupling did not converge",
                L.STATUS_NONFINITE: "non-finite simulation state",
                L.STATUS_REFRESH: "shock-expansion edge state failed in the Δt_AT refresh",
                L.STATUS_SINGULAR: "singular reduced stiffness"}


class SimulationError(RuntimeError):
    """Numerical trouble (non-finite state, coupling failure); never passed on as NaN."""


@dataclass(frozen=True)
class FlightCondition:
    """Mach [-], altitude [m], vehicle angle of attack α [rad], initial deflection [rad]."""

    mach: float
    altitude: float
    alpha: float
    delta0: float = 0.0
    T0: float = 293.0


@dataclass(frozen=True)
class AlphaPulse:
    """α_net disturbance (Sec. VI.B): +amplitude [rad] for t_start ≤ t < t_start + duration."""

    t_start: float = 0.0
    duration: float = 0.0
    amplitude: float = 0.0


@dataclass
class Simulation:
    """Batched simulator over a :class:`RomBundle`.

    Parameters
    ----------
    bundle : the ROM artifact (``hsv_gym.rom.load_or_build(cfg)``).
    n : batch size N.
    cs_model : "rom" (E3, kriging; production), "rom_exact" (E2, exact K*(T), F^H(T) and
        right-hand-side operators at the actual state, refreshed at full order between
        kernel calls; N = 1 only, slow), "static" (CS Static, Eqs. 34-35).
    fuselage : "spring" (mass-spring, Eq. 26), "rigid" (fixed mount, Sec. VI.C) or
        "prescribed" (attachment z(t) = ``base_motion(t)`` [m] at every time level from
        t = −Δt on, the Eq. 33 ROM study).
    coupling_tol, coupling_max_iter : Table 2 secant settings (default from config).
    aero : include aerodynamic loads (False for the Sec. VI.A validation).
    freeze_thermal : hold the thermal state (and stiffness) at the reset state.
    panels : a hyper-reduced sample of the aerodynamic panels (None: all panels).
    flux_sample : a DEIM sample of the surface heat flux
        (:class:`~hsv_gym.thermal.deim.FluxSample`) for the pre-heat march of
        :meth:`reset` (None: the flux on all panels). The Δt_AT refreshes during the run
        evaluate the flux (and the skin friction) on all panels.

    Δt_AT refresh: heating, friction and stiffness of a member are re-evaluated from its
    state at t_n = j Δt_AT (j ≥ 1; the reset does j = 0), at the start of the step
    t_n → t_n+1, so every step after it uses them (Fig. 2).

    Interface loads: F_r^W (the first row of Eq. 3, Eq. 24) and F_r^{W/B} (Eq. 25 plus
    the aerodynamic load acting directly on the attachment) by force summation — the
    aerodynamic resultants minus the inertia of the surface (:mod:`hsv_gym.rom.
    structural`): exact at static equilibrium whatever the basis, the exact rigid mass
    of the surface in F_r^W, and no thermal part (the thermal load is self-equilibrated).
    """

    bundle: RomBundle
    n: int = 1
    cs_model: CSModel = "rom"
    fuselage: Literal["spring", "rigid", "prescribed"] = "spring"
    coupling_tol: float | None = None
    coupling_max_iter: int | None = None
    aero: bool = True
    freeze_thermal: bool = False
    base_motion: Callable[[float], float] | None = None
    panels: PanelSample | None = None
    flux_sample: object | None = None
    state: SimState = field(init=False, repr=False)

    def __post_init__(self) -> None:
        cfg = self.bundle.cfg
        if self.cs_model not in ("rom", "rom_exact", "static"):
            raise ValueError(f"cs_model = {self.cs_model!r}; allowed: 'rom', 'rom_exact', "
                             "'static'")
        if self.fuselage not in FUSELAGE_MODES:
            raise ValueError(f"fuselage = {self.fuselage!r}; allowed: "
                             f"{', '.join(map(repr, FUSELAGE_MODES))}")
        if (self.fuselage == "prescribed") != (self.base_motion is not None):
            raise ValueError("base_motion is required with (and only with) "
                             "fuselage='prescribed'")
        if isinstance(self.n, bool) or not isinstance(self.n, int | np.integer) or self.n < 1:
            raise ValueError(f"n = {self.n!r} must be an integer >= 1")
        if self.cs_model == "rom_exact" and self.n != 1:
            raise ValueError("cs_model='rom_exact' assembles full-order matrices: use n = 1")
        t = cfg.time
        self.dt = t.dt_ae
        self.n_ht = int(round(t.dt_ht / t.dt_ae))
        self.n_at = int(round(t.dt_at / t.dt_ae))
        self.tol = cfg.coupling.tol if self.coupling_tol is None else self.coupling_tol
        self.max_iter = (cfg.coupling.max_iter if self.coupling_max_iter is None
                         else self.coupling_max_iter)
        self.actuator = Actuator.from_config(cfg.actuator, self.dt)
        b = self.bundle
        self.m = b.n_modes
        self.r_th = b.thermal.n_modes
        self.P = b.aero.n_panels
        self.ops = b.ops_ref  # reduced right-hand-side operators (E2: at the actual state)
        refresh = ("frozen" if self.freeze_thermal else
                   "external" if self.cs_model == "rom_exact" else "kriging")
        self.operators: Operators = build_operators(
            b, fuselage=self.fuselage, cs_model="static" if self.cs_model == "static" else "rom",
            refresh=refresh, aero=self.aero, thermal=not self.freeze_thermal,
            coupling_tol=self.tol, coupling_max_iter=self.max_iter, panels=self.panels)
        self._offs = self.operators.offsets()
        self._probe_names = list(b.UG_ref_probe)
        self._probe_phi = np.array([b.UG_ref_probe[k][0] for k in self._probe_names])
        self._probe_ug = np.array([b.UG_ref_probe[k][1] for k in self._probe_names])
        self._active = np.ones(self.n, dtype=bool)
        self._freestreams: dict[tuple[float, float], object] = {}
        self._no_rec = np.empty((0, self.n, 5 + self.m))
        self.state = SimState.zeros(self.n, self.operators.state_layout,
                                    self.operators.state_int_layout)

    # ------------------------------------------------------------------ helpers
    @property
    def time(self) -> np.ndarray:
        """Simulated time since reset per batch member [s]."""
        return self.state.step * self.dt

    def alpha_net(self, s: SimState | None = None, step_offset: int = 0) -> np.ndarray:
        s = self.state if s is None else s
        t = (s.step + step_offset) * self.dt
        on = (t >= s.pulse[:, 0] - 1e-12) & (t < s.pulse[:, 0] + s.pulse[:, 1] - 1e-12)
        return s.alpha + s.act[:, 0] + np.where(on, s.pulse[:, 2], 0.0)

    def _refresh(self, idx: np.ndarray, *, heating: bool, stiffness: bool,
                 factor: bool) -> None:
        """The Δt_AT refresh pieces for members ``idx`` at their current step (the same
        compiled kernels as the in-step refresh). E2 (``rom_exact``) assembles k*(T),
        F^H(T) and the right-hand-side operators at full order instead of kriging."""
        s = self.state
        idx = np.ascontiguousarray(np.asarray(idx, dtype=np.int64).reshape(-1))
        exact = stiffness and self.cs_model == "rom_exact"
        if exact:
            samp, ops = self.bundle.exact_sample(s.a[0])
            s.k[0], s.fH[0], s.gH[0] = samp.k, samp.fH, samp.gH
            self.ops = ops
            self.operators = self.operators.with_structure(ops)
        with np.errstate(all="ignore"):
            fails = refresh_batch(self.operators.W, self.operators.WI, self._offs, s.X, s.XI,
                                  idx, heating, stiffness and not exact, factor)
        if fails:
            self._raise_status(idx)

    def _freestream(self, mach: float, altitude: float):
        """Standard-atmosphere free stream, memoised per (M, h): the atmosphere call is
        the slow part of a reset (bounded: cleared beyond 256 entries)."""
        key = (float(mach), float(altitude))
        fs = self._freestreams.get(key)
        if fs is None:
            if len(self._freestreams) >= 256:
                self._freestreams.clear()
            fs = self._freestreams[key] = freestream(*key)
        return fs

    def _raise_status(self, idx: np.ndarray) -> None:
        s = self.state
        bad = [int(i) for i in idx if s.status[i] != L.STATUS_OK]
        if not bad:
            return
        code = int(s.status[bad[0]])
        if code == L.STATUS_REFRESH:  # rerun the reference to raise its descriptive error
            th = self.bundle.thermal
            i = bad[0]
            th.surface.prepare(freestream(float(s.mach[i]), float(s.altitude[i])),
                               float(self.alpha_net()[i]))
        raise SimulationError(f"{_STATUS_TEXT.get(code, f'status {code}')} at t = "
                              f"{float(self.time[bad[0]]):.4f} s (batch members {bad})")

    def _aero(self, s: SimState, delta, delta_dot, alpha_net, d, ddot, zdot):
        """Reference (numpy) piston-theory loads, used by the static equilibrium."""
        A = self.bundle.aero
        if not self.aero:
            n = d.shape[0]
            return np.zeros((n, self.m)), np.zeros((n, 2)), np.zeros((n, 2))
        v = A.normal_velocity(s.fs[:, 0], alpha_net, delta, delta_dot, zdot, d, ddot)
        dp = A.pressure_jump(v, s.fs[:, 1], s.fs[:, 2])
        return A.loads(dp, s.tau)

    # ------------------------------------------------------------------ reset
    def reset(self, flight: FlightCondition | list[FlightCondition], *,
              preheat: float | None = None, pulse: AlphaPulse | list[AlphaPulse] | None = None,
              fuselage_mass: float | np.ndarray | str | None = None,
              fuselage_stiffness: float | np.ndarray | None = None,
              fuselage_frequency_hz: float | None = None,
              thermal_state: np.ndarray | None = None,
              idx: np.ndarray | None = None) -> None:
        """Pre-heat, equilibrate and start all (or the ``idx``) batch members.

        fuselage_mass: kg, "balance" (weight = control-surface lift at the start, the
        literal reading of Sec. VI.B) or "paper_ratio" (M_f = m_CS / 0.235, the surface /
        fuselage mass ratio implied by the paper's 9.77 → 8.79 Hz,
        :data:`hsv_gym.paper_data.CS_FUSELAGE_MASS_RATIO`, m_CS the full-order surface
        mass); fuselage_frequency_hz sets K_f = M_f (2π f)² (10 Hz in the paper).
        thermal_state: POD coordinates (N, r) to start from instead of pre-heating.
        """
        cfg = self.bundle.cfg
        idx = np.arange(self.n) if idx is None else np.asarray(idx)
        flights = flight if isinstance(flight, list) else [flight] * idx.size
        pulses = pulse if isinstance(pulse, list) else [pulse or AlphaPulse()] * idx.size
        if len(flights) != idx.size or len(pulses) != idx.size:
            raise ValueError("one flight condition and pulse per reset batch member required")
        s = self.state
        preheat = cfg.time.preheat if preheat is None else float(preheat)
        for j, (i, fc, pl) in enumerate(zip(idx, flights, pulses)):
            _check_flight(fc, cfg)
            fs = self._freestream(fc.mach, fc.altitude)
            s.mach[i], s.altitude[i], s.alpha[i] = fc.mach, fc.altitude, fc.alpha
            s.fs[i] = (fs.U, fs.p, fs.a)
            s.fs_thermo[i] = (fs.T, fs.rho, fs.mach, fs.gamma, fs.R)
            s.status[i] = L.STATUS_OK
            s.max_count[i] = 0  # the temperature maxima re-anchor
            s.pulse[i] = (pl.t_start, pl.duration, pl.amplitude)
            s.act[i] = (fc.delta0, 0.0)
            s.cmd[i] = fc.delta0 * self.actuator.omega
            s.step[i] = 0
            if thermal_state is not None:
                s.a[i] = np.asarray(thermal_state)[j]
            else:
                s.a[i] = self.preheated_state(fc, preheat)
        self._refresh(idx, heating=True, stiffness=True, factor=True)
        self._equilibrate(s, idx)
        # fuselage
        g = cfg.fuselage.gravity
        if isinstance(fuselage_mass, str):
            if fuselage_mass == "balance":
                mass = np.maximum(s.F_wb[idx, 0] / g, 1.0)
            elif fuselage_mass == "paper_ratio":
                mass = np.full(idx.size, self.bundle.structure.mass_kg / CS_FUSELAGE_MASS_RATIO)
            else:
                raise ValueError(f"fuselage_mass = {fuselage_mass!r}; use kg, 'balance' or "
                                 "'paper_ratio'")
        else:
            mass = np.full(idx.size, cfg.fuselage.mass if fuselage_mass is None
                           else fuselage_mass, dtype=float)
        if fuselage_frequency_hz is not None:
            stiff = mass * (2 * math.pi * fuselage_frequency_hz) ** 2
        else:
            stiff = np.full(idx.size, cfg.fuselage.stiffness if fuselage_stiffness is None
                            else fuselage_stiffness, dtype=float)
        if np.any(mass <= 0) or np.any(stiff <= 0):
            raise ValueError("fuselage mass and stiffness must be positive")
        s.fus_mass[idx], s.fus_stiffness[idx] = mass, stiff
        if self.fuselage == "spring":
            z_eq = z_prev = (-mass * g + s.F_w[idx, 0]) / stiff
        elif self.fuselage == "rigid":
            z_eq = z_prev = np.zeros(idx.size)
        else:
            # the history level of the enforced motion is the prescribed motion itself,
            # z⁽⁻¹⁾ = z(−Δt): the attachment is already moving as prescribed at t = 0 and
            # the Eq. (20) enforced acceleration starts at z̈(0) (zero for the Eq. 33
            # sines), as Eq. (19a) assumes; z⁽⁻¹⁾ = z(0) would add a one-step velocity jump
            # of ż(0) (2.6 m/s, a ~260 g pulse for Table 4) that rings every mode
            bm = self._prescribed_motion()
            z_eq = np.full(idx.size, float(bm(0.0)))
            z_prev = np.full(idx.size, float(bm(-self.dt)))
        s.q_n[idx, 0] = z_eq
        s.q_nm1[idx, 0] = z_prev
        s.secant_updates[idx] = 0

    def preheated_state(self, flight: FlightCondition, preheat: float | None = None
                        ) -> np.ndarray:
        """Thermal POD coordinates (r,) after ``preheat`` s [default: config] at the flight
        condition's initial α + δ₀ from the uniform T0 (what :meth:`reset` starts from)."""
        cfg = self.bundle.cfg
        th = self.bundle.thermal
        _check_flight(flight, cfg)
        preheat = cfg.time.preheat if preheat is None else float(preheat)
        if preheat > 0:
            hist = th.march(float(flight.T0), preheat, cfg.time.preheat_dt,
                            (flight.mach, flight.altitude, flight.alpha + flight.delta0),
                            reconstruct=False, record_every=preheat,
                            flux_sample=self.flux_sample)
            return hist.a[-1]
        return th.project(float(flight.T0))

    def _equilibrate(self, s: SimState, idx: np.ndarray) -> None:
        """Static aeroelastic equilibrium k d = fH + f_A(d) + f_τ at rest, by Newton's
        method with backtracking on the exact aerodynamic Jacobian (converges wherever the
        equilibrium exists, also where it is unstable, e.g. a thermally buckled k*);
        raises :class:`SimulationError` if none is found."""
        n = idx.size
        delta = s.act[idx, 0]
        an = self.alpha_net(s)[idx]
        k = s.k[idx]
        fH = s.fH[idx]
        d = np.einsum("nij,nj->ni", s.kinv[idx], fH)
        sub = s.select(idx)
        A = self.bundle.aero
        zero = np.zeros(n)
        todo = np.ones(n, dtype=bool)  # per-member convergence: independent of the batch
        def residual(x):
            f = self._aero(sub, delta, zero, an, x, np.zeros_like(x), zero)[0]
            return np.einsum("nij,nj->ni", k, x) - fH - f

        with np.errstate(all="ignore"):
            r = residual(d)
            for _ in range(80):
                if self.aero:
                    Jd, _ = A.elastic_jacobians(sub.fs[:, 0], sub.fs[:, 1], sub.fs[:, 2], an,
                                                delta, d)
                    J = k - Jd
                else:
                    J = k
                try:
                    step = np.linalg.solve(J, r[:, :, None])[:, :, 0]
                except np.linalg.LinAlgError:
                    step = np.full_like(d, np.nan)
                # backtracking on |r| (the cubic pressure law makes full steps overshoot far
                # from the solution, e.g. from the purely thermal start k⁻¹ F^H)
                t = np.ones(n)
                norm0 = np.linalg.norm(r, axis=1)
                for _ls in range(30):
                    d_try = d - t[:, None] * step
                    r_try = residual(d_try)
                    ok = np.linalg.norm(r_try, axis=1) < norm0
                    if np.all(ok | ~todo):
                        break
                    t = np.where(ok | ~todo, t, 0.5 * t)
                change = np.max(np.abs(t[:, None] * step), axis=1)
                d = np.where(todo[:, None], d_try, d)
                r = np.where(todo[:, None], r_try, r)
                if np.any(todo & ~np.all(np.isfinite(d), axis=1)):
                    break
                todo &= change > 1e-12 * (1e-12 + np.max(np.abs(d), axis=1))
                if not np.any(todo):
                    break
        if np.any(todo) or not np.all(np.isfinite(d)):
            raise SimulationError(
                "static aeroelastic equilibrium not found for batch member(s) "
                f"{idx[todo | ~np.all(np.isfinite(d), axis=1)].tolist()} (Newton on the "
                "aerodynamic Jacobian did not converge)")
        f, _, res = self._aero(sub, delta, np.zeros(n), an, d, np.zeros_like(d), np.zeros(n))
        # constraint coordinates (q_1 … q_nq, δ): the driven ones at rest, δ last
        q = np.zeros((n, self.operators.dims["nq"] + 1))
        q[:, -1] = delta
        s.d_n[idx] = d
        s.d_nm1[idx] = d
        s.q_n[idx] = q
        s.q_nm1[idx] = q
        # Eq. (19): past loads consistent with the start state (zero acceleration)
        kd = np.einsum("nij,nj->ni", s.k[idx], d)
        s.f_n[idx] = kd
        s.f_nm1[idx] = kd
        s.r_n[idx] = res
        s.r_nm1[idx] = res
        # at rest the force-summation interface loads are the aerodynamic resultants
        s.F_w[idx] = res
        s.F_wb[idx] = res
        s.M_qs[idx] = res[:, 1]
        s.aero_res[idx] = res

    # ------------------------------------------------------------------ step
    def step(self, delta_cmd: np.ndarray | float) -> None:
        """Advance every batch member by one Δt_AE with commands δ_cmd (Eq. 36 input).

        Raises :class:`SimulationError` (naming the batch members) if a member's step
        fails (non-finite state, coupling failure); that member is left at its state
        before the call, the others have advanced.
        """
        self.advance(delta_cmd, 1, record=False)

    def advance(self, delta_cmd: np.ndarray | float, n_steps: int, *,
                record: bool = True) -> dict[str, np.ndarray]:
        """Advance ``n_steps`` aeroelastic steps with a held command; returns per-step
        records (n_steps, N): ``M_y`` and ``M_qs`` [N·m], ``delta`` [rad], ``F_z`` [N],
        ``z`` (attachment z) [m], and ``d`` (n_steps, N, m) the Ritz coordinates (empty
        dict with ``record=False``).

        One compiled call runs all members through their steps and their Δt_AT
        refreshes (E3); E2 (``rom_exact``) stops at each refresh for the full-order
        assembly. A failing member raises :class:`SimulationError` after the call (it is
        restored to its state before the call; the others have advanced).
        """
        if isinstance(n_steps, bool) or int(n_steps) != n_steps or n_steps < 0:
            raise ValueError(f"n_steps = {n_steps!r} must be an integer >= 0")
        n_steps = int(n_steps)
        cmd = np.ascontiguousarray(np.broadcast_to(np.asarray(delta_cmd, dtype=float),
                                                   (self.n,)))
        if not np.all(np.isfinite(cmd)):
            raise ValueError("delta_cmd must be finite")
        full = (np.empty((n_steps, self.n, 5 + self.m)) if record and n_steps
                else self._no_rec)
        j = 0
        while j < n_steps:
            k = n_steps - j
            if self.cs_model == "rom_exact" and not self.freeze_thermal:
                s = self.state
                if s.step[0] > 0 and s.step[0] % self.n_at == 0:
                    self._refresh(np.array([0]), heating=True, stiffness=True, factor=True)
                gap = (-int(s.step[0])) % self.n_at
                k = min(k, gap if gap else self.n_at)
            self._run(cmd, k, full[j:j + k] if full.shape[0] else self._no_rec)
            j += k
        if not (record and n_steps):
            return {}
        rec = {key: np.ascontiguousarray(full[:, :, c]) for c, key in enumerate(REC_COLUMNS)}
        rec["d"] = np.ascontiguousarray(full[:, :, 5:])
        return rec

    def _run(self, cmd: np.ndarray, k: int, rec: np.ndarray) -> None:
        s, o = self.state, self.operators
        if self.fuselage == "prescribed":  # attachment motion at the new levels
            zp = self._base_motion_at(float(self.time[0]) + self.dt * np.arange(1, k + 1))
        else:
            zp = np.zeros(k)
        with np.errstate(all="ignore"):
            kernel = advance_batch if self.n > 1 else advance_batch_serial
            fails = kernel(o.W, o.WI, self._offs, s.X, s.XI, cmd, self._active, k, zp, rec)
        if fails:
            self._raise_status(np.arange(self.n))

    def warm_up(self) -> None:
        """Compile (or load from numba's cache) the kernels now, leaving the state
        untouched, so a later timed run measures the simulation, not the JIT."""
        saved = self.get_state()
        try:
            self.advance(np.zeros(self.n), 1)
        except SimulationError:
            pass
        self.set_state(saved)

    def _base_motion_at(self, times: np.ndarray) -> np.ndarray:
        """``base_motion`` at ``times`` [s] → z [m]: one vectorised call when the function
        accepts arrays (returns their shape), else one call per time."""
        bm: Callable[..., Any] = self._prescribed_motion()
        try:
            with np.errstate(all="ignore"):
                z = np.asarray(bm(times), dtype=float)
            if z.shape == times.shape:
                return z
        except (TypeError, ValueError):
            pass
        return np.array([float(bm(float(t))) for t in times])

    def _prescribed_motion(self) -> Callable[[float], float]:
        """``base_motion`` (set whenever ``fuselage == "prescribed"``, checked at init)."""
        if self.base_motion is None:
            raise ValueError("base_motion is required with fuselage='prescribed'")
        return self.base_motion

    # ------------------------------------------------------------------ outputs
    def get_state(self) -> SimState:
        """Exact deep copy of the state (restore with :meth:`set_state`)."""
        return self.state.copy()

    def set_state(self, state: SimState) -> None:
        """Restore a state (copied); the step matrices are re-derived from its k*, so a
        state edited by hand (e.g. a perturbed k) is consistent."""
        if state.X.shape != self.state.X.shape:
            raise ValueError(f"state of {state.n} members; this simulation has n = {self.n}"
                             " (use with_batch)")
        self.state = state.copy()
        self._refresh(np.arange(self.n), heating=False, stiffness=False, factor=True)

    def probe_history(self, rec: dict[str, np.ndarray], kind: Literal["total", "elastic"]
                      = "total") -> dict[str, np.ndarray]:
        """Probe z displacements (n_steps, N) [m] from an :meth:`advance` record (the δ of
        the record enters the constraint motion as in :meth:`probe_z`)."""
        el = np.einsum("snk,pk->snp", rec["d"], self._probe_phi)
        if kind == "total":
            q = np.stack([rec["z"], rec["delta"]], axis=-1)
            el = el + np.einsum("snk,pk->snp", q, self._probe_ug)
        return {k: el[:, :, j] for j, k in enumerate(self._probe_names)}

    def probe_z(self, kind: Literal["total", "elastic"] = "total") -> dict[str, np.ndarray]:
        """z displacement [m] at the paper's probe nodes: total x_u (constraint + elastic,
        Eq. 8) or elastic x_u^E only."""
        s = self.state
        el = s.d_n @ self._probe_phi.T
        out = el if kind == "elastic" else el + s.q_n @ self._probe_ug.T
        return {k: out[:, j] for j, k in enumerate(self._probe_names)}

    def temperatures(self) -> dict[str, np.ndarray]:
        """Min/max temperatures [K]: all thermal nodes, skin layer, heat shield (N,)."""
        th = self.bundle.thermal
        T = th.T_mean[None, :] + self.state.a @ th.Psi.T
        sk = th.Lk_mean[None, :] + self.state.a @ th.Lk_r.T
        sh = th.Ls_mean[None, :] + self.state.a @ th.Ls_r.T
        return {"T_min": T.min(1), "T_max": T.max(1), "skin_max": sk.max(1),
                "shield_max": sh.max(1), "skin_mean": sk.mean(1)}

    def with_batch(self, n: int) -> Simulation:
        """A fresh simulation over the same bundle with batch size n."""
        return replace(self, n=n)


def _check_flight(fc: FlightCondition, cfg) -> None:
    env = cfg.envelope
    checks = [("mach", fc.mach, env.mach), ("altitude", fc.altitude, env.altitude)]
    for name, v, (lo, hi) in checks:
        if not (lo - 1e-9 <= v <= hi + 1e-9) or not math.isfinite(v):
            raise ValueError(f"flight.{name} = {v} is outside the ROM envelope [{lo}, {hi}] "
                             "(Table 3)")
    an = fc.alpha + fc.delta0
    lo, hi = env.alpha_net
    if not (lo - math.radians(2.0) <= an <= hi + math.radians(2.0)):
        raise ValueError(f"alpha + delta0 = {math.degrees(an):.3f} deg is outside the ROM "
                         f"envelope [{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg "
                         "(Table 3) by more than 2 deg")
    if not (293.0 - 1e-9 <= fc.T0 <= env.initial_temperature[1]):
        raise ValueError(f"flight.T0 = {fc.T0} K outside [293, {env.initial_temperature[1]}] K")
