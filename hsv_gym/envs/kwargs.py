"""The env kwargs, declared once: name, default, allowed values, meaning.

:data:`KWARGS` is the table (the reward weights come from the reward table of
:mod:`hsv_gym.envs.mdp`); it produces the validated :class:`PitchSettings`
(:func:`resolve_settings`), the error messages (each names the kwarg and its allowed
range), the defaults the native vector env fills in, and the Arguments table of the env
pages (:func:`arguments_table`). :class:`~hsv_gym.envs.pitch_base.PitchEnv` keeps an
explicit ``__init__`` signature for IDEs and pickling; ``tests/test_mdp.py`` checks that
the signature's names and defaults equal this table.

A kwarg whose row has ``variant=True`` (:data:`VARIANT_KWARGS`) defaults to the env
variant's value (:attr:`hsv_gym.envs.variants.EnvVariant.defaults`) when left at
``"default"``, or at ``None`` where the table's default is None; for ``reference`` and
``disturbance`` None is a value (no reference step, no pulse).

Recipe: a new kwarg is one :class:`Kwarg` row (with its check), its field in
:class:`PitchSettings`, the parameter in ``PitchEnv.__init__`` and its use; the test
above fails on a row without a parameter and vice versa.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from hsv_gym.config import HsvConfig, load_config
from hsv_gym.envs.mdp import REWARD_TERMS, REWARD_WEIGHT_MAX
from hsv_gym.envs.rewards import RewardWeights
from hsv_gym.envs.scenarios import FlightSpec, make_disturbance, make_reference, parse_flight

__all__ = ["Kwarg", "KWARGS", "KWARG_BY_NAME", "PitchSettings", "resolve_settings",
           "parse_preheat", "PREHEAT_MAX_S", "arguments_table", "kwarg_defaults",
           "VARIANT_KWARGS", "check_variant_defaults"]

#: largest pre-heat duration [s] (kwarg and reset option)
PREHEAT_MAX_S = 5000.0


@dataclass(frozen=True)
class Kwarg:
    """One env kwarg. ``kind``: ``"choice"`` (one of ``choices``), ``"number"`` (a finite
    float in [lo, hi], lo excluded unless ``closed``), ``"int"`` (in [lo, hi]), ``"bool"``,
    or ``"special"`` (checked by :func:`resolve_settings` itself, ``allowed`` says what)."""

    name: str
    default: Any
    kind: str
    #: the type as the docs show it
    type: str
    doc: str
    choices: tuple[Any, ...] = ()
    lo: float = -math.inf
    hi: float = math.inf
    closed: bool = False
    #: the variant's default applies when the value is None or "default"
    variant: bool = False
    #: the allowed values as the docs show them (special kwargs)
    allowed: str = ""
    #: what an integer counts, for its error message ("number of aeroelastic steps ")
    unit_text: str = ""

    def allowed_text(self) -> str:
        if self.kind == "choice":
            return ", ".join(f"`{c!r}`" if isinstance(c, str) else f"`{c}`"
                             for c in self.choices)
        if self.kind in ("number", "int"):
            lo = "" if self.lo == -math.inf else (
                f"{'>=' if self.closed or self.kind == 'int' else '>'} {self.lo:g}")
            hi = "" if self.hi == math.inf else f"<= {self.hi:g}"
            return " and ".join(p for p in (lo, hi) if p) or "finite"
        if self.kind == "bool":
            return "True, False"
        return self.allowed

    def check(self, value: Any) -> Any:
        """The validated value (ValueError naming the kwarg and the allowed range)."""
        if self.kind == "choice":
            return _choice(self.name, value, self.choices)
        if self.kind == "number":
            return _positive(self.name, value, allow_zero=self.closed, lower=self.lo,
                             upper=self.hi)
        if self.kind == "int":
            if isinstance(value, bool) or not isinstance(value, int | np.integer) \
                    or not self.lo <= value <= self.hi:
                raise ValueError(f"{self.name} = {value!r} must be an integer "
                                 f"{self.unit_text}in [{self.lo:g}, {self.hi:g}]")
            return int(value)
        if self.kind == "bool":
            if not isinstance(value, bool | np.bool_):
                raise ValueError(f"{self.name} = {value!r} must be True or False")
            return bool(value)
        return value


_N = "number"
#: every env kwarg except ``render_mode``, in the order of the env's signature
KWARGS: tuple[Kwarg, ...] = (
    Kwarg("config", "paper", "special", "str, path or HsvConfig",
          "config preset or YAML path", allowed="`'paper'`, `'test'`, a YAML path, an "
          "HsvConfig"),
    Kwarg("cs_model", "rom", "choice", "str", "dynamic (E3) or quasi-static control surface",
          choices=("rom", "static")),
    Kwarg("fuselage", None, "choice", "str", "fuselage model", choices=("spring", "rigid"),
          variant=True),
    Kwarg("fuselage_mass", None, "special", "float kg or str",
          "M_f (paper_ratio: m_CS / 0.235; balance: weight = start lift)", variant=True,
          allowed="`'balance'`, `'paper_ratio'`, kg > 0 and <= 1e8"),
    Kwarg("fuselage_frequency_hz", 10.0, "special", "float or None",
          "K_f = M_f (2πf)²; None → the config's K_f", allowed="None, Hz > 0 and <= 1000"),
    Kwarg("control_period", 10, "int", "int", "Δt_AE steps per action", lo=1, hi=1000,
          unit_text="number of aeroelastic steps "),
    Kwarg("episode_duration_s", 2.0, _N, "float", "episode length [s]", lo=0.0, hi=3600.0,
          allowed=""),
    Kwarg("flight_sampling", "fixed", "choice", "str",
          "flight condition per episode (`uniform_validated`: uniform in Table 3, redrawn "
          "until the pre-heated state is inside the ROM's validated region)",
          choices=("fixed", "uniform", "uniform_validated")),
    Kwarg("mach", None, "special", "float", "Mach number of the fixed flight", variant=True,
          allowed="inside the config's envelope (Table 3)"),
    Kwarg("altitude_km", None, "special", "float", "altitude of the fixed flight [km]",
          variant=True, allowed="inside the config's envelope (Table 3)"),
    Kwarg("alpha_deg", None, "special", "float", "angle of attack of the fixed flight [°]",
          variant=True, allowed="inside the config's envelope (Table 3)"),
    Kwarg("preheat_s", None, "special", "float or None",
          "pre-heat duration [s] (None: the config's)",
          allowed=f"None, >= 0 and <= {PREHEAT_MAX_S:g}, a multiple of time.preheat_dt"),
    Kwarg("reference", "default", "special", "str, dict or ReferenceSchedule",
          "δ_ref schedule", variant=True,
          allowed="`'zero'`, `'step'`, `'random_steps'`, … (hsv_gym.envs.scenarios)"),
    Kwarg("disturbance", "default", "special", "None, str, dict or AlphaPulse",
          "α_net pulse", variant=True,
          allowed="None, `'paper_short'`, … (hsv_gym.envs.scenarios)"),
    *(Kwarg(t.kwarg, t.default, _N, "float", f"weight of `{t.key}` (${t.math}$)",
            lo=0.0, hi=REWARD_WEIGHT_MAX, closed=True) for t in REWARD_TERMS),
    Kwarg("moment_ref_nm", 1.0e5, _N, "float", "moment scale M_ref of observation and reward "
          "[N·m]", lo=1.0, hi=1e12, closed=True),
    Kwarg("force_ref_n", 5.0e4, _N, "float", "force scale of the observation [N]", lo=1.0,
          hi=1e12, closed=True),
    Kwarg("obs_noise_std", 0.0, _N, "float", "observation noise (scaled units)", lo=0.0,
          hi=10.0, closed=True),
    Kwarg("delta_limit_deg", 4.0, "special", "float", "δ_max [°]",
          allowed="> 0 and <= the config's actuator limit"),
    Kwarg("moment_limit_nm", 1.0e6, _N, "float", "structural limit on |M_y| [N·m]", lo=0.0),
    Kwarg("tip_displacement_limit_m", 0.5, _N, "float", "structural limit on the elastic "
          "tip displacement [m]", lo=0.0),
    Kwarg("thermal_reset_cache", True, "bool", "bool",
          "cache pre-heated thermal states and equilibrated start states"),
    Kwarg("aero_panels", "hyperreduced", "choice", "str",
          "pressure loads from the ROM's ECSW panel sample (if it passed its 0.5 % M_y "
          "guard, else all panels with a warning) or every panel",
          choices=("hyperreduced", "all")),
    Kwarg("thermal_flux", "deim", "choice", "str",
          "pre-heat flux at the ROM's DEIM panels (if they passed the 1 % guard) or on "
          "every panel", choices=("deim", "full")),
)
KWARG_BY_NAME: Mapping[str, Kwarg] = {k.name: k for k in KWARGS}


def kwarg_defaults() -> dict[str, Any]:
    """name → default of every kwarg (before the variant's defaults)."""
    return {k.name: k.default for k in KWARGS}


@dataclass(frozen=True)
class PitchSettings:
    """Validated env settings (every field is an env kwarg; angles in rad, SI units)."""

    cfg: HsvConfig
    cs_model: Literal["rom", "static"]
    fuselage: Literal["spring", "rigid"]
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


def _choice(name: str, v: Any, allowed: Sequence[Any]) -> Any:
    if not isinstance(v, str) or v not in allowed:
        raise ValueError(f"{name} = {v!r}; allowed: {list(allowed)}")
    return v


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


def _is_default(k: Kwarg, v: Any) -> bool:
    """``v`` asks for the variant's default of ``k``: ``"default"``, or ``None`` where the
    table's default is None (for ``reference``/``disturbance`` None is a value: none)."""
    return (isinstance(v, str) and v == "default") or (v is None and k.default is None)


#: the kwargs a variant may set (rows with ``variant=True``)
VARIANT_KWARGS = frozenset(k.name for k in KWARGS if k.variant)
#: the variant defaults every row must give (the variant kwargs whose table default is a
#: sentinel with no value of its own; ``fuselage_mass`` falls back to "balance")
REQUIRED_VARIANT_KWARGS = frozenset(("fuselage", "mach", "altitude_km", "alpha_deg",
                                     "reference", "disturbance"))


def check_variant_defaults(where: str, defaults: Mapping[str, Any]) -> None:
    """ValueError unless ``defaults`` sets only :data:`VARIANT_KWARGS` and every one of
    :data:`REQUIRED_VARIANT_KWARGS` (``where`` names the variant in the message)."""
    extra = set(defaults) - VARIANT_KWARGS
    if extra:
        raise ValueError(f"{where}: defaults {sorted(extra)} are not variant kwargs; a "
                         f"variant may set {sorted(VARIANT_KWARGS)}")
    missing = REQUIRED_VARIANT_KWARGS - set(defaults)
    if missing:
        raise ValueError(f"{where}: defaults must set {sorted(missing)}")


def resolve_settings(defaults: Mapping[str, Any], **kwargs: Any) -> PitchSettings:
    """Validate the env kwargs into :class:`PitchSettings`. ``defaults``: the variant's
    (:attr:`~hsv_gym.envs.variants.EnvVariant.defaults`), used for the kwargs of rows
    with ``variant=True`` left at ``"default"`` (or at None where the table's default is
    None); kwargs not given take the table's defaults. Raises TypeError for an unknown
    kwarg, ValueError naming the kwarg and its allowed values for a bad value."""
    unknown = set(kwargs) - set(KWARG_BY_NAME)
    if unknown:
        raise TypeError(f"unknown env kwarg(s) {sorted(unknown)}; allowed: "
                        f"{sorted(KWARG_BY_NAME)}")
    check_variant_defaults("variant", defaults)
    v: dict[str, Any] = {k.name: kwargs.get(k.name, k.default) for k in KWARGS}
    for k in KWARGS:
        if k.variant and _is_default(k, v[k.name]) and k.name in defaults:
            v[k.name] = defaults[k.name]
    config = v["config"]
    if not isinstance(config, HsvConfig | str | os.PathLike):
        raise ValueError(f"config = {config!r} must be a preset name ('paper', 'test'), a "
                         "YAML path or an HsvConfig")
    cfg = (config if isinstance(config, HsvConfig)
           else load_config(config if isinstance(config, str) else Path(config)))
    checked = {k.name: k.check(v[k.name]) for k in KWARGS
               if k.kind != "special" and not (k.variant and v[k.name] is None)}
    fuselage_mass = v["fuselage_mass"]
    if fuselage_mass is None:
        fuselage_mass = "balance"
    if isinstance(fuselage_mass, str):
        _choice("fuselage_mass", fuselage_mass, ("balance", "paper_ratio"))
    else:
        fuselage_mass = _positive("fuselage_mass", fuselage_mass, upper=1e8)
    freq = v["fuselage_frequency_hz"]
    if freq is not None:
        freq = _positive("fuselage_frequency_hz", freq, upper=1e3)
    control_period = checked["control_period"]
    dt_c = control_period * cfg.time.dt_ae
    duration = checked["episode_duration_s"]
    if duration < dt_c - 1e-12:
        raise ValueError(f"episode_duration_s = {duration} must be >= one control "
                         f"period (control_period = {control_period} x dt_ae = "
                         f"{dt_c:g} s)")
    env = cfg.envelope
    default = FlightSpec(float(defaults["mach"]), 1e3 * float(defaults["altitude_km"]),
                         math.radians(float(defaults["alpha_deg"])))
    given = {k: kwargs[k] for k in ("mach", "altitude_km", "alpha_deg")
             if not _is_default(KWARG_BY_NAME[k], kwargs.get(k))}
    flight = parse_flight(given, default, env, where="flight (kwargs)")
    preheat = (cfg.time.preheat if v["preheat_s"] is None
               else parse_preheat("preheat_s", v["preheat_s"], cfg))
    delta_max = math.radians(_positive("delta_limit_deg", v["delta_limit_deg"],
                                       upper=math.degrees(cfg.actuator.delta_limit)))
    reference, disturbance = v["reference"], v["disturbance"]
    # validate the specs now (fail at construction, not at the first reset)
    rng = np.random.default_rng(0)
    make_reference(reference, rng, delta_max=delta_max, alpha=flight.alpha, envelope=env,
                   duration=duration, where="reference (kwarg)")
    make_disturbance(disturbance, rng, duration=duration, where="disturbance (kwarg)")
    weights = RewardWeights(**{t.kwarg: checked[t.kwarg] for t in REWARD_TERMS})
    return PitchSettings(
        cfg=cfg, cs_model=checked["cs_model"], fuselage=checked["fuselage"],
        fuselage_mass=fuselage_mass, fuselage_frequency_hz=freq,
        control_period=control_period, episode_duration_s=duration,
        flight_sampling=checked["flight_sampling"], flight=flight, preheat_s=preheat,
        reference=reference, disturbance=disturbance, weights=weights,
        moment_ref_nm=checked["moment_ref_nm"], force_ref_n=checked["force_ref_n"],
        obs_noise_std=checked["obs_noise_std"], delta_max=delta_max,
        moment_limit_nm=checked["moment_limit_nm"],
        tip_displacement_limit_m=checked["tip_displacement_limit_m"],
        thermal_reset_cache=checked["thermal_reset_cache"],
        aero_panels=checked["aero_panels"], thermal_flux=checked["thermal_flux"])


def arguments_table(defaults: Mapping[str, Any] | None = None) -> str:
    """The Arguments table of an env page (Markdown), with a variant's ``defaults``."""
    defaults = {} if defaults is None else defaults
    rows = ["| Parameter | Type | Default | Allowed | Description |",
            "|-----------|------|---------|---------|-------------|"]
    for k in KWARGS:
        d = defaults.get(k.name, k.default) if k.variant else k.default
        rows.append(f"| `{k.name}` | {k.type} | `{d!r}` | {k.allowed_text()} | {k.doc} |")
    rows.append("| `render_mode` | None or str | `None` | None, `'rgb_array'`, `'human'` | "
                "rendering |")
    return "\n".join(rows)
