"""The batched engine of the pitch envs: one :class:`Simulation` of N members and the
arenas of the env layer's compiled step.

Design: :class:`PitchCore` owns the simulator, the env arena (reference schedules,
start equilibria, the substep statistics of the reward), the output arena (reward terms,
flags, ``info`` numbers; columns :data:`hsv_gym.envs.mdp.OUT_NAMES`) and the observation
buffers, and drives the compiled step (:mod:`hsv_gym.envs.kernel`). The single env
(:class:`~hsv_gym.envs.pitch_base.PitchEnv`) is a batch of one through this core, and the
native vector env (:mod:`hsv_gym.envs.vector`) a batch of N through the same code, so both
produce bitwise the same numbers: the Simulation and the kernels use row kernels whose
result per member does not depend on the batch size, and members are reset one at a time
(tests/test_vector_env.py checks the equality). Episodes are drawn by
:class:`~hsv_gym.envs.episodes.EpisodeSampler`, start states cached by
:class:`~hsv_gym.envs.start_cache.StartStateCache`. The core owns no physics.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from hsv_gym.dynamics import layout as L
from hsv_gym.dynamics.simulation import AlphaPulse, FlightCondition, Simulation, SimulationError
from hsv_gym.envs import kernel as _kernel
from hsv_gym.envs import mdp as M
from hsv_gym.envs.episodes import EpisodeSampler, EpisodeScenario
from hsv_gym.envs.kwargs import PitchSettings, parse_preheat
from hsv_gym.envs.scenarios import FlightSpec, ReferenceSchedule, parse_flight
from hsv_gym.envs.start_cache import StartStateCache

__all__ = ["PitchCore", "StepResult", "operators_fingerprint"]

# the compiled kernels (numba dispatchers, called with the arena tuple of kernel_args)
control_step: Callable[..., Any] = _kernel.control_step
control_step_serial: Callable[..., Any] = _kernel.control_step_serial
env_observe: Callable[..., Any] = _kernel.env_observe


@dataclass
class StepResult:
    """Views of the core's output arena (valid until the next step)."""

    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    diverged: np.ndarray


#: contiguous chunks of the operator arena W summarised by :meth:`PitchCore.rom_fingerprint`
FINGERPRINT_CHUNKS = 64


def operators_fingerprint(W: np.ndarray, WI: np.ndarray) -> dict[str, Any]:
    """:meth:`PitchCore.rom_fingerprint` of the packed operator arenas ``W`` (float) and
    ``WI`` (integer)."""
    wi = np.ascontiguousarray(WI)
    h = hashlib.sha256(str((wi.shape, np.asarray(W).shape)).encode() + wi.tobytes())
    w = np.nan_to_num(np.asarray(W, dtype=float).ravel(), posinf=0.0, neginf=0.0)
    tau = 1e-12 * float(np.max(np.abs(w))) if w.size else 1.0
    w = np.arcsinh(w / (tau if tau > 0 else 1.0))
    r = np.random.default_rng(0).standard_normal(w.size)
    chunks = []
    for part_w, part_r in zip(np.array_split(w, FINGERPRINT_CHUNKS),
                              np.array_split(r, FINGERPRINT_CHUNKS), strict=True):
        rw = part_r * part_w
        den = float(np.abs(rw).sum())
        chunks.append(float(rw.sum() / den) if den > 0 else 0.0)
    return {"layout": h.hexdigest()[:16], "chunks": chunks}


# the single env's info dict, from the MDP table: every info field then the reward terms
# (key order of info_arrays), the bool and int fields converted after (a step's hot path)
_INFO_COLS = (*range(M.O_INFO, M.O_INFO + len(M.INFO_FIELDS)),
              *range(M.O_TERM0, M.O_TERM0 + M.N_TERMS))
_INFO_KEYS = (*(f.name for f in M.INFO_FIELDS), *M.REWARD_KEYS)
_INFO_BOOL = tuple((f.name, j) for j, f in enumerate(M.INFO_FIELDS, start=M.O_INFO)
                   if f.kind == "bool")
_INFO_INT = tuple((f.name, j) for j, f in enumerate(M.INFO_FIELDS, start=M.O_INFO)
                  if f.kind == "int")


class PitchCore:
    """Batched env engine over one :class:`Simulation` with N members.

    Per-member state is the simulator arenas (``sim.state``), the env arena
    :attr:`env_arena`, the rows named in :attr:`MEMBER_ROWS` and the lists named in
    :attr:`MEMBER_ITEMS` (:mod:`hsv_gym.envs.env_state` snapshots exactly these); every
    other per-member buffer is scratch, named in :attr:`SCRATCH` (tests/test_env_state.py
    fails on a per-member attribute that is in none of the three). Nothing here draws
    random numbers except through the generators the caller passes in.
    """

    #: per-member arrays (N, ...) that are state besides the arenas
    MEMBER_ROWS: ClassVar[tuple[str, ...]] = ("out", "raw", "obs", "d0")
    #: per-member lists of episode objects (flight, reference schedule, disturbance)
    MEMBER_ITEMS: ClassVar[tuple[str, ...]] = ("flight", "reference", "pulse")
    #: per-member buffers rewritten before they are read (not state)
    SCRATCH: ClassVar[tuple[str, ...]] = ("action_buffer", "all_members")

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
        self.structure, self.low, self.high = M.observation_layout(self.m)
        self.obs_dim = int(self.low.size)
        self.sampler = EpisodeSampler(settings)
        self.cache = StartStateCache()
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
        #: env arena of the compiled step (N, env_layout.width), fields mdp.ENV_FIELDS
        self.env_arena: np.ndarray = np.zeros((N, 0))
        self.env_layout: L.Layout | None = None
        self.grow_env_arena(4)
        #: env parameters of the compiled step (mdp.ENV_PARAMS, weights, offsets, bounds)
        self.params = self._env_params()
        #: output arena (N, len(mdp.OUT_NAMES))
        self.out = np.zeros((N, M.N_OUT))
        #: scaled float64 observations before noise and clipping
        self.raw = np.zeros((N, self.obs_dim))
        self.obs = np.zeros((N, self.obs_dim), dtype=np.float32)
        self.all_members = np.ones(N, dtype=bool)
        self.action_buffer = np.zeros(N)  # the single env's action buffer
        #: split the batch over numba's threads (False: the calling thread only)
        self.parallel = N > 1
        self._zp = np.zeros(settings.control_period)
        self.d0 = np.zeros((N, self.m))
        self.trace: list[tuple[float, float, float, float]] | None = None  # member 0
        self._trace_pending = False  # member 0 was reset: record its first trace point
        self._rom_id: str | None = None
        self._rom_fp: dict[str, Any] | None = None
        env_observe(*self.kernel_args(), np.arange(N, dtype=np.int64), self.out, self.raw,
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

    # ------------------------------------------------------------------ identity
    def rom_identity(self) -> str:
        """SHA-256 (16 hex chars) of the packed immutable operators the compiled step reads
        (ROM, panel sample, fuselage and CS model all end up there): equal identities mean
        the same dynamics bitwise. Computed once."""
        if self._rom_id is None:
            o = self.sim.operators
            h = hashlib.sha256()
            for a in (o.W, o.WI):
                h.update(str(a.shape).encode())
                h.update(np.ascontiguousarray(a).tobytes())
            self._rom_id = h.hexdigest()[:16]
        return self._rom_id

    def rom_fingerprint(self) -> dict[str, Any]:
        """A round-off-tolerant identity of the operators the compiled step reads, for
        artifacts that outlive a ROM build (shipped policies): ``layout`` — SHA-256 of the
        integer arena WI (dimensions and offsets, exact) and W's length; ``chunks`` — the
        entries of W compressed to a_i = asinh(W_i / τ) (τ = 1e-12 max|W|: the sign and
        the logarithm of the magnitude, so a stiffness of 1e7 and a mode-shape entry of
        0.1 weigh alike and relative round-off stays round-off), cut into
        :data:`FINGERPRINT_CHUNKS` contiguous chunks, each projected on a fixed
        pseudo-random vector r and divided by its Σ|r_i a_i|; values in [-1, 1].

        :meth:`rom_identity` (bitwise) changes with any round-off, e.g. a ROM rebuilt with
        another BLAS thread count; this one changes by ~1e-8 then and by O(0.1) when an
        operator really differs (another basis sign, panel sample or model). Computed
        once."""
        if self._rom_fp is None:
            o = self.sim.operators
            self._rom_fp = operators_fingerprint(o.W, o.WI)
        return self._rom_fp

    def settings_fingerprint(self) -> tuple[tuple[str, str], ...]:
        """The env settings other than the configuration (covered by its hash), as
        ``(name, repr)`` pairs (every field of :class:`PitchSettings`)."""
        s = self.s
        return tuple((f.name, repr(getattr(s, f.name))) for f in dataclasses.fields(s)
                     if f.name != "cfg")

    # ------------------------------------------------------------------ arenas
    def grow_env_arena(self, kr: int) -> None:
        """(Re)allocate the env arena for reference schedules of up to ``kr`` switches,
        keeping every member's fields."""
        old, old_layout = self.env_arena, self.env_layout
        layout = L.Layout(M.ENV_FIELDS, {"Kr": kr, "Kr1": kr + 1, "ns": L.N_SUBSTEP_STATS})
        E = np.zeros((self.n, layout.width))
        layout.view(E, "ref_t")[:] = np.inf
        if old_layout is not None:
            for name in old_layout.names:
                src = old_layout.view(old, name)
                dst = layout.view(E, name)
                if src.ndim == 1:
                    dst[:] = src
                else:
                    dst[:, :src.shape[1]] = src
                    if name == "ref_v":  # pad with the last level
                        dst[:, src.shape[1]:] = src[:, -1:]
        self.env_layout = layout
        self.env_arena = E
        self.offsets = self.sim.operators.offsets(layout)

    def env_field(self, name: str) -> np.ndarray:
        """Named view (N, ...) of the env arena (writes go through)."""
        assert self.env_layout is not None
        return self.env_layout.view(self.env_arena, name)

    def _env_params(self) -> np.ndarray:
        s, cfg = self.s, self.s.cfg
        env = cfg.envelope
        vals = {"moment_ref": s.moment_ref_nm, "force_ref": s.force_ref_n,
                "delta_max": s.delta_max, "omega": self.omega,
                "moment_limit": s.moment_limit_nm, "tip_limit": s.tip_displacement_limit_m,
                "act_delta_limit": min(self.act_delta_limit, 1e300),
                "act_rate_limit": min(self.act_rate_limit, 1e300),
                "T_skin_max": self.T_skin_max, "T_shield_max": self.T_shield_max,
                "mach_lo": env.mach[0], "mach_hi": env.mach[1], "alt_lo": env.altitude[0],
                "alt_hi": env.altitude[1], "an_lo": env.alpha_net[0],
                "an_hi": env.alpha_net[1], "episode_duration": s.episode_duration_s,
                "control_dt": s.control_dt, "d_ref": M.D_REF, "ddot_ref": M.DDOT_REF,
                "z_ref": M.Z_REF, "zdot_ref": M.ZDOT_REF}
        ep = np.concatenate([np.array([float(vals[k]) for k in M.ENV_PARAMS]),
                             s.weights.vector(), M.block_offsets(self.m),
                             self.low.astype(float), self.high.astype(float)])
        assert ep.size == M.env_params_size(self.obs_dim)
        return ep

    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """The leading arguments of every env kernel: W, WI, offsets, X, XI, E, ep."""
        o, st = self.sim.operators, self.sim.state
        return (o.W, o.WI, self.offsets, st.X, st.XI, self.env_arena, self.params)

    @property
    def z_eq(self) -> np.ndarray:
        """Fuselage z at the start equilibrium of each member's episode [m] (N,)."""
        return self.env_field("z_eq")

    @property
    def prev_action(self) -> np.ndarray:
        return self.env_field("prev_action")

    @property
    def delta_target(self) -> np.ndarray:
        return self.env_field("delta_target")

    def bytes_per_member(self) -> int:
        """Memory of one member's state: simulator arenas + env arena + outputs [B]."""
        total = (self.sim.state.nbytes + self.env_arena.nbytes + self.out.nbytes
                 + self.raw.nbytes + self.obs.nbytes)
        return int(total // self.n)

    def _fuselage_kw(self) -> dict[str, Any]:
        return {"fuselage_mass": self.s.fuselage_mass,
                "fuselage_frequency_hz": self.s.fuselage_frequency_hz}

    # ------------------------------------------------------------------ reset
    def draw_scenario(self, rng: np.random.Generator, options: Mapping[str, Any] | None
                      ) -> EpisodeScenario:
        """See :meth:`hsv_gym.envs.episodes.EpisodeSampler.draw`."""
        return self.sampler.draw(rng, options)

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
            key = self.cache.thermal_key(fc, pre)
            if not self.cache.has_thermal(key):
                self.cache.put_thermal(key, self.sim.preheated_state(fc, pre))
                done += 1
        return done

    def start_member(self, i: int, rng: np.random.Generator,
                     options: Mapping[str, Any] | None) -> None:
        """Draw the scenario of member i and reset it (atomic: on any failure member i is
        left exactly as it was).

        Where the pre-heated surface has no static aeroelastic equilibrium (it is
        thermally buckled: the hot, high-q∞ corner of Table 3, see ``hsv-gym stability``),
        where the bundle's full-order buckling map marks the flight buckled
        (:meth:`map_buckled`), or where the start fails :meth:`start_refusal`, a *sampled*
        flight is redrawn (:meth:`EpisodeSampler.start`); a flight given explicitly
        raises ValueError naming it. With ``flight_sampling="uniform_validated"`` flights
        whose pre-heated state is outside the ROM's validated region (:meth:`validated`)
        are redrawn too.
        """
        snapshot = self.member_snapshot(i)
        try:
            self.sampler.start(rng, options, lambda sc, v: self._try_start(i, sc, v))
        except BaseException:
            # atomic: a failed reset (no equilibrium, every redraw buckled, bad options)
            # leaves member i exactly as it was, never a half-reset simulator row
            self.member_restore(i, snapshot)
            raise

    def _try_start(self, i: int, scenario: EpisodeScenario, validated: bool
                   ) -> SimulationError | None:
        """Start member i at ``scenario`` (``validated``: inside the ROM's validated region
        only); why it refused, or None."""
        if self.map_buckled(scenario.flight, scenario.preheat_s):
            margin = self.bundle.cfg.rom.buckling_margin
            return SimulationError(
                "the ROM's full-order buckling map puts this flight in the buckled "
                "region after the pre-heat" + (
                    f" or in the band next to it (mapped lowest eigenvalue below "
                    f"rom.buckling_margin = {margin:g} x the envelope median; allowed "
                    "0 <= rom.buckling_margin <= 0.9)" if margin > 0 else ""))
        try:
            self.reset_member(i, scenario)
        except SimulationError as e:
            return e
        if validated and not self.validated(i):
            return SimulationError("the pre-heated state lies outside the ROM's validated "
                                   "region (kriging extrapolation or indefinite k*)")
        return None

    def member_snapshot(self, i: int) -> tuple[Any, ...]:
        """Copies of member i's state (the rows :mod:`hsv_gym.envs.env_state` captures,
        raw: a few microseconds) for :meth:`member_restore`."""
        st = self.sim.state
        rows = {name: getattr(self, name)[i].copy() for name in self.MEMBER_ROWS}
        items = {name: getattr(self, name)[i] for name in self.MEMBER_ITEMS}
        trace = None if self.trace is None or i != 0 else (list(self.trace),
                                                             self._trace_pending)
        return (st.X[i].copy(), st.XI[i].copy(), self.env_layout, self.env_arena[i].copy(),
                rows, items, trace)

    def member_restore(self, i: int, snap: tuple[Any, ...]) -> None:
        """Write a :meth:`member_snapshot` back into member i."""
        X, XI, layout, E, rows, items, trace = snap
        st = self.sim.state
        st.X[i], st.XI[i] = X, XI
        if layout is self.env_layout:
            self.env_arena[i] = E
        else:  # the failed reset grew the env arena (a longer reference schedule)
            self.write_env_row(i, {name: layout.view(E[None, :], name)[0]
                                   for name in layout.names})
        for name, row in rows.items():
            getattr(self, name)[i] = row
        for name, item in items.items():
            getattr(self, name)[i] = item
        if trace is not None and self.trace is not None:
            self.trace[:] = trace[0]
            self._trace_pending = trace[1]

    def write_env_row(self, i: int, values: Mapping[str, np.ndarray]) -> None:
        """Env-arena row i from per-field ``values``; a schedule longer than the arena's
        capacity grows it, a shorter one is padded as resets pad (+inf switch times, the
        last level)."""
        need = int(np.shape(values["ref_t"])[0])
        assert self.env_layout is not None
        if need > self.env_layout.shapes["ref_t"][0]:
            self.grow_env_arena(need)
        lay = self.env_layout
        row = self.env_arena[i]
        for n in lay.names:
            dst, src = lay.view(row, n), np.asarray(values[n])
            if n in ("ref_t", "ref_v") and dst.shape != src.shape:
                dst[...] = np.inf if n == "ref_t" else src[-1]
                dst[:src.shape[0]] = src
            else:
                dst[...] = src

    def map_buckled(self, flight: FlightSpec, preheat_s: float) -> bool:
        """The flight lies in the region where the full-order surface is buckled after the
        pre-heat, by the bundle's buckling map (:func:`hsv_gym.rom.envelope.map_buckled`;
        False without a map for this pre-heat). The envs refuse such a flight given
        explicitly and redraw a sampled one, whatever the ROM (which may not buckle
        there) would do."""
        from hsv_gym.rom.envelope import map_buckled

        return bool(map_buckled(self.bundle, flight.mach, flight.alpha, flight.altitude,
                                preheat=preheat_s))

    def validated(self, i: int) -> bool:
        """Member i starts inside the ROM's validated region: its thermal state is inside
        the kriging training box and its reduced stiffness k* is positive definite."""
        b, st = self.bundle, self.sim.state
        inside = not bool(b.surrogate.gp.extrapolating(st.a[i:i + 1, :b.kriging_dims])[0])
        return inside and bool(np.linalg.eigvalsh(st.k[i])[0] > 0.0)

    def start_refusal(self, i: int) -> str | None:
        """Why member i's pre-heated start state is not a valid episode start, or None:
        the guards at the episode's own flight and pre-heat: the ROM's reduced stiffness
        k* is positive definite (not buckled), and the skin and heat-shield maxima are at
        or below their materials' limits (the thermal_limit termination would end the
        episode at its first step). Needs :func:`env_observe` of member i."""
        lam = float(np.linalg.eigvalsh(self.sim.state.k[i])[0])
        if not lam > 0.0:
            return ("the pre-heated surface is buckled in the ROM (lowest eigenvalue of the "
                    f"reduced stiffness k* = {lam:.3g} <= 0)")
        skin, shield = float(self.out[i, M.O_SKIN]), float(self.out[i, M.O_SHIELD])
        if not skin <= self.T_skin_max:
            return (f"the pre-heated skin starts at {skin:.0f} K, above its limit "
                    f"{self.T_skin_max:.0f} K (TIMETAL 834)")
        if not shield <= self.T_shield_max:
            return (f"the pre-heated heat shield starts at {shield:.0f} K, above its limit "
                    f"{self.T_shield_max:.0f} K (René 41)")
        return None

    def reset_member(self, i: int, scenario: EpisodeScenario) -> None:
        """Pre-heat (or take the cached pre-heated state), equilibrate, start member i;
        SimulationError when the start state fails :meth:`start_refusal` (the caller
        redraws a sampled flight or names an explicit one)."""
        flight, ref, pulse, preheat = scenario
        s = self.s
        fc = FlightCondition(flight.mach, flight.altitude, flight.alpha)
        key = self.cache.thermal_key(fc, preheat)
        st = self.sim.state
        # the start state depends on the pulse only through α_net at t = 0
        on0 = pulse.t_start <= 1e-12 < pulse.t_start + pulse.duration
        skey = self.cache.start_key(key, pulse.amplitude if on0 else 0.0)
        row = self.cache.start(skey) if s.thermal_reset_cache else None
        if row is not None:  # the exact start state a reset computed before
            st.X[i], st.XI[i], refusal = row
            st.pulse[i] = (pulse.t_start, pulse.duration, pulse.amplitude)
        else:
            cached = self.cache.thermal(key) if s.thermal_reset_cache else None
            idx = np.array([i])
            self.sim.reset([fc], preheat=preheat, pulse=[pulse], idx=idx,
                           thermal_state=None if cached is None else cached[None, :],
                           **self._fuselage_kw())
            # anchor the temperature maxima now, so a cache hit starts anchored (the
            # anchor is a function of the state: the maxima stay bitwise the same)
            env_observe(*self.kernel_args(), np.array([i], dtype=np.int64), self.out,
                        self.raw, self.obs)
            refusal = self.start_refusal(i)
            if s.thermal_reset_cache:
                if cached is None:
                    self.cache.put_thermal(key, st.a[i].copy())
                self.cache.put_start(skey, st.X[i], st.XI[i], refusal)
        if refusal is not None:
            raise SimulationError(refusal)
        st = self.sim.state
        self.flight[i], self.reference[i], self.pulse[i] = flight, ref, pulse
        self._set_reference_arrays(i, ref)
        self.prev_action[i] = 0.0
        self.delta_target[i] = 0.0
        self.z_eq[i] = st.q_n[i, 0]
        self.d0[i] = st.d_n[i]
        self.out[i] = 0.0
        if i == 0 and self.trace is not None:
            self.trace.clear()
            self._trace_pending = True

    # ------------------------------------------------------------------ observation
    def _set_reference_arrays(self, i: int, ref: ReferenceSchedule) -> None:
        """Write member i's schedule into the env arena: switch times (+inf padded) and
        levels (padded with the last), the layout the compiled step evaluates."""
        K = max(len(ref.times), 1)
        assert self.env_layout is not None
        if K > self.env_layout.shapes["ref_t"][0]:
            self.grow_env_arena(K)
        rt, rv = self.env_field("ref_t"), self.env_field("ref_v")
        rt[i] = np.inf
        rt[i, :len(ref.times)] = ref.times
        levels = (ref.initial, *ref.values)
        rv[i] = levels[-1]
        rv[i, :len(levels)] = levels

    def observe(self, idx: Sequence[int] | np.ndarray,
                rngs: Sequence[np.random.Generator]) -> None:
        """Info numbers and (noisy, clipped, float32) observations of the members idx at
        their current state, into :attr:`obs` (after a reset; a step writes them itself)."""
        idx = np.ascontiguousarray(np.asarray(idx, dtype=np.int64).reshape(-1))
        if idx.size == 0:
            return
        env_observe(*self.kernel_args(), idx, self.out, self.raw, self.obs)
        self._add_noise(idx, rngs)
        if self._trace_pending and 0 in idx:
            self._trace_pending = False
            self.record_trace()

    def _add_noise(self, idx: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        """Gaussian observation noise (``obs_noise_std``) from each member's generator, in
        member order, added to the scaled observation before clipping."""
        s = self.s
        if s.obs_noise_std <= 0 or idx.size == 0:
            return
        rows = self.raw[idx] + s.obs_noise_std * np.array(
            [rng.standard_normal(self.obs_dim) for rng in rngs]).reshape(idx.size, -1)
        rows = np.where(np.isfinite(rows), rows, 0.0)
        self.obs[idx] = np.clip(rows, self.low, self.high).astype(np.float32)

    def info_arrays(self) -> dict[str, Any]:
        """Physical values of every member (SI: N·m, N, rad, K, s, m), the reward terms of
        the last step and the termination reason (one copy of the output arena, then
        column views of it; types from :data:`hsv_gym.envs.mdp.INFO_FIELDS`)."""
        O = self.out.copy()
        info: dict[str, Any] = {}
        for j, f in enumerate(M.INFO_FIELDS, start=M.O_INFO):
            col = O[:, j]
            info[f.name] = (col != 0.0 if f.kind == "bool"
                            else col.astype(np.int64) if f.kind == "int" else col)
        for j, k in enumerate(M.REWARD_KEYS, start=M.O_TERM0):
            info[k] = O[:, j]
        info["termination_reason"] = [M.REASON_NAMES[int(c)] for c in O[:, M.O_REASON]]
        return info

    def info_row(self, i: int, row: list[float] | None = None) -> dict[str, Any]:
        """``info`` of member i as Python scalars (the single env's info dict); ``row``:
        ``self.out[i].tolist()`` if the caller has it already."""
        row = self.out[i].tolist() if row is None else row
        out: dict[str, Any] = dict(zip(_INFO_KEYS, [row[j] for j in _INFO_COLS]))
        for k, j in _INFO_BOOL:
            out[k] = row[j] != 0.0
        for k, j in _INFO_INT:
            out[k] = int(row[j])
        out["termination_reason"] = M.REASON_NAMES[int(row[M.O_REASON])]
        return out

    # ------------------------------------------------------------------ step
    def step(self, actions: np.ndarray, active: np.ndarray,
             rngs: Sequence[np.random.Generator] | None = None) -> StepResult:
        """Validate the actions (N,) and :meth:`advance`; returns views of the outputs."""
        a = np.ascontiguousarray(np.asarray(actions, dtype=float).reshape(self.n))
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a.tolist()}")
        act = (self.all_members if active is self.all_members
               else np.ascontiguousarray(active, dtype=bool))
        self.advance(a, act, rngs)
        O = self.out
        return StepResult(O[:, M.O_REWARD], O[:, M.O_TERM] != 0.0, O[:, M.O_TRUNC] != 0.0,
                          O[:, M.O_DIV] != 0.0)

    def advance(self, a: np.ndarray, active: np.ndarray,
                rngs: Sequence[np.random.Generator] | None = None) -> None:
        """Advance the ``active`` members by one control period in ONE compiled call
        (:func:`hsv_gym.envs.kernel.control_step`): actuator command, substeps, Δt_AT
        refreshes, reward terms, termination, info numbers and observations, written into
        the output arena; inactive members are not touched. ``a``: finite float64 (N,)
        actions (validated by the caller); ``rngs`` (one per member) draw the observation
        noise. The kernels raise no floating-point warnings: trouble shows as a member's
        ``diverged`` flag, never as NaN in the outputs."""
        kernel = control_step if self.parallel else control_step_serial
        kernel(*self.kernel_args(), a, active, self.s.control_period, self._zp, self.out,
               self.raw, self.obs)
        if self.s.obs_noise_std > 0 and rngs is not None:
            ok = np.flatnonzero(active & (self.out[:, M.O_DIV] == 0.0))
            self._add_noise(ok, [rngs[int(i)] for i in ok])
        if self.trace is not None and active[0]:
            self.record_trace()

    def record_trace(self) -> None:
        """Append member 0's (t, M_y, δ, δ_ref) to the render trace."""
        if self.trace is None:
            return
        o = self.out[0]
        self.trace.append((float(o[M.O_TIME]), float(o[M.O_MY]), float(o[M.O_DELTA]),
                           float(o[M.O_DREF])))
