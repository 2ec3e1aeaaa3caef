"""The single pitch env: :class:`PitchEnv`, a batch of one through
:class:`~hsv_gym.envs.core.PitchCore`.

Variants are rows of :data:`hsv_gym.envs.variants.VARIANTS` whose class sets
:attr:`PitchEnv.variant` — :class:`~hsv_gym.envs.coupled_pitch.CoupledPitchEnv`
(mass-spring fuselage, Sec. VI.B) and :class:`~hsv_gym.envs.surface_pitch.SurfacePitchEnv`
(rigid mount, Sec. VI.C) — never copies. The MDP (observation, reward, termination,
``info``) is the table of :mod:`hsv_gym.envs.mdp`, the kwargs the table of
:mod:`hsv_gym.envs.kwargs`; the env layer owns no physics.

What agents may use: the Gymnasium API, :meth:`get_state`/:meth:`set_state`,
:attr:`variant`/:attr:`family`, :attr:`settings`, :attr:`observation_structure`,
:attr:`bundle`, :attr:`simulation` (read only), :attr:`episode_reference`,
:attr:`episode_disturbance`, :meth:`prime_thermal_cache`, :meth:`rom_identity`,
:meth:`rom_fingerprint`, :meth:`settings_fingerprint` and :meth:`init_kwargs`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces, utils

from hsv_gym.config import HsvConfig
from hsv_gym.dynamics.simulation import AlphaPulse, Simulation
from hsv_gym.envs import mdp as M
from hsv_gym.envs.core import PitchCore, StepResult
from hsv_gym.envs.env_state import PitchState
from hsv_gym.envs.env_state import capture as capture_state
from hsv_gym.envs.env_state import restore as restore_state
from hsv_gym.envs.episodes import RESET_OPTION_KEYS, EpisodeScenario
from hsv_gym.envs.kwargs import PREHEAT_MAX_S, PitchSettings, parse_preheat, resolve_settings
from hsv_gym.envs.mdp import (
    D_REF,
    DDOT_REF,
    REWARD_KEYS,
    TERMINATION_REASONS,
    Z_REF,
    ZDOT_REF,
    observation_layout,
)
from hsv_gym.envs.scenarios import ReferenceSchedule
from hsv_gym.envs.spec import EpisodeLengthSpec
from hsv_gym.envs.tables import document_env
from hsv_gym.envs.variants import EnvVariant

__all__ = ["PitchSettings", "PitchCore", "PitchEnv", "resolve_settings", "observation_layout",
           "D_REF", "DDOT_REF", "Z_REF", "ZDOT_REF", "RESET_OPTION_KEYS", "TERMINATION_REASONS",
           "REWARD_KEYS", "action_values", "EpisodeScenario", "parse_preheat", "PREHEAT_MAX_S",
           "StepResult"]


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


# ---------------------------------------------------------------------------- single env
class PitchEnv(gym.Env[np.ndarray, np.ndarray], utils.EzPickle):
    """Base of the pitch envs (see :class:`~hsv_gym.envs.coupled_pitch.CoupledPitchEnv`
    and :class:`~hsv_gym.envs.surface_pitch.SurfacePitchEnv` for the manual).

    Subclasses set :attr:`variant` (their row of :data:`hsv_gym.envs.variants.VARIANTS`:
    id, family and the defaults of ``fuselage``, the flight condition, ``reference`` and
    ``disturbance``); the tables of their docstrings (markers ``@observation_table@``,
    ``@reward_table@``, ``@termination_table@``, ``@arguments_table@``) are generated from
    the MDP and kwargs tables when the class is created.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"],
                                          "render_fps": 100}
    #: this env's row of the variant table (id, family, kwarg defaults)
    variant: ClassVar[EnvVariant]

    #: the class docstring before its tables were filled in (kwargs variants reuse it)
    doc_template: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        template = cls.__dict__.get("__doc__")
        if template:
            cls.doc_template = template
            cls.__doc__ = document_env(template, cls.__dict__.get("variant"))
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
        self.settings = resolve_settings(type(self).variant.defaults, **kwargs)
        self._core = PitchCore(self.settings, n=1)
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata,
                         "render_fps": int(round(1.0 / self.settings.control_dt))}
        self.observation_space = spaces.Box(self._core.low, self._core.high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_structure: dict[str, slice] = dict(self._core.structure)
        self._renderer: Any = None
        self._elapsed = 0  # control steps of the current episode
        self._ended = False  # the last step terminated or truncated
        if render_mode is not None:
            self._core.trace = []

    # ------------------------------------------------------------------ API
    @property
    def family(self) -> str:
        """What this env's task is about (:data:`hsv_gym.envs.variants.FAMILIES`)."""
        return type(self).variant.family

    def init_kwargs(self) -> dict[str, Any]:
        """A copy of the kwargs this env was made with (every parameter of ``__init__``,
        defaults included): ``type(env)(**{**env.init_kwargs(), "preheat_s": 800.0})``
        makes a twin with one setting changed."""
        return dict(self._ezpickle_kwargs)

    def rom_identity(self) -> str:
        """SHA-256 (16 hex) of the operators the compiled step reads: equal identities mean
        the same dynamics bitwise (:meth:`hsv_gym.envs.core.PitchCore.rom_identity`)."""
        return self._core.rom_identity()

    def rom_fingerprint(self) -> dict[str, Any]:
        """The round-off-tolerant identity of the operators
        (:meth:`hsv_gym.envs.core.PitchCore.rom_fingerprint`)."""
        return self._core.rom_fingerprint()

    def settings_fingerprint(self) -> tuple[tuple[str, str], ...]:
        """The settings other than the config, as ``(name, repr)`` pairs."""
        return self._core.settings_fingerprint()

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
        core.action_buffer[0] = action_values(action, 1)[0]
        core.advance(core.action_buffer, core.all_members, [self.np_random])
        row = core.out[0].tolist()
        self._elapsed += 1
        term, trunc = row[M.O_TERM] != 0.0, row[M.O_TRUNC] != 0.0
        self._ended = term or trunc
        if self.render_mode == "human":
            self.render()
        return core.obs[0].copy(), row[M.O_REWARD], term, trunc, core.info_row(0, row)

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
