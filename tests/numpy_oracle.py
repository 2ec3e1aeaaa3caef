"""TEST ORACLE (not product code): the round-1 numpy transcription of the coupled step.

Frozen copy of ``hsv_gym/dynamics/simulation.py`` as it was before the compiled step
replaced it (numpy path only), kept so tests can check the compiled kernels against an
independent, line-by-line numpy implementation of Eqs. (18)-(29), (34)-(36).

Original docstring: multi-rate aerothermoelastic simulation of N systems at once.

Schedule (paper Fig. 3, DESIGN §3.5), per aeroelastic step Δt_AE:

1. actuator (Eq. 36) → δ⁽ⁿ⁺¹⁾, δ̇⁽ⁿ⁺¹⁾; α_net = α + α_disturbance(t) + δ (Eq. 37);
2. thermal ROM marched every Δt_HT with the surface flux held; every Δt_AT the Eckert
   heating and the skin friction are re-evaluated from the instantaneous wall temperature
   and flow, and the stiffness state (k*(T), Φᵀ F^H, Gᵀ F^H_r) is updated (kriging, E3;
   or exact assembly, E2) — "structural stiffness/thermal load updated from the current
   thermal state on the Δt_AT schedule";
3. unsteady aero loads (third-order piston theory) at the new rigid kinematics and the
   converged elastic state of the previous level;
4. partitioned coupling (Table 2, vectorised over the batch): the fuselage drives, the
   control surface (dynamic Eqs. 21-23 or static Eqs. 34-35) is driven;
5. outputs: F_r^W (Eq. 24), F_r^{W/B} (Eq. 25 plus the aerodynamic load acting directly on
   the attachment), the pitching moment M_y^{W/B} about the hinge line (positive nose-up)
   and its quasi-static value (the CS-static solution for the same loads).

Initialisation (:meth:`Simulation.reset`): pre-heat with the thermal ROM (default 400 s
from T0 at the initial α_net), elastic equilibrium under thermal + aerodynamic loads,
fuselage at its static equilibrium, then time marching.

The batch dimension is the first axis of every state array; N = 1 is the single
simulation. Everything per step is reduced (O(m²) structural, O(P·m) aero).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import Literal

import numpy as np

from hsv_gym.atmosphere import freestream
from hsv_gym.dynamics.actuator import Actuator
from hsv_gym.rom.bundle import RomBundle

__all__ = ["Simulation", "SimState", "FlightCondition", "AlphaPulse", "SimulationError"]

CSModel = Literal["rom", "rom_exact", "static"]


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
class SimState:
    """Complete simulator state (arrays with the batch as first axis)."""

    step: np.ndarray  # (N,) int
    act: np.ndarray  # (N, 2) δ, δ̇
    cmd: np.ndarray  # (N,)
    a: np.ndarray  # (N, r) thermal POD coordinates
    g_th: np.ndarray  # (N, r) held thermal increment
    tau: np.ndarray  # (N, P) held skin-friction shear [Pa]
    d_n: np.ndarray
    d_nm1: np.ndarray
    q_n: np.ndarray  # (N, 2) z, δ
    q_nm1: np.ndarray
    f_n: np.ndarray
    f_nm1: np.ndarray
    g_n: np.ndarray
    g_nm1: np.ndarray
    k: np.ndarray  # (N, m, m)
    fH: np.ndarray
    gH: np.ndarray
    F_wb: np.ndarray  # (N, 2) last F^{W/B} on (z, δ)
    F_w: np.ndarray  # (N, 2) last F^W
    M_qs: np.ndarray  # (N,) last quasi-static moment
    aero_res: np.ndarray  # (N, 2) aero resultants (F_z, M_y)
    secant_updates: np.ndarray  # (N,) int
    mach: np.ndarray
    altitude: np.ndarray
    alpha: np.ndarray
    pulse: np.ndarray  # (N, 3) t_start, duration, amplitude
    fus_mass: np.ndarray
    fus_stiffness: np.ndarray
    fs: np.ndarray  # (N, 3) U, p_inf, a_inf

    def copy(self) -> SimState:
        return SimState(**{f.name: np.array(getattr(self, f.name), copy=True)
                           for f in fields(self)})

    def select(self, idx: np.ndarray | slice) -> SimState:
        return SimState(**{f.name: np.array(getattr(self, f.name)[idx], copy=True)
                           for f in fields(self)})


@dataclass
class Simulation:
    """Batched simulator over a :class:`RomBundle`.

    Parameters
    ----------
    bundle : the ROM artifact (``hsv_gym.rom.load_or_build(cfg)``).
    n : batch size N.
    cs_model : "rom" (E3, kriging; production), "rom_exact" (E2, exact K*(T), F^H(T),
        N = 1 only, slow), "static" (CS Static, Eqs. 34-35).
    fuselage : "spring" (mass-spring, Eq. 26), "rigid" (fixed mount, Sec. VI.C) or
        "prescribed" (attachment z(t) = ``base_motion(t)`` [m] at every time level from
        t = −Δt on, the Eq. 33 ROM study).
    coupling_tol, coupling_max_iter : Table 2 secant settings (default from config).
    aero : include aerodynamic loads (False for the Sec. VI.A validation).
    freeze_thermal : hold the thermal state (and stiffness) at the reset state.
    backend : engine of the steps of :meth:`advance`: "numba" (compiled kernel
        :mod:`hsv_gym.dynamics.fast`; the Δt_AT refreshes stay in numpy), "numpy" (the
        reference implementation, also used by :meth:`step`), "auto" = numba when
        installed and applicable.

    Δt_AT refresh: heating, friction and stiffness of a member are re-evaluated from its
    state at t_n = j Δt_AT (j ≥ 1; the reset does j = 0), at the start of the step
    t_n → t_n+1, so every step after it uses them (Fig. 2).

    Interface load convention: F_r^W (Eq. 24) is evaluated on the elastic motion relative
    to the static thermal deformation d_T = k*⁻¹ Φᵀ F^H (as Eq. 25 does for F_r^{W/B}):
    thermal loads are self-equilibrated and exert no net force on the fuselage. In the
    full-order model this holds identically; in the ROM it removes the modal-truncation
    residual of the (large, restrained) thermal reaction, which would otherwise appear as
    a spurious static force on the fuselage.
    """

    bundle: RomBundle
    n: int = 1
    cs_model: CSModel = "rom"
    fuselage: Literal["spring", "rigid"] = "spring"
    coupling_tol: float | None = None
    coupling_max_iter: int | None = None
    aero: bool = True
    freeze_thermal: bool = False
    base_motion: Callable[[float], float] | None = None
    backend: Literal["auto", "numpy", "numba"] = "auto"
    state: SimState = field(init=False, repr=False)

    def __post_init__(self) -> None:
        cfg = self.bundle.cfg
        if self.cs_model not in ("rom", "rom_exact", "static"):
            raise ValueError(f"cs_model = {self.cs_model!r}; allowed: 'rom', 'rom_exact', "
                             "'static'")
        if self.fuselage not in ("spring", "rigid", "prescribed"):
            raise ValueError(f"fuselage = {self.fuselage!r}; allowed: 'spring', 'rigid', "
                             "'prescribed'")
        if (self.fuselage == "prescribed") != (self.base_motion is not None):
            raise ValueError("base_motion is required with (and only with) "
                             "fuselage='prescribed'")
        if self.n < 1:
            raise ValueError(f"n = {self.n} must be >= 1")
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
        self.ops = b.ops_ref
        th = b.thermal
        self._G_th, self._H_th = th.step_operators(self.dt * self.n_ht, 1.0)
        self._HB = self._H_th @ th.B_r
        self._Hf = self._H_th @ th.f0
        self._probe_names = list(b.UG_ref_probe)
        self._probe_phi = np.array([b.UG_ref_probe[k][0] for k in self._probe_names])
        self._probe_ug = np.array([b.UG_ref_probe[k][1] for k in self._probe_names])
        HAVE_NUMBA = False

        if self.backend not in ("auto", "numpy", "numba"):
            raise ValueError(f"backend = {self.backend!r}; allowed: 'auto', 'numpy', 'numba'")
        fast_ok = self.n_ht == 1 and self.cs_model in ("rom", "static")
        if self.backend == "numba" and not (HAVE_NUMBA and fast_ok):
            raise ValueError("backend='numba' needs numba installed, dt_ht = dt_ae and "
                             "cs_model 'rom' or 'static'")
        self._use_fast = self.backend != "numpy" and HAVE_NUMBA and fast_ok
        if self._use_fast:
            raise AssertionError("the oracle has no compiled path")
        self._freestreams: dict[tuple[float, float], object] = {}
        self.state = self._empty_state()

    # ------------------------------------------------------------------ helpers
    def _empty_state(self) -> SimState:
        N, m, r, P = self.n, self.m, self.r_th, self.P
        z = lambda *s: np.zeros((N, *s))  # noqa: E731
        return SimState(step=np.zeros(N, dtype=np.int64), act=z(2), cmd=z(), a=z(r),
                        g_th=z(r), tau=z(P), d_n=z(m), d_nm1=z(m), q_n=z(2), q_nm1=z(2),
                        f_n=z(m), f_nm1=z(m), g_n=z(2), g_nm1=z(2), k=z(m, m), fH=z(m),
                        gH=z(2), F_wb=z(2), F_w=z(2), M_qs=z(), aero_res=z(2),
                        secant_updates=np.zeros(N, dtype=np.int64), mach=z(), altitude=z(),
                        alpha=z(), pulse=z(3), fus_mass=z(), fus_stiffness=z(), fs=z(3))

    @property
    def time(self) -> np.ndarray:
        """Simulated time since reset per batch member [s]."""
        return self.state.step * self.dt

    def alpha_net(self, s: SimState | None = None, step_offset: int = 0) -> np.ndarray:
        s = self.state if s is None else s
        t = (s.step + step_offset) * self.dt
        on = (t >= s.pulse[:, 0] - 1e-12) & (t < s.pulse[:, 0] + s.pulse[:, 1] - 1e-12)
        return s.alpha + np.where(on, s.pulse[:, 2], 0.0) + s.act[:, 0]

    def _stiffness(self, s: SimState, idx: np.ndarray) -> None:
        """Update k*, Φᵀ F^H, Gᵀ F^H_r from the thermal state of batch members idx."""
        if self.cs_model == "rom_exact":
            samp, ops = self.bundle.exact_sample(s.a[0])
            s.k[0], s.fH[0], s.gH[0] = samp.k, samp.fH, samp.gH
            self.ops = ops  # E2: right-hand-side operators at the actual state too
        else:
            K, fH, gH = self.bundle.surrogate_batch(s.a[idx])
            s.k[idx], s.fH[idx], s.gH[idx] = K, fH, gH
        self._factor(s, None if self.cs_model == "rom_exact" else idx)

    def _factor(self, s: SimState, idx: np.ndarray | None = None) -> None:
        """Step matrices H1⁻¹, H3, H4 (Eqs. 22a, c, d), k*⁻¹ and the static thermal
        deformation d_T of all members, or only of the members ``idx`` (a refresh)."""
        m = self.m
        dt2 = self.dt**2
        I = np.eye(m)
        k = s.k if idx is None else s.k[idx]
        # optional modal viscous damping c = 2 ζ √k_ii (mass-normalised basis); the paper
        # uses none (ζ = 0): then H1, H3, H4 are exactly Eqs. (22a, c, d)
        zeta = self.bundle.cfg.rom.structural_damping
        kd = np.sqrt(np.clip(np.einsum("nii->ni", k), 0.0, None))
        C = (2.0 * zeta * kd)[:, :, None] * I[None] / (2.0 * self.dt)
        H1 = I / dt2 + C + k / 3.0
        try:
            H1inv = np.linalg.inv(H1)
            kinv = np.linalg.inv(k)
        except np.linalg.LinAlgError as err:
            raise SimulationError(f"singular reduced stiffness: {err}") from None
        H3 = 2 * I / dt2 - k / 3.0
        H4 = -I / dt2 + C - k / 3.0
        fH = s.fH if idx is None else s.fH[idx]
        dT = np.einsum("nij,nj->ni", kinv, fH)
        if idx is None:
            self._H1inv, self._kinv, self._H3, self._H4, self._dT = H1inv, kinv, H3, H4, dT
        else:
            if getattr(self, "_H1inv", None) is None or self._H1inv.shape[0] != self.n:
                N = self.n  # first (partial) reset: members not reset yet stay zero
                self._H1inv, self._kinv = np.zeros((N, m, m)), np.zeros((N, m, m))
                self._H3, self._H4, self._dT = np.zeros((N, m, m)), np.zeros((N, m, m)), \
                    np.zeros((N, m))
            self._H1inv[idx], self._kinv[idx], self._H3[idx] = H1inv, kinv, H3
            self._H4[idx], self._dT[idx] = H4, dT

    def _refresh_due(self, s: SimState) -> None:
        """Δt_AT refresh (heating, friction, stiffness) of the members whose step count is a
        positive multiple of n_at, at the start of their next step (t = t_n; the reset
        did the one at t = 0). Every step runs this once, before it advances."""
        if self.freeze_thermal:
            return
        due = np.flatnonzero(((s.step % self.n_at) == 0) & (s.step > 0))
        if due.size:
            self._heating(s, due)
            self._stiffness(s, due)

    def _steps_to_refresh(self, s: SimState) -> int:
        """Steps that can run before some member is due for a refresh (>= 1)."""
        gap = (-s.step) % self.n_at
        return int(np.min(np.where(gap == 0, self.n_at, gap)))

    def _heating(self, s: SimState, idx: np.ndarray) -> None:
        """Re-evaluate surface flux and friction (Δt_AT refresh) for members idx."""
        th = self.bundle.thermal
        an = self.alpha_net(s)
        for i in idx:
            key = (float(s.mach[i]), float(s.altitude[i]))
            fs = self._freestreams.get(key)
            if fs is None:  # the standard-atmosphere call is the slow part: memoise it
                if len(self._freestreams) > 256:
                    self._freestreams.clear()
                fs = self._freestreams[key] = freestream(*key)
            prep = th.surface.prepare(fs, float(an[i]))
            Tw = th.Tw_mean + th.P_r @ s.a[i]
            if not np.all(np.isfinite(Tw)):
                raise SimulationError(f"non-finite wall temperature (batch member {i})")
            q, s.tau[i] = prep.flux_and_shear(Tw)
            s.g_th[i] = self._HB @ q + self._Hf

    def _aero(self, s: SimState, delta, delta_dot, alpha_net, d, ddot, zdot):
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

        fuselage_mass: kg, or "balance" (weight = control-surface lift at the start, as in
        Sec. VI.B); fuselage_frequency_hz sets K_f = M_f (2π f)² (10 Hz in the paper).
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
            fs = freestream(fc.mach, fc.altitude)
            s.mach[i], s.altitude[i], s.alpha[i] = fc.mach, fc.altitude, fc.alpha
            s.fs[i] = (fs.U, fs.p, fs.a)
            s.pulse[i] = (pl.t_start, pl.duration, pl.amplitude)
            s.act[i] = (fc.delta0, 0.0)
            s.cmd[i] = fc.delta0 * self.actuator.omega
            s.step[i] = 0
            if thermal_state is not None:
                s.a[i] = np.asarray(thermal_state)[j]
            else:
                s.a[i] = self.preheated_state(fc, preheat)
        self._stiffness(s, idx)
        self._heating(s, idx)
        self._equilibrate(s, idx)
        # fuselage
        g = cfg.fuselage.gravity
        if isinstance(fuselage_mass, str):
            if fuselage_mass != "balance":
                raise ValueError(f"fuselage_mass = {fuselage_mass!r}; use kg or 'balance'")
            mass = np.maximum(s.F_wb[idx, 0] / g, 1.0)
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
            z_eq = np.full(idx.size, float(self.base_motion(0.0)))
            z_prev = np.full(idx.size, float(self.base_motion(-self.dt)))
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
                            reconstruct=False, record_every=preheat)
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
        d = np.einsum("nij,nj->ni", self._kinv[idx], fH)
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
        f, gA, res = self._aero(sub, delta, np.zeros(n), an, d, np.zeros_like(d), np.zeros(n))
        q = np.column_stack([np.zeros(n), delta])
        o = self.ops
        s.d_n[idx] = d
        s.d_nm1[idx] = d
        s.q_n[idx] = q
        s.q_nm1[idx] = q
        # Eq. (19): past loads consistent with the start state (zero acceleration)
        kd = np.einsum("nij,nj->ni", s.k[idx], d)
        s.f_n[idx] = kd
        s.f_nm1[idx] = kd
        s.g_n[idx] = gA
        s.g_nm1[idx] = gA
        dT = self._dT[idx]
        s.F_w[idx] = -(_rows(q, o.B_qq) + _rows(d - dT, o.B_qd)) + gA
        s.F_wb[idx] = -_rows(d - dT, o.B_qd) + gA
        s.M_qs[idx] = s.F_wb[idx, 1]
        s.aero_res[idx] = res

    # ------------------------------------------------------------------ step
    def step(self, delta_cmd: np.ndarray | float) -> None:
        """Advance every batch member by one Δt_AE with commands δ_cmd (Eq. 36 input).

        Raises :class:`SimulationError` (naming the batch members) if any state becomes
        non-finite; the state is then not usable and the caller must reset.
        """
        cmd = np.broadcast_to(np.asarray(delta_cmd, dtype=float), (self.n,))
        if not np.all(np.isfinite(cmd)):
            raise ValueError("delta_cmd must be finite")
        with np.errstate(all="ignore"):
            self._step(cmd)
        self._check_finite()

    def _check_finite(self) -> None:
        s = self.state
        bad = ~(np.all(np.isfinite(s.d_n), axis=1) & np.all(np.isfinite(s.F_wb), axis=1)
                & np.all(np.isfinite(s.a), axis=1) & np.isfinite(s.q_n[:, 0]))
        if np.any(bad):
            raise SimulationError(f"non-finite simulation state at t = "
                                  f"{float(self.time.max()):.4f} s (batch members "
                                  f"{np.flatnonzero(bad).tolist()})")

    def _step(self, cmd: np.ndarray) -> None:
        s = self.state
        self._refresh_due(s)
        s.cmd = cmd.copy()
        s.act = self.actuator.step(s.act, cmd)
        delta, delta_dot = s.act[:, 0], s.act[:, 1]
        s.step = s.step + 1
        an = self.alpha_net(s)
        # thermal ROM (Δt_HT) and the Δt_AT refresh of heating, friction and stiffness
        if self.freeze_thermal:
            pass
        elif self.n_ht == 1:
            s.a = _rows(s.a, self._G_th) + s.g_th
        else:
            due = (s.step % self.n_ht) == 0
            if np.any(due):
                s.a[due] = _rows(s.a[due], self._G_th) + s.g_th[due]
        # aero at the new rigid kinematics and the previous elastic state (Fig. 3)
        ddot_n = (s.d_n - s.d_nm1) / self.dt
        zdot_n = (s.q_n[:, 0] - s.q_nm1[:, 0]) / self.dt
        fA, gA, res = self._aero(s, delta, delta_dot, an, s.d_n, ddot_n, zdot_n)
        f1 = s.fH + fA
        g1 = gA  # external load on the restrained DOFs without the thermal part
        # coupling
        if self.fuselage in ("rigid", "prescribed"):
            z1 = (np.zeros(self.n) if self.base_motion is None
                  else np.full(self.n, float(self.base_motion(float(self.time[0])))))
            d1, q1, F_w = self._driven(s, delta, f1, g1)(z1)
            s.secant_updates[:] = 0
        else:
            d1, q1, F_w = self._secant(s, delta, f1, g1)
        o = self.ops
        s.d_nm1, s.d_n = s.d_n, d1
        s.q_nm1, s.q_n = s.q_n, q1
        s.f_nm1, s.f_n = s.f_n, f1
        s.g_nm1, s.g_n = s.g_n, g1
        s.F_w = F_w
        s.F_wb = -_rows(d1 - self._dT, o.B_qd) + gA
        d_qs = np.einsum("nij,nj->ni", self._kinv, f1)
        s.M_qs = -_rows(d_qs - self._dT, o.B_qd[1:2])[:, 0] + gA[:, 1]
        s.aero_res = res

    def _driven(self, s: SimState, delta1: np.ndarray, f1: np.ndarray, g1: np.ndarray):
        """The driven control surface of this step as a black box ``trial(z1) -> (d1, q1,
        F_w)`` for trial fuselage positions z1 (N,).

        Everything that does not depend on the trial interface motion (the loads, the past
        levels, the deflection δ⁽ⁿ⁺¹⁾) is evaluated once here; a trial then costs a few
        vector operations. The secant of Table 2 only *evaluates* ``trial`` — it never
        uses that the control surface happens to be linear in z.
        """
        o = self.ops
        dt2 = self.dt**2
        n = self.n
        q0 = np.column_stack([np.zeros(n), delta1])
        if self.cs_model == "static":
            d1 = np.einsum("nij,nj->ni", self._kinv, f1)
            F0 = -(_rows(q0, o.B_qq) + _rows(d1 - self._dT, o.B_qd)) + g1
            Fz = -o.B_qq[:, 0]

            def trial(z1):
                q1 = q0.copy()
                q1[:, 0] = z1
                return d1, q1, F0 + np.multiply.outer(z1, Fz)

            return trial
        # dynamic model, Eqs. (21)-(24), evaluated at z1 = 0 plus the response per unit z1
        qdd0 = (q0 - 2 * s.q_n + s.q_nm1) / dt2
        H2 = (f1 + s.f_n + s.f_nm1) / 3.0 + _rows(qdd0, o.C_q)
        rhs = (H2 + np.einsum("nij,nj->ni", self._H3, s.d_n)
               + np.einsum("nij,nj->ni", self._H4, s.d_nm1))
        d10 = np.einsum("nij,nj->ni", self._H1inv, rhs)
        dz = np.einsum("nij,j->ni", self._H1inv, o.C_q[:, 0]) / dt2  # ∂d1/∂z1
        ddd0 = (d10 - 2 * s.d_n + s.d_nm1) / dt2
        qbar0 = (q0 + s.q_n + s.q_nm1) / 3.0
        dbar0 = (d10 + s.d_n + s.d_nm1) / 3.0
        gbar = (g1 + s.g_n + s.g_nm1) / 3.0
        F0 = -(_rows(qdd0, o.A_qq) + _rows(ddd0, o.A_qd) + _rows(qbar0, o.B_qq)
               + _rows(dbar0 - self._dT, o.B_qd)) + gbar
        Fz = -(o.A_qq[None, :, 0] / dt2 + o.B_qq[None, :, 0] / 3.0
               + _rows(dz, o.A_qd) / dt2 + _rows(dz, o.B_qd) / 3.0)

        def trial(z1):
            q1 = q0.copy()
            q1[:, 0] = z1
            return d10 + dz * z1[:, None], q1, F0 + Fz * z1[:, None]

        return trial

    def _secant(self, s: SimState, delta1: np.ndarray, f1: np.ndarray, g1: np.ndarray):
        """Table 2, vectorised: scalar secant on z⁽ⁿ⁺¹⁾ for every batch member."""
        cfg = self.bundle.cfg
        Mf, Kf = s.fus_mass, s.fus_stiffness
        dt2 = self.dt**2
        I1, I3, I4 = Mf / dt2 + Kf / 3, 2 * Mf / dt2 - Kf / 3, -Mf / dt2 - Kf / 3
        F_ext = -Mf * cfg.fuselage.gravity  # weight, constant (its 3-level average)
        z_n, z_nm1 = s.q_n[:, 0], s.q_nm1[:, 0]
        scale = np.maximum(Mf * max(cfg.fuselage.gravity, 1.0), 1.0)

        trial = self._driven(s, delta1, f1, g1)

        def R(z):
            d1, q1, F_w = trial(z)
            return I1 * z - (F_ext + F_w[:, 0]) - I3 * z_n - I4 * z_nm1, (d1, q1, F_w)

        x0 = 2 * z_n - z_nm1
        x1 = x0 + 1e-6 * (1.0 + np.abs(x0))
        R0, _ = R(x0)
        R1, out = R(x1)
        updates = np.zeros(self.n, dtype=np.int64)
        active = np.abs(R1) / scale > self.tol
        it = 0
        while np.any(active):
            if it >= self.max_iter:
                raise SimulationError(
                    f"secant coupling did not converge in {self.max_iter} updates "
                    f"(max |R|/scale = {float(np.max(np.abs(R1) / scale)):.3e}, "
                    f"tol {self.tol:.1e})")
            denom = np.where(R1 != R0, R1 - R0, 1.0)
            x2 = np.where(active, x1 - R1 * (x1 - x0) / denom, x1)
            R2, out2 = R(x2)
            x0, R0 = np.where(active, x1, x0), np.where(active, R1, R0)
            x1, R1 = x2, np.where(active, R2, R1)
            out = tuple(np.where(active.reshape((-1,) + (1,) * (a.ndim - 1)), a2, a)
                        for a, a2 in zip(out, out2))
            updates += active
            active = active & (np.abs(R2) / scale > self.tol)
            it += 1
        s.secant_updates = updates
        return out

    def advance(self, delta_cmd: np.ndarray | float, n_steps: int) -> dict[str, np.ndarray]:
        """Advance ``n_steps`` aeroelastic steps with a held command; returns per-step
        records (n_steps, N): ``M_y`` and ``M_qs`` [N·m], ``delta`` [rad], ``F_z`` [N],
        ``z`` (attachment z) [m], and ``d`` (n_steps, N, m) the Ritz coordinates.

        With the compiled kernel (``backend`` allows it) the members due for their Δt_AT
        refresh are refreshed in numpy at the start of their step and the kernel runs
        until the next member is due; with ``backend="numpy"`` every step goes through
        :meth:`step`. Both paths agree to round-off.
        """
        n_steps = int(n_steps)
        if n_steps < 0:
            raise ValueError(f"n_steps = {n_steps} must be >= 0")
        cmd = np.ascontiguousarray(np.broadcast_to(np.asarray(delta_cmd, dtype=float),
                                                   (self.n,)))
        if not np.all(np.isfinite(cmd)):
            raise ValueError("delta_cmd must be finite")
        rec = {k: np.empty((n_steps, self.n)) for k in ("M_y", "M_qs", "delta", "F_z", "z")}
        rec["d"] = np.empty((n_steps, self.n, self.m))
        j = 0
        while j < n_steps:
            s = self.state
            if self._use_fast:
                # refresh the members due now, then run until the next one is due
                with np.errstate(all="ignore"):
                    self._refresh_due(s)
                k = n_steps - j if self.freeze_thermal else self._steps_to_refresh(s)
                k = min(n_steps - j, k)
                self._run_fast(cmd, k, rec, j)
                j += k
                continue
            self.step(cmd)
            s = self.state
            rec["M_y"][j], rec["M_qs"][j] = s.F_wb[:, 1], s.M_qs
            rec["delta"][j], rec["F_z"][j] = s.act[:, 0], s.F_wb[:, 0]
            rec["z"][j], rec["d"][j] = s.q_n[:, 0], s.d_n
            j += 1
        return rec

    def _base_motion_at(self, times: np.ndarray) -> np.ndarray:
        """``base_motion`` at ``times`` [s] → z [m]: one vectorised call when the function
        accepts arrays (returns their shape), else one call per time."""
        try:
            with np.errstate(all="ignore"):
                z = np.asarray(self.base_motion(times), dtype=float)
            if z.shape == times.shape:
                return z
        except (TypeError, ValueError):
            pass
        return np.array([float(self.base_motion(float(t))) for t in times])

    # ------------------------------------------------------------------ outputs
    def get_state(self) -> SimState:
        """Exact deep copy of the state (restore with :meth:`set_state`)."""
        return self.state.copy()

    def set_state(self, state: SimState) -> None:
        self.state = state.copy()
        self._factor(self.state)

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


def _rows(X: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Row-wise X Aᵀ for a batch X (N, k) and A (p, k) with einsum's own loops: every row's
    result is independent of N (BLAS picks different kernels for different batch sizes,
    which would make a vector env differ from single envs in the last bits)."""
    return np.einsum("nk,pk->np", X, A)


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
