"""Shared machinery of the pitch envs: settings, the batched core, the single-env base.

Design: one batched engine, :class:`PitchCore`, owns one
:class:`~hsv_gym.dynamics.simulation.Simulation` of batch size N and everything the env
layer adds on top of it (scenarios, observation, reward, termination). The single env
(:class:`PitchEnv`) is a batch of one through this core, and the native vector env
(:mod:`hsv_gym.envs.vector`) is a batch of N through the same code, so both produce
bitwise the same numbers: the Simulation and this layer use row kernels whose result per
member does not depend on the batch size (no BLAS matrix products over the batch axis),
and members are reset one at a time (tests/test_vector_env.py checks the equality).

Variants are class attributes of thin subclasses (:attr:`PitchEnv._variant`), never
copies: :class:`~hsv_gym.envs.coupled_pitch_v0.CoupledPitchEnv` (mass-spring fuselage,
Sec. VI.B) and :class:`~hsv_gym.envs.surface_pitch_v0.SurfacePitchEnv` (rigid mount,
Sec. VI.C). The env layer owns no physics; it only orchestrates the simulator.
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces, utils

from hsv_gym.config import HsvConfig, load_config
from hsv_gym.dynamics.simulation import (
    AlphaPulse,
    FlightCondition,
    SimState,
    Simulation,
    SimulationError,
)
from hsv_gym.envs.rewards import REWARD_KEYS, RewardAccumulator, RewardWeights
from hsv_gym.envs.scenarios import (
    FlightSpec,
    ReferenceSchedule,
    make_disturbance,
    make_reference,
    parse_flight,
    sample_flight,
)
from hsv_gym.thermal.extrema import AffineMaxima

__all__ = ["PitchSettings", "PitchCore", "PitchEnv", "resolve_settings", "observation_layout",
           "D_REF", "DDOT_REF", "Z_REF", "ZDOT_REF", "RESET_OPTION_KEYS", "TERMINATION_REASONS"]

#: Observation scales of the modal coordinates of the mass-orthonormal Ritz basis
#: (units √kg·m and √kg·m/s): the heated static state sits at |d| ≲ 0.35, the open-loop
#: 3.9° step reaches |ḋ| ≈ 11 on the paper config.
D_REF = 0.5
DDOT_REF = 10.0
#: Fuselage displacement (about its start equilibrium) and velocity scales [m], [m/s]:
#: the Sec. VI.B 8° pulse gives |z| ≈ 0.01 m, |ż| ≈ 0.3 m/s.
Z_REF = 0.05
ZDOT_REF = 0.5
#: Clip level of the O(1)-scaled dynamic observations.
OBS_CLIP = 10.0

RESET_OPTION_KEYS = ("flight", "reference", "disturbance")
TERMINATION_REASONS = ("numerical_divergence", "thermal_limit", "structural_limit",
                       "actuator_limit")


# ---------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class PitchSettings:
    """Validated env settings (every field is an env kwarg; angles in rad, SI units)."""

    cfg: HsvConfig
    cs_model: str
    fuselage: str
    fuselage_mass: float | str
    fuselage_frequency_hz: float | None
    control_period: int
    episode_duration_s: float
    flight_sampling: str
    flight: FlightSpec
    preheat_s: float
    reference: Any
    disturbance: Any
    weights: RewardWeights
    moment_ref_nm: float
    force_ref_n: float
    obs_noise_std: float
    delta_max: float
    moment_limit_nm: float
    tip_displacement_limit_m: float
    thermal_reset_cache: bool

    @property
    def dt(self) -> float:
        return self.cfg.time.dt_ae

    @property
    def control_dt(self) -> float:
        return self.control_period * self.cfg.time.dt_ae

    @property
    def episode_steps(self) -> int:
        """Control steps per episode: ⌈episode_duration_s / (control_period·Δt_AE)⌉."""
        return max(1, math.ceil(self.episode_duration_s / self.control_dt - 1e-9))


def _positive(name: str, v: Any, *, allow_zero: bool = False, upper: float = math.inf) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {v!r} must be a number") from None
    ok = (f >= 0 if allow_zero else f > 0) and f <= upper and math.isfinite(f)
    if not ok:
        lo = ">= 0" if allow_zero else "> 0"
        hi = f" and <= {upper:g}" if math.isfinite(upper) else ""
        raise ValueError(f"{name} = {v!r} is out of range: must be finite, {lo}{hi}")
    return f


def _choice(name: str, v: Any, allowed: Sequence[str]) -> str:
    if v not in allowed:
        raise ValueError(f"{name} = {v!r}; allowed: {list(allowed)}")
    return v


def resolve_settings(variant: Mapping[str, Any], *, config: str | os.PathLike | HsvConfig,
                     cs_model: str, fuselage: str | None, fuselage_mass: float | str,
                     fuselage_frequency_hz: float | None, control_period: int,
                     episode_duration_s: float, flight_sampling: str, mach: float | None,
                     altitude_km: float | None, alpha_deg: float | None,
                     preheat_s: float | None, reference: Any, disturbance: Any,
                     moment_weight: float, tracking_weight: float, effort_weight: float,
                     termination_penalty: float, moment_ref_nm: float, force_ref_n: float,
                     obs_noise_std: float, delta_limit_deg: float, moment_limit_nm: float,
                     tip_displacement_limit_m: float, thermal_reset_cache: bool
                     ) -> PitchSettings:
    """Validate the env kwargs (``None``/``"default"`` → the variant's default)."""
    cfg = config if isinstance(config, HsvConfig) else load_config(config)
    cs_model = _choice("cs_model", cs_model, ("rom", "static"))
    fuselage = _choice("fuselage", variant["fuselage"] if fuselage is None else fuselage,
                       ("spring", "rigid"))
    if isinstance(fuselage_mass, str):
        _choice("fuselage_mass", fuselage_mass, ("balance",))
    else:
        fuselage_mass = _positive("fuselage_mass", fuselage_mass, upper=1e8)
    if fuselage_frequency_hz is not None:
        fuselage_frequency_hz = _positive("fuselage_frequency_hz", fuselage_frequency_hz,
                                          upper=1e3)
    if isinstance(control_period, bool) or not isinstance(control_period, int | np.integer) \
            or not 1 <= control_period <= 1000:
        raise ValueError(f"control_period = {control_period!r} must be an integer number of "
                         "aeroelastic steps in [1, 1000]")
    dt_c = int(control_period) * cfg.time.dt_ae
    episode_duration_s = _positive("episode_duration_s", episode_duration_s, upper=3600.0)
    if episode_duration_s < dt_c - 1e-12:
        raise ValueError(f"episode_duration_s = {episode_duration_s} must be >= one control "
                         f"period ({dt_c:g} s)")
    flight_sampling = _choice("flight_sampling", flight_sampling,
                              ("fixed", "uniform", "uniform_validated"))
    env = cfg.envelope
    default = FlightSpec(float(variant["mach"]), 1e3 * float(variant["altitude_km"]),
                         math.radians(float(variant["alpha_deg"])))
    given = {k: v for k, v in (("mach", mach), ("altitude_km", altitude_km),
                               ("alpha_deg", alpha_deg)) if v is not None}
    flight = parse_flight(given, default, env, where="flight (kwargs)")
    preheat = cfg.time.preheat if preheat_s is None else _positive(
        "preheat_s", preheat_s, allow_zero=True, upper=5000.0)
    act = cfg.actuator
    delta_max = math.radians(_positive("delta_limit_deg", delta_limit_deg,
                                       upper=math.degrees(act.delta_limit)))
    if isinstance(reference, str) and reference == "default":
        reference = variant["reference"]
    if isinstance(disturbance, str) and disturbance == "default":
        disturbance = variant["disturbance"]
    # validate the specs now (fail at construction, not at the first reset)
    rng = np.random.default_rng(0)
    make_reference(reference, rng, delta_max=delta_max, alpha=flight.alpha, envelope=env,
                   duration=episode_duration_s, where="reference (kwarg)")
    make_disturbance(disturbance, rng, duration=episode_duration_s,
                     where="disturbance (kwarg)")
    weights = RewardWeights(moment_weight, tracking_weight, effort_weight, termination_penalty)
    return PitchSettings(
        cfg=cfg, cs_model=cs_model, fuselage=fuselage, fuselage_mass=fuselage_mass,
        fuselage_frequency_hz=fuselage_frequency_hz, control_period=int(control_period),
        episode_duration_s=episode_duration_s, flight_sampling=flight_sampling, flight=flight,
        preheat_s=preheat, reference=reference, disturbance=disturbance, weights=weights,
        moment_ref_nm=_positive("moment_ref_nm", moment_ref_nm),
        force_ref_n=_positive("force_ref_n", force_ref_n),
        obs_noise_std=_positive("obs_noise_std", obs_noise_std, allow_zero=True, upper=10.0),
        delta_max=delta_max, moment_limit_nm=_positive("moment_limit_nm", moment_limit_nm),
        tip_displacement_limit_m=_positive("tip_displacement_limit_m",
                                           tip_displacement_limit_m),
        thermal_reset_cache=bool(thermal_reset_cache))


# ---------------------------------------------------------------------------- layout
def observation_layout(n_modes: int) -> tuple[OrderedDict[str, slice], np.ndarray, np.ndarray]:
    """Observation structure (name → slice) and the Box bounds (low, high)."""
    blocks = [("force_z", 1, OBS_CLIP), ("moment_y", 1, OBS_CLIP), ("moment_qs", 1, OBS_CLIP),
              ("modal_d", n_modes, OBS_CLIP), ("modal_ddot", n_modes, OBS_CLIP),
              ("fuselage", 2, OBS_CLIP), ("actuator", 2, 1.5), ("reference", 2, 1.5),
              ("last_action", 1, 1.0), ("flight", 3, 1.5), ("thermal", 2, 2.0),
              ("time", 1, 2.0)]
    struct: OrderedDict[str, slice] = OrderedDict()
    lo, hi = [], []
    i = 0
    for name, size, bound in blocks:
        struct[name] = slice(i, i + size)
        low = 0.0 if name in ("thermal", "time") else -bound
        lo += [low] * size
        hi += [bound] * size
        i += size
    return struct, np.array(lo, dtype=np.float32), np.array(hi, dtype=np.float32)


# ---------------------------------------------------------------------------- core
@dataclass
class _StepResult:
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    diverged: np.ndarray
    reasons: list[str | None]


class PitchCore:
    """Batched env engine over one :class:`Simulation` with N members.

    Per-member scenario and bookkeeping live in arrays/lists indexed by member. Nothing
    here draws random numbers except through the generators the caller passes in, so a
    member fed the same generator as a single env reproduces it.
    """

    def __init__(self, settings: PitchSettings, n: int) -> None:
        from hsv_gym.materials import load_materials
        from hsv_gym.rom.bundle import load_or_build

        self.s = settings
        self.n = int(n)
        self.bundle = load_or_build(settings.cfg, progress=True)
        self.sim = Simulation(self.bundle, n=self.n, cs_model=settings.cs_model,
                              fuselage=settings.fuselage)
        self.m = self.bundle.n_modes
        cfg = settings.cfg
        self.omega = cfg.actuator.omega
        mats = load_materials()
        self.T_skin_max = float(mats["timetal834"].T_max)
        self.T_shield_max = float(mats["rene41"].T_max)
        self.act_delta_limit = cfg.actuator.delta_limit
        self.act_rate_limit = cfg.actuator.rate_limit
        self.structure, self.low, self.high = observation_layout(self.m)
        self.obs_dim = int(self.low.size)
        # Warm-up reset of the whole batch (no pre-heat): every member then has a valid
        # reduced stiffness, so later resets can restart one member at a time, exactly as
        # a batch-of-one single env does.
        f = settings.flight
        self.sim.reset(FlightCondition(f.mach, f.altitude, f.alpha), preheat=0.0,
                       **self._fuselage_kw())
        N = self.n
        self.flight: list[FlightSpec] = [f] * N
        self.reference: list[ReferenceSchedule] = [ReferenceSchedule()] * N
        # the schedules as padded arrays (switch times, +inf padded; levels), for one
        # vectorised evaluation over the batch (same rule as ReferenceSchedule.value)
        self._ref_t = np.full((N, 1), np.inf)
        self._ref_v = np.zeros((N, 2))
        self.pulse: list[AlphaPulse] = [AlphaPulse()] * N
        self.prev_action = np.zeros(N)
        self.delta_target = np.zeros(N)
        self.z_eq = np.zeros(N)
        self.d0 = np.zeros((N, self.m))
        self.obs = np.zeros((N, self.obs_dim), dtype=np.float32)
        self.terms = {k: np.zeros(N) for k in REWARD_KEYS}
        self.reasons: list[str | None] = [None] * N
        self.acc = RewardAccumulator(N)
        self._thermal_cache: OrderedDict[tuple, np.ndarray] = OrderedDict()
        th = self.bundle.thermal
        self._tmax = AffineMaxima([(th.T_mean, th.Psi), (th.Lk_mean, th.Lk_r),
                                   (th.Ls_mean, th.Ls_r)])
        self._probe_phi = np.array([v[0] for v in self.bundle.UG_ref_probe.values()])
        self._temps: dict[str, np.ndarray] = self._temperatures()
        self.trace: list[tuple[float, float, float, float]] | None = None  # member 0

    def _temperatures(self) -> dict[str, np.ndarray]:
        """Max temperatures [K] of all thermal nodes, the skin and the heat shield (N,).

        Same quantities as :meth:`Simulation.temperatures`, exactly, through
        :class:`~hsv_gym.thermal.extrema.AffineMaxima` (a few candidate nodes per member
        instead of the whole reconstruction; each member's value is independent of the
        batch).
        """
        T = self._tmax(self.sim.state.a)
        return {"T_max": T[:, 0], "skin_max": T[:, 1], "shield_max": T[:, 2]}

    def _tip_elastic(self) -> np.ndarray:
        """max |elastic z| over the probe nodes 37, 247, 475 [m] (N,)."""
        z = np.einsum("nk,pk->np", self.sim.state.d_n, self._probe_phi)
        return np.max(np.abs(z), axis=1)

    def _fuselage_kw(self) -> dict[str, Any]:
        return {"fuselage_mass": self.s.fuselage_mass,
                "fuselage_frequency_hz": self.s.fuselage_frequency_hz}

    # ------------------------------------------------------------------ scenarios
    def draw_scenario(self, rng: np.random.Generator, options: Mapping[str, Any] | None
                      ) -> tuple[FlightSpec, ReferenceSchedule, AlphaPulse]:
        """Flight, reference and disturbance of one episode (validated ``options``)."""
        s = self.s
        options = {} if options is None else options
        if not isinstance(options, Mapping):
            raise ValueError(f"reset options must be a dict with keys {list(RESET_OPTION_KEYS)}"
                             f", got {type(options).__name__}")
        extra = set(options) - set(RESET_OPTION_KEYS)
        if extra:
            raise ValueError(f"reset options: unknown key(s) {sorted(extra)}; allowed: "
                             f"{list(RESET_OPTION_KEYS)}")
        env = s.cfg.envelope
        ref_spec = options.get("reference", s.reference)
        dist_spec = options.get("disturbance", s.disturbance)
        if "flight" in options:
            flight = parse_flight(options["flight"], s.flight, env, where="options['flight']")
            sampled = False
        else:
            flight, sampled = s.flight, s.flight_sampling != "fixed"
        random_ref = (ref_spec == "random_steps" or (isinstance(ref_spec, Mapping)
                                                     and ref_spec.get("type") == "random_steps"))
        kw = {"delta_max": s.delta_max, "envelope": env, "duration": s.episode_duration_s,
              "where": "options['reference']" if "reference" in options else "reference"}
        if random_ref:  # flight first, then levels that keep alpha_net inside Table 3
            if sampled:
                flight = sample_flight(rng, env, 0.0, 0.0)
            ref = make_reference(ref_spec, rng, alpha=flight.alpha, **kw)
        else:  # deterministic schedule first, then an alpha that keeps it inside Table 3
            ref = make_reference(ref_spec, rng, alpha=flight.alpha, **kw)
            if sampled:
                flight = sample_flight(rng, env, ref.peak, ref.trough)
        pulse = make_disturbance(dist_spec, rng, duration=s.episode_duration_s,
                                 where=("options['disturbance']" if "disturbance" in options
                                        else "disturbance"))
        return flight, ref, pulse

    # ------------------------------------------------------------------ reset
    def _thermal_key(self, fc: FlightCondition) -> tuple:
        return (fc.mach, fc.altitude, fc.alpha, fc.delta0, fc.T0, self.s.preheat_s)

    def prime_thermal_cache(self, flights: Sequence[Mapping[str, Any] | FlightSpec],
                            progress: bool = False) -> int:
        """Pre-heat the episode start states of ``flights`` (dicts with mach, altitude_km,
        alpha_deg, validated like reset options) into the reset cache now, so that resets
        at these flights skip the pre-heat march (the same states a reset would compute).
        Returns how many were computed; 0 when ``thermal_reset_cache`` is off."""
        s = self.s
        if not s.thermal_reset_cache:
            return 0
        from tqdm.auto import tqdm

        done = 0
        env = s.cfg.envelope
        for j, f in enumerate(tqdm(list(flights), desc="pre-heating episode starts",
                                   disable=not progress, leave=False)):
            spec = parse_flight(f, s.flight, env, where=f"flights[{j}]")
            fc = FlightCondition(spec.mach, spec.altitude, spec.alpha)
            key = self._thermal_key(fc)
            if key not in self._thermal_cache:
                self._cache_thermal(key, self.sim.preheated_state(fc, s.preheat_s))
                done += 1
        return done

    def _cache_thermal(self, key: tuple, a: np.ndarray) -> None:
        """Store a pre-heated state; the oldest entries go beyond 4096 (uniform sampling
        never hits the cache, so it must stay bounded)."""
        self._thermal_cache[key] = a
        while len(self._thermal_cache) > 4096:
            self._thermal_cache.popitem(last=False)

    def start_member(self, i: int, rng: np.random.Generator,
                     options: Mapping[str, Any] | None) -> None:
        """Draw the scenario of member i and reset it.

        Where the pre-heated surface has no static aeroelastic equilibrium (it is
        thermally buckled: the hot, high-q∞ corner of Table 3, see ``hsv-gym stability``)
        a *sampled* flight is redrawn, at most 20 times; a flight given explicitly
        (kwargs or ``options['flight']``) raises ValueError naming it. With
        ``flight_sampling="uniform_validated"`` flights whose pre-heated state is outside
        the ROM's validated region (:meth:`_validated`) are redrawn too (at most 50).
        """
        sampled = (self.s.flight_sampling != "fixed"
                   and not (options is not None and "flight" in options))
        validated = sampled and self.s.flight_sampling == "uniform_validated"
        err: SimulationError | None = None
        for _ in range(50 if validated else 20 if sampled else 1):
            scenario = self.draw_scenario(rng, options)
            try:
                self.reset_member(i, scenario)
            except SimulationError as e:
                err = e
                continue
            if not validated or self._validated(i):
                return
            err = SimulationError("the pre-heated state lies outside the ROM's validated "
                                  "region (kriging extrapolation or indefinite k*)")
        f = scenario[0]
        where = (f"flight mach = {f.mach:g}, altitude_km = {f.altitude / 1e3:g}, alpha_deg = "
                 f"{math.degrees(f.alpha):g} (preheat_s = {self.s.preheat_s:g})")
        if validated:
            raise ValueError(f"flight_sampling='uniform_validated': 50 sampled flights in a "
                             f"row start outside the ROM's validated region (last: {where}: "
                             f"{err}); use flight_sampling='uniform' or another preheat_s")
        raise ValueError(
            f"{where}: {err}. The pre-heated surface is thermally buckled there; use a higher "
            "altitude, a lower Mach number or a shorter pre-heat"
            + (" (20 sampled flights in a row)" if sampled else "")) from err

    def _validated(self, i: int) -> bool:
        """Member i starts inside the ROM's validated region: its thermal state is inside
        the kriging training box and its reduced stiffness k* is positive definite."""
        b, st = self.bundle, self.sim.state
        inside = not bool(b.surrogate.gp.extrapolating(st.a[i:i + 1, :b.kriging_dims])[0])
        return inside and bool(np.linalg.eigvalsh(st.k[i])[0] > 0.0)

    def reset_member(self, i: int, scenario: tuple[FlightSpec, ReferenceSchedule, AlphaPulse]
                     ) -> None:
        """Pre-heat (or take the cached pre-heated state), equilibrate, start member i."""
        flight, ref, pulse = scenario
        s = self.s
        fc = FlightCondition(flight.mach, flight.altitude, flight.alpha)
        key = self._thermal_key(fc)
        cached = self._thermal_cache.get(key) if s.thermal_reset_cache else None
        idx = np.array([i])
        self.sim.reset([fc], preheat=s.preheat_s, pulse=[pulse], idx=idx,
                       thermal_state=None if cached is None else cached[None, :],
                       **self._fuselage_kw())
        if s.thermal_reset_cache and cached is None:
            self._cache_thermal(key, self.sim.state.a[i].copy())
        st = self.sim.state
        self.flight[i], self.reference[i], self.pulse[i] = flight, ref, pulse
        self._set_reference_arrays(i, ref)
        self.prev_action[i] = 0.0
        self.delta_target[i] = 0.0
        self.z_eq[i] = st.q_n[i, 0]
        self.d0[i] = st.d_n[i]
        for k in REWARD_KEYS:
            self.terms[k][i] = 0.0
        self.reasons[i] = None
        self._temps = self._temperatures()
        if i == 0 and self.trace is not None:
            self.trace.clear()
            self._record_trace()

    # ------------------------------------------------------------------ observation
    def _time(self) -> np.ndarray:
        return self.sim.state.step * self.s.dt

    def _set_reference_arrays(self, i: int, ref: ReferenceSchedule) -> None:
        K = max(len(ref.times), 1)
        if K > self._ref_t.shape[1]:
            pad = K - self._ref_t.shape[1]
            self._ref_t = np.pad(self._ref_t, ((0, 0), (0, pad)), constant_values=np.inf)
            self._ref_v = np.pad(self._ref_v, ((0, 0), (0, pad)), mode="edge")
        self._ref_t[i] = np.inf
        self._ref_t[i, :len(ref.times)] = ref.times
        levels = (ref.initial, *ref.values)
        self._ref_v[i] = levels[-1]
        self._ref_v[i, :len(levels)] = levels

    def _ref_values(self, t: np.ndarray) -> np.ndarray:
        """δ_ref [rad] of every member at its times t (N, k): right-continuous steps with
        the 1e-12 s tolerance of :meth:`ReferenceSchedule.value`."""
        j = np.sum(self._ref_t[:, None, :] <= t[:, :, None] + 1e-12, axis=2)
        return np.take_along_axis(self._ref_v, j, axis=1)

    def _ref_now(self, offset_s: float = 0.0) -> np.ndarray:
        return self._ref_values((self._time() + offset_s)[:, None])[:, 0]

    def observe(self, idx: Sequence[int], rngs: Sequence[np.random.Generator]) -> None:
        """Write the (noisy, clipped, float32) observations of members idx into self.obs."""
        s, st, env = self.s, self.sim.state, self.s.cfg.envelope
        dt = s.dt
        N = self.n
        o = np.empty((N, self.obs_dim))
        S = self.structure
        o[:, S["force_z"]] = st.F_wb[:, :1] / s.force_ref_n
        o[:, S["moment_y"]] = st.F_wb[:, 1:2] / s.moment_ref_nm
        o[:, S["moment_qs"]] = st.M_qs[:, None] / s.moment_ref_nm
        o[:, S["modal_d"]] = st.d_n / D_REF
        o[:, S["modal_ddot"]] = (st.d_n - st.d_nm1) / (dt * DDOT_REF)
        o[:, S["fuselage"]] = np.column_stack([
            (st.q_n[:, 0] - self.z_eq) / Z_REF, (st.q_n[:, 0] - st.q_nm1[:, 0]) / (dt * ZDOT_REF)])
        o[:, S["actuator"]] = np.column_stack([st.act[:, 0] / s.delta_max,
                                               st.act[:, 1] / (self.omega * s.delta_max)])
        t = self._time()
        o[:, S["reference"]] = self._ref_values(
            np.column_stack([t, t + s.control_dt])) / s.delta_max
        o[:, S["last_action"]] = self.prev_action[:, None]
        a_lo, a_hi = env.alpha_net
        o[:, S["flight"]] = np.column_stack([
            2 * (st.mach - env.mach[0]) / (env.mach[1] - env.mach[0]) - 1,
            2 * (st.altitude - env.altitude[0]) / (env.altitude[1] - env.altitude[0]) - 1,
            2 * (st.alpha - a_lo) / (a_hi - a_lo) - 1])
        T = self._temps
        o[:, S["thermal"]] = np.column_stack([T["skin_max"] / self.T_skin_max,
                                              T["shield_max"] / self.T_shield_max])
        o[:, S["time"]] = self._time()[:, None] / s.episode_duration_s
        idx = np.asarray(idx, dtype=np.int64)
        rows = o[idx]
        if s.obs_noise_std > 0:  # each member's own generator, in member order
            rows += s.obs_noise_std * np.array([rng.standard_normal(self.obs_dim)
                                                for rng in rngs]).reshape(rows.shape)
        rows = np.where(np.isfinite(rows), rows, 0.0)
        self.obs[idx] = np.clip(rows, self.low, self.high).astype(np.float32)

    def info_arrays(self) -> dict[str, np.ndarray | list]:
        """Physical values of every member (SI: N·m, N, rad, K, s, m)."""
        st, T = self.sim.state, self._temps
        dt = self.s.dt
        tip = self._tip_elastic()
        an = self.sim.alpha_net()
        lo, hi = self.s.cfg.envelope.alpha_net
        info: dict[str, Any] = {
            "time_s": self._time(),
            "delta_rad": st.act[:, 0].copy(),
            "delta_rate_rad_s": st.act[:, 1].copy(),
            "delta_ref_rad": self._ref_now(),
            "delta_target_rad": self.delta_target.copy(),
            "moment_y_nm": st.F_wb[:, 1].copy(),
            "moment_qs_nm": st.M_qs.copy(),
            "force_z_n": st.F_wb[:, 0].copy(),
            "fuselage_z_m": st.q_n[:, 0] - self.z_eq,
            "fuselage_zdot_m_s": (st.q_n[:, 0] - st.q_nm1[:, 0]) / dt,
            "tip_elastic_z_m": tip,
            "skin_max_k": T["skin_max"].copy(),
            "shield_max_k": T["shield_max"].copy(),
            "temperature_max_k": T["T_max"].copy(),
            "mach": st.mach.copy(),
            "altitude_m": st.altitude.copy(),
            "alpha_rad": st.alpha.copy(),
            "alpha_net_rad": an,
            "alpha_net_in_envelope": (an >= lo - 1e-12) & (an <= hi + 1e-12),
            "secant_updates": st.secant_updates.copy(),
            # thermal state outside the kriging training box: k*(T), F^H(T) extrapolated
            # (the hot, high-q∞ corner; see ``hsv-gym stability``)
            "rom_extrapolating": self.bundle.surrogate.gp.extrapolating(
                st.a[:, :self.bundle.kriging_dims]),
        }
        for k in REWARD_KEYS:
            info[k] = self.terms[k].copy()
        info["termination_reason"] = list(self.reasons)
        return info

    # ------------------------------------------------------------------ step
    def step(self, actions: np.ndarray, active: np.ndarray) -> _StepResult:
        """Advance every member by one control period. Members with ``active`` False are
        stepped too (the vector env restores them afterwards) but their bookkeeping is
        left untouched."""
        s, sim = self.s, self.sim
        a = np.asarray(actions, dtype=float).reshape(self.n)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a.tolist()}")
        a = np.clip(a, -1.0, 1.0)
        target = a * s.delta_max
        cmd = self.omega * target  # Eq. (36) input: steady state δ = δ_cmd/ω_δ = δ_target
        k = s.control_period
        t_sub = (sim.state.step[:, None] + np.arange(1, k + 1)[None, :]) * s.dt
        dref = self._ref_values(t_sub)
        snap = sim.get_state()
        self.acc.clear()
        diverged = np.zeros(self.n, dtype=bool)
        try:
            rec = sim.advance(cmd, k)  # compiled between Δt_AT refreshes when available
            self.acc.add_block((rec["M_y"] - rec["M_qs"]) / s.moment_ref_nm,
                               (rec["delta"] - dref.T) / s.delta_max)
        except SimulationError:
            diverged = self._fallback(snap, cmd, dref)
        self._temps = self._temperatures()
        st = sim.state
        tip = self._tip_elastic()
        finite = (np.all(np.isfinite(st.d_n), axis=1) & np.all(np.isfinite(st.F_wb), axis=1)
                  & np.isfinite(self._temps["T_max"]))
        # termination reasons, first match wins (same order as TERMINATION_REASONS)
        checks = (
            ("numerical_divergence", diverged | ~finite),
            ("thermal_limit", (self._temps["skin_max"] > self.T_skin_max)
             | (self._temps["shield_max"] > self.T_shield_max)),
            ("structural_limit", (np.abs(st.F_wb[:, 1]) > s.moment_limit_nm)
             | (tip > s.tip_displacement_limit_m)),
            ("actuator_limit", (np.abs(st.act[:, 0]) >= self.act_delta_limit * (1 - 1e-9))
             | (np.abs(st.act[:, 1]) >= self.act_rate_limit * (1 - 1e-9))),
        )
        reasons: list[str | None] = [None] * self.n
        terminated = np.zeros(self.n, dtype=bool)
        for name, hit in checks:
            for i in np.flatnonzero(hit & ~terminated):
                reasons[i] = name
            terminated |= hit
        bad = diverged | ~finite
        terms = self.acc.terms(s.weights, a - self.prev_action, terminated)
        for key in ("reward_moment", "reward_tracking", "reward_effort"):
            terms[key] = np.where(bad, 0.0, terms[key])
        reward = sum(terms[key] for key in REWARD_KEYS)
        truncated = self._time() >= s.episode_duration_s - 1e-9
        act = np.asarray(active, dtype=bool)
        for key in REWARD_KEYS:
            self.terms[key][act] = terms[key][act]
        self.prev_action[act] = a[act]
        self.delta_target[act] = target[act]
        for i in np.flatnonzero(act):
            self.reasons[i] = reasons[i]
        if self.trace is not None and act[0]:
            self._record_trace()
        return _StepResult(reward, terminated, truncated & ~terminated, bad, reasons)

    def _fallback(self, snap: SimState, cmd: np.ndarray, dref: np.ndarray) -> np.ndarray:
        """A batched step raised: restore, then redo the period member by member so only
        the members that really diverge are terminated (they stay at their last finite
        state)."""
        s, k = self.s, self.s.control_period
        self.sim.set_state(snap)
        diverged = np.zeros(self.n, dtype=bool)
        if self.n == 1:
            self.acc.clear()
            diverged[0] = True
            return diverged
        new = snap.copy()
        mom, trk = np.zeros(self.n), np.zeros(self.n)
        scratch = self.sim.with_batch(1)
        for i in range(self.n):
            scratch.set_state(snap.select(np.array([i])))
            try:
                for j in range(k):
                    scratch.step(cmd[i:i + 1])
                    st = scratch.state
                    mom[i] += ((st.F_wb[0, 1] - st.M_qs[0]) / s.moment_ref_nm) ** 2
                    trk[i] += ((st.act[0, 0] - dref[i, j]) / s.delta_max) ** 2
            except SimulationError:
                diverged[i] = True
                mom[i] = trk[i] = 0.0
                continue
            for f in fields(SimState):
                getattr(new, f.name)[i] = getattr(scratch.state, f.name)[0]
        self.sim.set_state(new)
        self.acc.moment[:], self.acc.tracking[:], self.acc.count = mom, trk, k
        return diverged

    def _record_trace(self) -> None:
        st = self.sim.state
        self.trace.append((float(st.step[0] * self.s.dt), float(st.F_wb[0, 1]),
                           float(st.act[0, 0]), float(self._ref_now()[0])))


# ---------------------------------------------------------------------------- single env
class PitchEnv(gym.Env[np.ndarray, np.ndarray], utils.EzPickle):
    """Base of the pitch envs (see :class:`~hsv_gym.envs.coupled_pitch_v0.CoupledPitchEnv`
    and :class:`~hsv_gym.envs.surface_pitch_v0.SurfacePitchEnv` for the manual).

    Subclasses only set :attr:`_variant`: the defaults of ``fuselage``, the flight
    condition (``mach``, ``altitude_km``, ``alpha_deg``), ``reference`` and
    ``disturbance``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"],
                                          "render_fps": 100}
    _variant: ClassVar[dict[str, Any]] = {}

    def __init__(
        self,
        config: str | os.PathLike | HsvConfig = "paper",
        cs_model: Literal["rom", "static"] = "rom",
        fuselage: Literal["spring", "rigid"] | None = None,
        fuselage_mass: float | Literal["balance"] = "balance",
        fuselage_frequency_hz: float | None = 10.0,
        control_period: int = 10,
        episode_duration_s: float = 2.0,
        flight_sampling: Literal["fixed", "uniform", "uniform_validated"] = "fixed",
        mach: float | None = None,
        altitude_km: float | None = None,
        alpha_deg: float | None = None,
        preheat_s: float | None = None,
        reference: str | Mapping[str, Any] | ReferenceSchedule = "default",
        disturbance: str | Mapping[str, Any] | AlphaPulse | None = "default",
        moment_weight: float = 1.0,
        tracking_weight: float = 1.0,
        effort_weight: float = 0.1,
        termination_penalty: float = 100.0,
        moment_ref_nm: float = 1.0e5,
        force_ref_n: float = 5.0e4,
        obs_noise_std: float = 0.0,
        delta_limit_deg: float = 4.0,
        moment_limit_nm: float = 1.0e6,
        tip_displacement_limit_m: float = 0.5,
        thermal_reset_cache: bool = True,
        render_mode: str | None = None,
    ) -> None:
        kwargs = dict(locals())
        kwargs.pop("self")
        kwargs.pop("__class__", None)
        utils.EzPickle.__init__(self, **kwargs)
        render_mode = kwargs.pop("render_mode")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r}; allowed: None, "
                             f"{self.metadata['render_modes']}")
        self.settings = resolve_settings(type(self)._variant, **kwargs)
        self._core = PitchCore(self.settings, n=1)
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata,
                         "render_fps": int(round(1.0 / self.settings.control_dt))}
        self.observation_space = spaces.Box(self._core.low, self._core.high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_structure: dict[str, slice] = dict(self._core.structure)
        self._renderer = None
        if render_mode is not None:
            self._core.trace = []

    # ------------------------------------------------------------------ API
    @property
    def bundle(self):
        """The :class:`~hsv_gym.rom.bundle.RomBundle` the simulator runs on."""
        return self._core.bundle

    @property
    def simulation(self) -> Simulation:
        """The underlying batch-of-one :class:`Simulation` (read it, do not step it)."""
        return self._core.sim

    def _info(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in self._core.info_arrays().items():
            x = v[0]
            out[k] = x if x is None or isinstance(x, str) else x.item()
        return out

    def prime_thermal_cache(self, flights, progress: bool = False) -> int:
        """See :meth:`PitchCore.prime_thermal_cache` (episode-start pre-heats of
        ``flights`` computed now, so resets at them skip the pre-heat march)."""
        return self._core.prime_thermal_cache(flights, progress=progress)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._core.start_member(0, self.np_random, options)
        self._core.observe([0], [self.np_random])
        if self.render_mode == "human":
            self.render()
        return self._core.obs[0].copy(), self._info()

    def step(self, action):
        res = self._core.step(np.asarray(action, dtype=float).reshape(1), np.ones(1, bool))
        if not res.diverged[0]:
            self._core.observe([0], [self.np_random])
        if self.render_mode == "human":
            self.render()
        return (self._core.obs[0].copy(), float(res.reward[0]), bool(res.terminated[0]),
                bool(res.truncated[0]), self._info())

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode="
                            "'rgb_array' or 'human' to gymnasium.make")
            return None
        if self._renderer is None:
            from hsv_gym.envs.render import PitchRenderer

            self._renderer = PitchRenderer(self._core, mode=self.render_mode)
        return self._renderer.render(0)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
