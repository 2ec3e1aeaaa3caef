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
copies: :class:`~hsv_gym.envs.coupled_pitch.CoupledPitchEnv` (mass-spring fuselage,
Sec. VI.B) and :class:`~hsv_gym.envs.surface_pitch.SurfacePitchEnv` (rigid mount,
Sec. VI.C). The env layer owns no physics; it only orchestrates the simulator.
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces, utils

from hsv_gym.config import HsvConfig, load_config
from hsv_gym.dynamics import layout as L
from hsv_gym.dynamics.simulation import (
    AlphaPulse,
    FlightCondition,
    Simulation,
    SimulationError,
)
from hsv_gym.dynamics.step import (
    REASON_NAMES,
    control_step,
    control_step_serial,
    env_observe,
)
from hsv_gym.envs.env_state import PitchState
from hsv_gym.envs.env_state import capture as capture_state
from hsv_gym.envs.env_state import restore as restore_state
from hsv_gym.envs.rewards import REWARD_KEYS, RewardWeights
from hsv_gym.envs.scenarios import (
    FlightSpec,
    ReferenceSchedule,
    make_disturbance,
    make_reference,
    parse_flight,
    sample_flight,
)
from hsv_gym.envs.spec import EpisodeLengthSpec

__all__ = ["PitchSettings", "PitchCore", "PitchEnv", "resolve_settings", "observation_layout",
           "D_REF", "DDOT_REF", "Z_REF", "ZDOT_REF", "RESET_OPTION_KEYS", "TERMINATION_REASONS",
           "action_values", "EpisodeScenario", "parse_preheat", "PREHEAT_MAX_S"]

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
#: Largest reward weight / termination penalty (keeps every reward term finite).
REWARD_WEIGHT_MAX = 1.0e6

RESET_OPTION_KEYS = ("flight", "reference", "disturbance", "preheat_s")
#: largest pre-heat duration [s] (kwarg and reset option)
PREHEAT_MAX_S = 5000.0
TERMINATION_REASONS = ("numerical_divergence", "thermal_limit", "structural_limit",
                       "actuator_limit")


# ---------------------------------------------------------------------------- settings
class EpisodeScenario(NamedTuple):
    """What one episode starts from (:meth:`PitchCore.draw_scenario`)."""

    flight: FlightSpec
    reference: ReferenceSchedule
    pulse: AlphaPulse
    #: pre-heat duration before the episode [s]
    preheat_s: float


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
    aero_panels: str
    thermal_flux: str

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


def _positive(name: str, v: Any, *, allow_zero: bool = False, upper: float = math.inf,
              lower: float = 0.0) -> float:
    try:
        if isinstance(v, bool | np.bool_):  # True is not a number of the physics
            raise TypeError
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {v!r} must be a number") from None
    ok = (f >= lower if allow_zero else f > lower) and f <= upper and math.isfinite(f)
    if not ok:
        lo = f">= {lower:g}" if allow_zero else f"> {lower:g}"
        hi = f" and <= {upper:g}" if math.isfinite(upper) else ""
        raise ValueError(f"{name} = {v!r} is out of range: must be finite, {lo}{hi}")
    return f


def parse_preheat(name: str, v: Any, cfg: HsvConfig) -> float:
    """A validated pre-heat duration [s]: finite, in [0, :data:`PREHEAT_MAX_S`] and a
    whole number of the config's thermal steps ``time.preheat_dt`` (the pre-heat marches
    whole steps). ``name`` is the field named in the error (kwarg or reset option)."""
    preheat = _positive(name, v, allow_zero=True, upper=PREHEAT_MAX_S)
    n_pre = preheat / cfg.time.preheat_dt
    if abs(n_pre - round(n_pre)) > 1e-6 * max(n_pre, 1.0):
        raise ValueError(f"{name} = {preheat:g} must be an integer multiple of the "
                         f"config's time.preheat_dt = {cfg.time.preheat_dt:g} s")
    return preheat


def _choice(name: str, v: Any, allowed: Sequence[str]) -> str:
    if not isinstance(v, str) or v not in allowed:
        raise ValueError(f"{name} = {v!r}; allowed: {list(allowed)}")
    return v


def resolve_settings(variant: Mapping[str, Any], *, config: str | os.PathLike | HsvConfig,
                     cs_model: str, fuselage: str | None, fuselage_mass: float | str | None,
                     fuselage_frequency_hz: float | None, control_period: int,
                     episode_duration_s: float, flight_sampling: str, mach: float | None,
                     altitude_km: float | None, alpha_deg: float | None,
                     preheat_s: float | None, reference: Any, disturbance: Any,
                     moment_weight: float, tracking_weight: float, effort_weight: float,
                     termination_penalty: float, moment_ref_nm: float, force_ref_n: float,
                     obs_noise_std: float, delta_limit_deg: float, moment_limit_nm: float,
                     tip_displacement_limit_m: float, thermal_reset_cache: bool,
                     aero_panels: str = "hyperreduced", thermal_flux: str = "deim"
                     ) -> PitchSettings:
    """Validate the env kwargs (``None``/``"default"`` → the variant's default)."""
    if not isinstance(config, HsvConfig | str | os.PathLike):
        raise ValueError(f"config = {config!r} must be a preset name ('paper', 'test'), a "
                         "YAML path or an HsvConfig")
    cfg = config if isinstance(config, HsvConfig) else load_config(config)
    cs_model = _choice("cs_model", cs_model, ("rom", "static"))
    fuselage = _choice("fuselage", variant["fuselage"] if fuselage is None else fuselage,
                       ("spring", "rigid"))
    if fuselage_mass is None:
        fuselage_mass = variant.get("fuselage_mass", "balance")
    if isinstance(fuselage_mass, str):
        _choice("fuselage_mass", fuselage_mass, ("balance", "paper_ratio"))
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
                         f"period (control_period = {int(control_period)} x dt_ae = "
                         f"{dt_c:g} s)")
    flight_sampling = _choice("flight_sampling", flight_sampling,
                              ("fixed", "uniform", "uniform_validated"))
    env = cfg.envelope
    default = FlightSpec(float(variant["mach"]), 1e3 * float(variant["altitude_km"]),
                         math.radians(float(variant["alpha_deg"])))
    given = {k: v for k, v in (("mach", mach), ("altitude_km", altitude_km),
                               ("alpha_deg", alpha_deg)) if v is not None}
    flight = parse_flight(given, default, env, where="flight (kwargs)")
    preheat = (cfg.time.preheat if preheat_s is None
               else parse_preheat("preheat_s", preheat_s, cfg))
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
    weights = RewardWeights(*(_positive(k, v, allow_zero=True, upper=REWARD_WEIGHT_MAX)
                              for k, v in (("moment_weight", moment_weight),
                                           ("tracking_weight", tracking_weight),
                                           ("effort_weight", effort_weight),
                                           ("termination_penalty", termination_penalty))))
    if not isinstance(thermal_reset_cache, bool | np.bool_):
        raise ValueError(f"thermal_reset_cache = {thermal_reset_cache!r} must be True or False")
    return PitchSettings(
        cfg=cfg, cs_model=cs_model, fuselage=fuselage, fuselage_mass=fuselage_mass,
        fuselage_frequency_hz=fuselage_frequency_hz, control_period=int(control_period),
        episode_duration_s=episode_duration_s, flight_sampling=flight_sampling, flight=flight,
        preheat_s=preheat, reference=reference, disturbance=disturbance, weights=weights,
        moment_ref_nm=_positive("moment_ref_nm", moment_ref_nm, allow_zero=True, lower=1.0,
                                upper=1e12),
        force_ref_n=_positive("force_ref_n", force_ref_n, allow_zero=True, lower=1.0,
                              upper=1e12),
        obs_noise_std=_positive("obs_noise_std", obs_noise_std, allow_zero=True, upper=10.0),
        delta_max=delta_max, moment_limit_nm=_positive("moment_limit_nm", moment_limit_nm),
        tip_displacement_limit_m=_positive("tip_displacement_limit_m",
                                           tip_displacement_limit_m),
        thermal_reset_cache=bool(thermal_reset_cache),
        aero_panels=_choice("aero_panels", aero_panels, ("hyperreduced", "all")),
        thermal_flux=_choice("thermal_flux", thermal_flux, ("deim", "full")))


def action_values(action: Any, n: int) -> np.ndarray:
    """Validate the action(s) of ``n`` members: real numbers (bool, integer or float
    dtype), ``n`` of them (shape (1,) or () for one member, (n, 1) or (n,) for n), all
    finite; returns them as float64 (n,). Finite values outside [-1, 1] are clipped by the
    step (documented in the env docs). Raises ValueError naming the shape, dtype or value."""
    shape = f"({n}, 1) or ({n},)" if n > 1 else "(1,)"
    try:
        x = np.asarray(action)
    except Exception:  # noqa: BLE001 - ragged sequences and the like
        raise ValueError(f"action must be an array of shape {shape} of real numbers, got "
                         f"{action!r}") from None
    if x.dtype.kind not in "biuf":
        raise ValueError(f"action must hold real numbers (float, integer or bool dtype), got "
                         f"dtype {x.dtype} ({type(action).__name__})")
    ok = (x.size == n and (x.ndim <= 1 or x.shape in ((n, 1), (1, 1))))
    if not ok:
        raise ValueError(f"action must have shape {shape}, got shape {x.shape}")
    a = np.ascontiguousarray(x, dtype=float).reshape(n)
    if not np.isfinite(a).all():
        raise ValueError(f"action must be finite, got {a.tolist()}")
    return a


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
    """Views of the core's output arena (valid until the next step)."""

    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    diverged: np.ndarray


class PitchCore:
    """Batched env engine over one :class:`Simulation` with N members.

    Per-member scenario and bookkeeping live in arrays/lists indexed by member. Nothing
    here draws random numbers except through the generators the caller passes in, so a
    member fed the same generator as a single env reproduces it.

    Per-member state is the simulator arenas (``sim.state``), the env arena ``_E``, the
    rows named in :attr:`MEMBER_ROWS` and the lists named in :attr:`MEMBER_ITEMS`
    (:mod:`hsv_gym.envs.env_state` snapshots exactly these); every other per-member
    buffer is scratch, named in :attr:`SCRATCH` (tests/test_env_state.py fails on a
    per-member attribute that is in none of the three).
    """

    #: per-member arrays (N, ...) that are state besides the arenas
    MEMBER_ROWS: ClassVar[tuple[str, ...]] = ("_O", "_raw", "obs", "d0")
    #: per-member lists of episode objects (flight, reference schedule, disturbance)
    MEMBER_ITEMS: ClassVar[tuple[str, ...]] = ("flight", "reference", "pulse")
    #: per-member buffers rewritten before they are read (not state)
    SCRATCH: ClassVar[tuple[str, ...]] = ("_a1", "_all")

    def __init__(self, settings: PitchSettings, n: int) -> None:
        from hsv_gym.materials import load_materials
        from hsv_gym.rom.bundle import load_or_build

        self.s = settings
        self.n = int(n)
        self.bundle = load_or_build(settings.cfg, progress=True)
        self.panels = self._panel_sample() if settings.aero_panels == "hyperreduced" else None
        self.flux_sample = self._flux_sample() if settings.thermal_flux == "deim" else None
        self.sim = Simulation(self.bundle, n=self.n, cs_model=settings.cs_model,
                              fuselage=settings.fuselage, panels=self.panels,
                              flux_sample=self.flux_sample)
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
        self.pulse: list[AlphaPulse] = [AlphaPulse()] * N
        # env arenas of the compiled control step (dynamics.step.control_step)
        self._E: np.ndarray = np.zeros((N, 0))
        self._alloc_env(4)
        self._ep = self._env_params()
        self._O = np.zeros((N, len(L.OUT_NAMES)))
        self._raw = np.zeros((N, self.obs_dim))
        self.obs = np.zeros((N, self.obs_dim), dtype=np.float32)
        self._all = np.ones(N, dtype=bool)
        self._a1 = np.zeros(N)  # the single env's action buffer
        #: split the batch over numba's threads (False: the calling thread only)
        self.parallel = N > 1
        self._zp = np.zeros(settings.control_period)
        self.d0 = np.zeros((N, self.m))
        self.trace: list[tuple[float, float, float, float]] | None = None  # member 0
        self._trace_pending = False  # member 0 was reset: record its first trace point
        self._thermal_cache: OrderedDict[tuple, np.ndarray] = OrderedDict()
        # whole start states (simulator arena rows) by flight and α_net(0): a reset at a
        # flight seen before copies the row instead of re-equilibrating (bounded, 512)
        self._state_cache: OrderedDict[tuple, tuple[np.ndarray, np.ndarray]] = OrderedDict()
        env_observe(*self._kargs(), np.arange(N, dtype=np.int64), self._O, self._raw,
                    self.obs)

    def _panel_sample(self):
        """The ECSW sample of the aerodynamic panels (:mod:`hsv_gym.hyperreduction`,
        built once per ROM and cached), or None (all panels) when its marched M_y error
        did not pass the guard."""
        from hsv_gym.hyperreduction import load_or_build as load_hr

        hr = load_hr(self.bundle, progress=True)
        if hr.sample is None or not hr.accepted:
            gym.logger.warn(f"aero_panels='hyperreduced': the panel sample of this ROM did "
                            f"not pass the M_y guard ({hr.report.get('reason')}); using "
                            "all panels")
            return None
        return hr.sample

    def _flux_sample(self):
        """The DEIM sample of the thermal ROM's surface flux for the pre-heat
        (:func:`hsv_gym.hyperreduction.load_or_build_flux_sample`, built once per ROM and
        cached), or None (all panels) when it did not pass its guard."""
        from hsv_gym.hyperreduction import load_or_build_flux_sample

        sample, rep = load_or_build_flux_sample(self.bundle, progress=True)
        if sample is None:
            gym.logger.warn(f"thermal_flux='deim': the flux sample of this ROM did not pass "
                            f"its guard (held-out error {rep.get('heldout_max_rel_T_error')})"
                            "; using all panels")
        return sample

    # ------------------------------------------------------------------ arenas
    def _alloc_env(self, kr: int) -> None:
        """(Re)allocate the env arena for reference schedules of up to ``kr`` switches."""
        old, old_layout = self._E, getattr(self, "_env_layout", None)
        self._env_layout = L.Layout(L.ENV_FIELDS, {"Kr": kr, "Kr1": kr + 1})
        E = np.zeros((self.n, self._env_layout.width))
        self._env_layout.view(E, "ref_t")[:] = np.inf
        if old_layout is not None:
            for name in old_layout.names:
                src = old_layout.view(old, name)
                dst = self._env_layout.view(E, name)
                if src.ndim == 1:
                    dst[:] = src
                else:
                    dst[:, :src.shape[1]] = src
                    if name == "ref_v":  # pad with the last level
                        dst[:, src.shape[1]:] = src[:, -1:]
        self._E = E
        self._offs = self.sim.operators.offsets(self._env_layout)

    def _env(self, name: str) -> np.ndarray:
        return self._env_layout.view(self._E, name)

    def _env_params(self) -> np.ndarray:
        s, cfg = self.s, self.s.cfg
        env, w = cfg.envelope, s.weights
        vals = {"moment_ref": s.moment_ref_nm, "force_ref": s.force_ref_n,
                "delta_max": s.delta_max, "omega": self.omega, "w_moment": w.moment,
                "w_tracking": w.tracking, "w_effort": w.effort,
                "w_termination": w.termination, "moment_limit": s.moment_limit_nm,
                "tip_limit": s.tip_displacement_limit_m,
                "act_delta_limit": min(self.act_delta_limit, 1e300),
                "act_rate_limit": min(self.act_rate_limit, 1e300),
                "T_skin_max": self.T_skin_max, "T_shield_max": self.T_shield_max,
                "mach_lo": env.mach[0], "mach_hi": env.mach[1], "alt_lo": env.altitude[0],
                "alt_hi": env.altitude[1], "an_lo": env.alpha_net[0],
                "an_hi": env.alpha_net[1], "episode_duration": s.episode_duration_s,
                "control_dt": s.control_dt, "d_ref": D_REF, "ddot_ref": DDOT_REF,
                "z_ref": Z_REF, "zdot_ref": ZDOT_REF, "obs_dim": self.obs_dim}
        ep = np.array([float(vals[k]) for k in L.EP_NAMES])
        return np.concatenate([ep, self.low.astype(float), self.high.astype(float)])

    def _kargs(self) -> tuple:
        o, st = self.sim.operators, self.sim.state
        return (o.W, o.WI, self._offs, st.X, st.XI, self._E, self._ep)

    @property
    def z_eq(self) -> np.ndarray:
        """Fuselage z at the start equilibrium of each member's episode [m] (N,)."""
        return self._env("z_eq")

    @property
    def prev_action(self) -> np.ndarray:
        return self._env("prev_action")

    @property
    def delta_target(self) -> np.ndarray:
        return self._env("delta_target")

    def bytes_per_member(self) -> int:
        """Memory of one member's state: simulator arenas + env arena + outputs [B]."""
        total = (self.sim.state.nbytes + self._E.nbytes + self._O.nbytes
                 + self._raw.nbytes + self.obs.nbytes)
        return int(total // self.n)

    def _fuselage_kw(self) -> dict[str, Any]:
        return {"fuselage_mass": self.s.fuselage_mass,
                "fuselage_frequency_hz": self.s.fuselage_frequency_hz}

    # ------------------------------------------------------------------ scenarios
    def draw_scenario(self, rng: np.random.Generator, options: Mapping[str, Any] | None
                      ) -> EpisodeScenario:
        """Flight, reference, disturbance and pre-heat of one episode (validated
        ``options``; the pre-heat is ``options["preheat_s"]`` or the ``preheat_s``
        kwarg)."""
        s = self.s
        options = {} if options is None else options
        if not isinstance(options, Mapping):
            raise ValueError(f"reset options must be a dict with keys {list(RESET_OPTION_KEYS)}"
                             f", got {type(options).__name__}")
        extra = set(options) - set(RESET_OPTION_KEYS)
        if extra:
            names = sorted(k if isinstance(k, str) else repr(k) for k in extra)
            raise ValueError(f"reset options: unknown key(s) {names}; allowed: "
                             f"{list(RESET_OPTION_KEYS)}")
        env = s.cfg.envelope
        ref_spec = options.get("reference", s.reference)
        dist_spec = options.get("disturbance", s.disturbance)
        if "flight" in options:
            flight = parse_flight(options["flight"], s.flight, env, where="options['flight']")
            sampled = False
        else:
            flight, sampled = s.flight, s.flight_sampling != "fixed"
        random_ref = ((isinstance(ref_spec, str) and ref_spec == "random_steps")
                      or (isinstance(ref_spec, Mapping)
                          and isinstance(ref_spec.get("type"), str)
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
        preheat = (parse_preheat("options['preheat_s']", options["preheat_s"], s.cfg)
                   if "preheat_s" in options else s.preheat_s)
        return EpisodeScenario(flight, ref, pulse, preheat)

    # ------------------------------------------------------------------ reset
    @staticmethod
    def _thermal_key(fc: FlightCondition, preheat_s: float) -> tuple:
        return (fc.mach, fc.altitude, fc.alpha, fc.delta0, fc.T0, float(preheat_s))

    def prime_thermal_cache(self, flights: Sequence[Mapping[str, Any] | FlightSpec],
                            progress: bool = False, preheat_s: float | None = None) -> int:
        """Pre-heat the episode start states of ``flights`` (dicts with mach, altitude_km,
        alpha_deg, validated like reset options) into the reset cache now, so that resets
        at these flights skip the pre-heat march (the same states a reset would compute),
        for the pre-heat ``preheat_s`` [s] (None: the ``preheat_s`` kwarg's). Returns how
        many were computed; 0 when ``thermal_reset_cache`` is off."""
        s = self.s
        if not s.thermal_reset_cache:
            return 0
        pre = s.preheat_s if preheat_s is None else parse_preheat("preheat_s", preheat_s,
                                                                  s.cfg)
        from tqdm.auto import tqdm

        done = 0
        env = s.cfg.envelope
        for j, f in enumerate(tqdm(list(flights), desc="pre-heating episode starts",
                                   disable=not progress, leave=False)):
            spec = parse_flight(f, s.flight, env, where=f"flights[{j}]")
            fc = FlightCondition(spec.mach, spec.altitude, spec.alpha)
            key = self._thermal_key(fc, pre)
            if key not in self._thermal_cache:
                self._cache_thermal(key, self.sim.preheated_state(fc, pre))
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
        thermally buckled: the hot, high-q∞ corner of Table 3, see ``hsv-gym stability``),
        and where the bundle's full-order buckling map marks the flight buckled
        (:meth:`_map_buckled`), a *sampled* flight is redrawn, at most 20 times; a flight
        given explicitly (kwargs or ``options['flight']``) raises ValueError naming it. With
        ``flight_sampling="uniform_validated"`` flights whose pre-heated state is outside
        the ROM's validated region (:meth:`_validated`) are redrawn too (at most 50).
        """
        snapshot = self._member_snapshot(i)
        try:
            self._start_member(i, rng, options)
        except BaseException:
            # atomic: a failed reset (no equilibrium, every redraw buckled, bad options)
            # leaves member i exactly as it was, never a half-reset simulator row
            self._member_restore(i, snapshot)
            raise

    def _member_snapshot(self, i: int) -> tuple[Any, ...]:
        """Copies of member i's state (the rows :mod:`hsv_gym.envs.env_state` captures,
        raw: a few microseconds) for :meth:`_member_restore`."""
        st = self.sim.state
        rows = {name: getattr(self, name)[i].copy() for name in self.MEMBER_ROWS}
        items = {name: getattr(self, name)[i] for name in self.MEMBER_ITEMS}
        trace = None if self.trace is None or i != 0 else (list(self.trace),
                                                             self._trace_pending)
        return (st.X[i].copy(), st.XI[i].copy(), self._env_layout, self._E[i].copy(), rows,
                items, trace)

    def _member_restore(self, i: int, snap: tuple[Any, ...]) -> None:
        X, XI, layout, E, rows, items, trace = snap
        st = self.sim.state
        st.X[i], st.XI[i] = X, XI
        if layout is self._env_layout:
            self._E[i] = E
        else:  # the failed reset grew the env arena (a longer reference schedule)
            for name in layout.names:
                src = layout.view(E[None, :], name)[0]
                full = self._env_layout.view(self._E, name)
                if np.ndim(src) == 0:
                    full[i] = src
                else:
                    dst = full[i]
                    dst[:src.shape[0]] = src
                    if name == "ref_v":
                        dst[src.shape[0]:] = src[-1]
                    elif name == "ref_t":
                        dst[src.shape[0]:] = np.inf
        for name, row in rows.items():
            getattr(self, name)[i] = row
        for name, item in items.items():
            getattr(self, name)[i] = item
        if trace is not None and self.trace is not None:
            self.trace[:] = trace[0]
            self._trace_pending = trace[1]

    def _start_member(self, i: int, rng: np.random.Generator,
                      options: Mapping[str, Any] | None) -> None:
        sampled = (self.s.flight_sampling != "fixed"
                   and not (isinstance(options, Mapping) and "flight" in options))
        validated = sampled and self.s.flight_sampling == "uniform_validated"
        err: SimulationError | None = None
        for _ in range(50 if validated else 20 if sampled else 1):
            scenario = self.draw_scenario(rng, options)
            if self._map_buckled(scenario.flight, scenario.preheat_s):
                margin = self.bundle.cfg.rom.buckling_margin
                err = SimulationError(
                    "the ROM's full-order buckling map puts this flight in the buckled "
                    "region after the pre-heat" + (
                        f" or in the band next to it (mapped lowest eigenvalue below "
                        f"rom.buckling_margin = {margin:g} x the envelope median; allowed "
                        "0 <= rom.buckling_margin <= 0.9)" if margin > 0 else ""))
                continue
            try:
                self.reset_member(i, scenario)
            except SimulationError as e:
                err = e
                continue
            if not validated or self._validated(i):
                return
            err = SimulationError("the pre-heated state lies outside the ROM's validated "
                                  "region (kriging extrapolation or indefinite k*)")
        f = scenario.flight
        where = (f"flight mach = {f.mach:g}, altitude_km = {f.altitude / 1e3:g}, alpha_deg = "
                 f"{math.degrees(f.alpha):g} (preheat_s = {scenario.preheat_s:g})")
        if validated:
            raise ValueError(f"flight_sampling='uniform_validated': 50 sampled flights in a "
                             f"row start outside the ROM's validated region (last: {where}: "
                             f"{err}); use flight_sampling='uniform' or another preheat_s")
        raise ValueError(
            f"{where}: {err}. The pre-heated surface is thermally buckled there, close to "
            "it or too hot; use a higher altitude, a lower Mach number, a lower alpha or a "
            "shorter pre-heat"
            + (" (20 sampled flights in a row)" if sampled else "")) from err

    def _map_buckled(self, flight: FlightSpec, preheat_s: float) -> bool:
        """The flight lies in the region where the full-order surface is buckled after the
        pre-heat, by the bundle's buckling map (:func:`hsv_gym.rom.envelope.map_buckled`;
        False without a map for this pre-heat). The envs refuse such a flight given
        explicitly and redraw a sampled one, whatever the ROM (which may not buckle
        there) would do."""
        from hsv_gym.rom.envelope import map_buckled

        return bool(map_buckled(self.bundle, flight.mach, flight.alpha, flight.altitude,
                                preheat=preheat_s))

    def _validated(self, i: int) -> bool:
        """Member i starts inside the ROM's validated region: its thermal state is inside
        the kriging training box and its reduced stiffness k* is positive definite."""
        b, st = self.bundle, self.sim.state
        inside = not bool(b.surrogate.gp.extrapolating(st.a[i:i + 1, :b.kriging_dims])[0])
        return inside and bool(np.linalg.eigvalsh(st.k[i])[0] > 0.0)

    def _start_refusal(self, i: int) -> str | None:
        """Why member i's pre-heated start state is not a valid episode start, or None:
        the guards at the episode's own flight and pre-heat: the ROM's reduced
        stiffness k* is positive definite (not buckled), and the skin and heat-shield
        maxima are at or below their materials' limits (the thermal_limit termination
        would end the episode at its first step). Needs :func:`env_observe` of member i."""
        lam = float(np.linalg.eigvalsh(self.sim.state.k[i])[0])
        if not lam > 0.0:
            return ("the pre-heated surface is buckled in the ROM (lowest eigenvalue of the "
                    f"reduced stiffness k* = {lam:.3g} <= 0)")
        skin, shield = float(self._O[i, L.O_SKIN]), float(self._O[i, L.O_SHIELD])
        if not skin <= self.T_skin_max:
            return (f"the pre-heated skin starts at {skin:.0f} K, above its limit "
                    f"{self.T_skin_max:.0f} K (TIMETAL 834)")
        if not shield <= self.T_shield_max:
            return (f"the pre-heated heat shield starts at {shield:.0f} K, above its limit "
                    f"{self.T_shield_max:.0f} K (René 41)")
        return None

    def reset_member(self, i: int, scenario: EpisodeScenario) -> None:
        """Pre-heat (or take the cached pre-heated state), equilibrate, start member i;
        SimulationError when the start state fails :meth:`_start_refusal` (the caller
        redraws a sampled flight or names an explicit one)."""
        flight, ref, pulse, preheat = scenario
        s = self.s
        fc = FlightCondition(flight.mach, flight.altitude, flight.alpha)
        key = self._thermal_key(fc, preheat)
        st = self.sim.state
        # the start state depends on the pulse only through α_net at t = 0
        on0 = pulse.t_start <= 1e-12 < pulse.t_start + pulse.duration
        skey = key + (pulse.amplitude if on0 else 0.0,)
        row = self._state_cache.get(skey) if s.thermal_reset_cache else None
        if row is not None:  # the exact start state a reset computed before
            st.X[i], st.XI[i], refusal = row
            st.pulse[i] = (pulse.t_start, pulse.duration, pulse.amplitude)
        else:
            cached = self._thermal_cache.get(key) if s.thermal_reset_cache else None
            idx = np.array([i])
            self.sim.reset([fc], preheat=preheat, pulse=[pulse], idx=idx,
                           thermal_state=None if cached is None else cached[None, :],
                           **self._fuselage_kw())
            # anchor the temperature maxima now, so a cache hit starts anchored (the
            # anchor is a function of the state: the maxima stay bitwise the same)
            env_observe(*self._kargs(), np.array([i], dtype=np.int64), self._O,
                        self._raw, self.obs)
            refusal = self._start_refusal(i)
            if s.thermal_reset_cache:
                if cached is None:
                    self._cache_thermal(key, st.a[i].copy())
                self._state_cache[skey] = (st.X[i].copy(), st.XI[i].copy(), refusal)
                while len(self._state_cache) > 512:
                    self._state_cache.popitem(last=False)
        if refusal is not None:
            raise SimulationError(refusal)
        st = self.sim.state
        self.flight[i], self.reference[i], self.pulse[i] = flight, ref, pulse
        self._set_reference_arrays(i, ref)
        self.prev_action[i] = 0.0
        self.delta_target[i] = 0.0
        self.z_eq[i] = st.q_n[i, 0]
        self.d0[i] = st.d_n[i]
        self._O[i] = 0.0
        if i == 0 and self.trace is not None:
            self.trace.clear()
            self._trace_pending = True

    # ------------------------------------------------------------------ observation
    def _set_reference_arrays(self, i: int, ref: ReferenceSchedule) -> None:
        """Write member i's schedule into the env arena: switch times (+inf padded) and
        levels (padded with the last), the layout the compiled step evaluates."""
        K = max(len(ref.times), 1)
        if K > self._env_layout.shapes["ref_t"][0]:
            self._alloc_env(K)
        rt, rv = self._env("ref_t"), self._env("ref_v")
        rt[i] = np.inf
        rt[i, :len(ref.times)] = ref.times
        levels = (ref.initial, *ref.values)
        rv[i] = levels[-1]
        rv[i, :len(levels)] = levels

    def observe(self, idx: Sequence[int], rngs: Sequence[np.random.Generator]) -> None:
        """Info numbers and (noisy, clipped, float32) observations of the members idx at
        their current state, into :attr:`obs` (after a reset; a step writes them itself)."""
        idx = np.ascontiguousarray(np.asarray(idx, dtype=np.int64).reshape(-1))
        if idx.size == 0:
            return
        env_observe(*self._kargs(), idx, self._O, self._raw, self.obs)
        self._add_noise(idx, rngs)
        if self._trace_pending and 0 in idx:
            self._trace_pending = False
            self._record_trace()

    def _add_noise(self, idx: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        """Gaussian observation noise (``obs_noise_std``) from each member's generator, in
        member order, added to the scaled observation before clipping."""
        s = self.s
        if s.obs_noise_std <= 0 or idx.size == 0:
            return
        rows = self._raw[idx] + s.obs_noise_std * np.array(
            [rng.standard_normal(self.obs_dim) for rng in rngs]).reshape(idx.size, -1)
        rows = np.where(np.isfinite(rows), rows, 0.0)
        self.obs[idx] = np.clip(rows, self.low, self.high).astype(np.float32)

    def info_arrays(self) -> dict[str, np.ndarray | list]:
        """Physical values of every member (SI: N·m, N, rad, K, s, m), the reward terms of
        the last step and the termination reason (one copy of the output arena, then
        column views of it)."""
        O = self._O.copy()
        info: dict[str, Any] = {k: O[:, j] for j, k in enumerate(L.OUT_NAMES)
                                if j >= L.O_TIME}
        info["alpha_net_in_envelope"] = O[:, L.O_AN_IN] != 0.0
        info["secant_updates"] = O[:, L.O_SECANT].astype(np.int64)
        info["rom_extrapolating"] = O[:, L.O_EXTRAP] != 0.0
        for k in REWARD_KEYS:
            info[k] = O[:, L.OUT_NAMES.index(k)]
        info["termination_reason"] = [REASON_NAMES[int(c)] for c in O[:, L.O_REASON]]
        return info

    def info_row(self, i: int, row: list[float] | None = None) -> dict[str, Any]:
        """``info`` of member i as Python scalars (the single env's info dict); ``row``:
        ``self._O[i].tolist()`` if the caller has it already."""
        row = self._O[i].tolist() if row is None else row
        out = dict(zip(_INFO_KEYS, [row[j] for j in _INFO_COLS]))
        out["alpha_net_in_envelope"] = row[L.O_AN_IN] != 0.0
        out["secant_updates"] = int(row[L.O_SECANT])
        out["rom_extrapolating"] = row[L.O_EXTRAP] != 0.0
        out["termination_reason"] = REASON_NAMES[int(row[L.O_REASON])]
        return out

    # ------------------------------------------------------------------ step
    def step(self, actions: np.ndarray, active: np.ndarray,
             rngs: Sequence[np.random.Generator] | None = None) -> _StepResult:
        """Validate the actions (N,) and :meth:`advance`; returns views of the outputs."""
        a = np.ascontiguousarray(np.asarray(actions, dtype=float).reshape(self.n))
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a.tolist()}")
        act = self._all if active is self._all else np.ascontiguousarray(active, dtype=bool)
        self.advance(a, act, rngs)
        O = self._O
        return _StepResult(O[:, L.O_REWARD], O[:, L.O_TERM] != 0.0, O[:, L.O_TRUNC] != 0.0,
                           O[:, L.O_DIV] != 0.0)

    def advance(self, a: np.ndarray, active: np.ndarray,
                rngs: Sequence[np.random.Generator] | None = None) -> None:
        """Advance the ``active`` members by one control period in ONE compiled call
        (:func:`hsv_gym.dynamics.step.control_step`): actuator command, substeps, Δt_AT
        refreshes, reward terms, termination, info numbers and observations, written into
        the output arena; inactive members are not touched. ``a``: finite float64 (N,)
        actions (validated by the caller); ``rngs`` (one per member) draw the observation
        noise. The kernels raise no floating-point warnings: trouble shows as a member's
        ``diverged`` flag, never as NaN in the outputs."""
        o, st = self.sim.operators, self.sim.state
        kernel = control_step if self.parallel else control_step_serial
        kernel(o.W, o.WI, self._offs, st.X, st.XI, self._E, self._ep, a, active,
               self.s.control_period, self._zp, self._O, self._raw, self.obs)
        if self.s.obs_noise_std > 0 and rngs is not None:
            ok = np.flatnonzero(active & (self._O[:, L.O_DIV] == 0.0))
            self._add_noise(ok, [rngs[i] for i in ok])
        if self.trace is not None and active[0]:
            self._record_trace()

    def _record_trace(self) -> None:
        o = self._O[0]
        self.trace.append((float(o[L.O_TIME]), float(o[L.O_MY]), float(o[L.O_DELTA]),
                           float(o[L.O_DREF])))


_INFO_COLS = tuple(range(L.O_TIME, len(L.OUT_NAMES))) + tuple(
    L.OUT_NAMES.index(k) for k in REWARD_KEYS)
_INFO_KEYS = tuple(L.OUT_NAMES[j] for j in _INFO_COLS)


# ---------------------------------------------------------------------------- single env
class PitchEnv(gym.Env[np.ndarray, np.ndarray], utils.EzPickle):
    """Base of the pitch envs (see :class:`~hsv_gym.envs.coupled_pitch.CoupledPitchEnv`
    and :class:`~hsv_gym.envs.surface_pitch.SurfacePitchEnv` for the manual).

    Subclasses only set :attr:`_variant`: the defaults of ``fuselage``, the flight
    condition (``mach``, ``altitude_km``, ``alpha_deg``), ``reference`` and
    ``disturbance``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"],
                                          "render_fps": 100}
    _variant: ClassVar[dict[str, Any]] = {}
    #: the registered spec with max_episode_steps = this env's episode length (no TimeLimit)
    spec = EpisodeLengthSpec(lambda env: env.settings.episode_steps)

    def __init__(
        self,
        config: str | os.PathLike | HsvConfig = "paper",
        cs_model: Literal["rom", "static"] = "rom",
        fuselage: Literal["spring", "rigid"] | None = None,
        fuselage_mass: float | Literal["balance", "paper_ratio"] | None = None,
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
        aero_panels: Literal["hyperreduced", "all"] = "hyperreduced",
        thermal_flux: Literal["deim", "full"] = "deim",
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
        self._elapsed = 0  # control steps of the current episode
        self._ended = False  # the last step terminated or truncated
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

    @property
    def episode_reference(self) -> ReferenceSchedule:
        """The current episode's whole reference schedule δ_ref(t) [rad], as drawn or
        given at ``reset`` (frozen; what a clairvoyant reference controller may read —
        the observation shows only δ_ref at t and t + one control period)."""
        return self._core.reference[0]

    @property
    def episode_disturbance(self) -> AlphaPulse:
        """The current episode's α_net disturbance pulse (frozen; never observed)."""
        return self._core.pulse[0]

    def _info(self) -> dict[str, Any]:
        return self._core.info_row(0)

    def prime_thermal_cache(self, flights, progress: bool = False,
                            preheat_s: float | None = None) -> int:
        """See :meth:`PitchCore.prime_thermal_cache` (episode-start pre-heats of
        ``flights`` computed now, so resets at them skip the pre-heat march)."""
        return self._core.prime_thermal_cache(flights, progress=progress, preheat_s=preheat_s)

    def get_state(self) -> PitchState:
        """The complete, exact state of this env (simulator, env layer, random generator,
        episode counters) as a picklable :class:`~hsv_gym.envs.env_state.PitchState`;
        :meth:`set_state` with it makes the following steps reproduce this env's
        trajectory bitwise (see :mod:`hsv_gym.envs.env_state`)."""
        return capture_state(self._core, 0, env_class=type(self),
                             env_id=None if self.spec is None else self.spec.id,
                             rng=self._np_random, rng_seed=self._np_random_seed,
                             elapsed_steps=self._elapsed, needs_reset=self._ended)

    def set_state(self, state: PitchState) -> None:
        """Restore a state from :meth:`get_state` of an env of the same class, config, ROM
        and settings (or a member of the matching native vector env); anything else
        raises :class:`~hsv_gym.envs.env_state.StateMismatchError` naming what differs."""
        rng = restore_state(self._core, 0, state, type(self))
        self._np_random = rng
        self._np_random_seed = (None if rng is None else -1 if state.rng_seed is None
                                else state.rng_seed)
        self._elapsed = state.elapsed_steps
        self._ended = state.needs_reset

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        # atomic: a reset that raises restores the generator too (start_member restores
        # the member), so the env is exactly as before the call
        rng, rng_seed = self._np_random, self._np_random_seed
        try:
            super().reset(seed=seed)
            self._core.start_member(0, self.np_random, options)
        except BaseException:
            self._np_random, self._np_random_seed = rng, rng_seed
            raise
        self._core.observe([0], [self.np_random])
        self._elapsed = 0
        self._ended = False
        if self.render_mode == "human":
            self.render()
        return self._core.obs[0].copy(), self._info()

    def step(self, action):
        core = self._core
        core._a1[0] = action_values(action, 1)[0]
        core.advance(core._a1, core._all, [self.np_random])
        row = core._O[0].tolist()
        self._elapsed += 1
        term, trunc = row[L.O_TERM] != 0.0, row[L.O_TRUNC] != 0.0
        self._ended = term or trunc
        if self.render_mode == "human":
            self.render()
        return core.obs[0].copy(), row[L.O_REWARD], term, trunc, core.info_row(0, row)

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
