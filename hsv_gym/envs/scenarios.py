"""Episode scenarios: flight conditions, reference deflection schedules, α_net disturbances.

Everything here is pure (no simulator state): a scenario is drawn at ``reset`` from the
env's ``np_random`` generator (only where the spec asks for randomness) and then held
fixed for the episode. Specs accepted by the env kwargs and by ``reset(options=...)``:

* flight (:func:`parse_flight`): ``{"mach": 6.5, "altitude_km": 35.0, "alpha_deg": 0.1}``
  (any subset; the rest from the env defaults), validated against the ROM envelope
  (Table 3). ``flight_sampling="uniform"`` draws M and h uniformly inside Table 3 and α so
  that α_net = α + δ_ref stays inside Table 3 for the whole reference schedule.
* reference (:func:`make_reference`): ``"zero"``, ``"step"`` (Eq. 38: 3.9° at 0.01 s),
  ``"step_up_down"`` (Eq. 39: +3.9° at 0.01 s, back to 0 at 0.4 s), ``"random_steps"``
  (piecewise-constant levels inside the α_net envelope), a dict ``{"type": ..., params}``
  or a :class:`ReferenceSchedule`.
* disturbance (:func:`make_disturbance`): ``None``/``"none"``, ``"paper_short"``
  (Sec. VI.B: Δα_net = 8° for 0.03 s from 0.01 s), ``"paper_long"`` (same for 0.1 s),
  ``"random_pulse"``, a dict ``{"t_start_s", "duration_s", "amplitude_deg"}`` or an
  :class:`~hsv_gym.dynamics.simulation.AlphaPulse`.

Angles are radians internally; the ``*_deg`` keys of the specs are degrees.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hsv_gym.dynamics.simulation import AlphaPulse

__all__ = ["ReferenceSchedule", "FlightSpec", "REFERENCE_TYPES", "DISTURBANCE_TYPES",
           "make_reference", "make_disturbance", "parse_flight", "sample_flight",
           "PAPER_STEP_DEG", "PAPER_STEP_TIME_S"]

#: Eq. (38)/(39): the commanded step is 3.9° at τ = 0.01 s (back to 0 at 0.4 s in Eq. 39).
PAPER_STEP_DEG = 3.9
PAPER_STEP_TIME_S = 0.01
PAPER_STEP_DOWN_TIME_S = 0.4

REFERENCE_TYPES = ("zero", "step", "step_up_down", "random_steps")
DISTURBANCE_TYPES = ("none", "paper_short", "paper_long", "random_pulse")


@dataclass(frozen=True)
class ReferenceSchedule:
    """Piecewise-constant reference deflection δ_ref(t) [rad].

    ``values[j]`` holds for ``times[j] <= t < times[j+1]``; before ``times[0]`` the value
    is ``initial``. Times in s (strictly increasing), values in rad.
    """

    times: tuple[float, ...] = ()
    values: tuple[float, ...] = ()
    initial: float = 0.0

    def __post_init__(self) -> None:
        if len(self.times) != len(self.values):
            raise ValueError(f"reference: {len(self.times)} times but {len(self.values)} "
                             "values; one value per switching time is required")
        try:
            t = np.asarray(self.times, dtype=float).reshape(-1)
            v = np.asarray((*self.values, self.initial), dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f"reference: times = {self.times!r}, values = {self.values!r}, "
                             f"initial = {self.initial!r} must be real numbers") from None
        if t.size != len(self.times) or v.size != len(self.values) + 1:
            raise ValueError(f"reference: times = {self.times!r}, values = {self.values!r} "
                             "must be flat sequences of numbers")
        if t.size and (np.any(np.diff(t) <= 0) or np.any(t < 0) or not np.all(np.isfinite(t))):
            raise ValueError(f"reference.times = {self.times} must be finite, >= 0 and "
                             "strictly increasing")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"reference values = {self.values}, initial = {self.initial} "
                             "must be finite")

    def value(self, t: np.ndarray | float) -> np.ndarray:
        """δ_ref at time(s) t [rad] (right-continuous steps; 1e-12 s tolerance)."""
        t = np.asarray(t, dtype=float)
        if not self.times:
            return np.full(t.shape, self.initial)
        levels = np.concatenate([[self.initial], self.values])
        j = np.searchsorted(np.asarray(self.times), t + 1e-12, side="right")
        return levels[j]

    @property
    def peak(self) -> float:
        return max((self.initial, *self.values))

    @property
    def trough(self) -> float:
        return min((self.initial, *self.values))


@dataclass(frozen=True)
class FlightSpec:
    """Flight condition of an episode: Mach [-], altitude [m], α [rad]."""

    mach: float
    altitude: float
    alpha: float


# ---------------------------------------------------------------------------- flight
def _keys(keys: Any) -> list[str]:
    """Sorted reprs of mapping keys (for messages; keys of mixed types do not sort)."""
    return sorted(repr(k) if not isinstance(k, str) else k for k in keys)


def _check_range(name: str, value: Any, lo: float, hi: float, unit: str = "") -> float:
    try:
        if isinstance(value, bool | np.bool_):  # True is not a Mach number
            raise TypeError
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} must be a number in [{lo:g}, {hi:g}]{unit}") \
            from None
    if not (math.isfinite(v) and lo - 1e-9 <= v <= hi + 1e-9):
        raise ValueError(f"{name} = {v:g} is out of range: allowed [{lo:g}, {hi:g}]{unit}")
    return v


def parse_flight(spec: Mapping[str, Any] | FlightSpec | None, default: FlightSpec, envelope,
                 where: str = "flight") -> FlightSpec:
    """Validate a flight dict (keys mach, altitude_km, alpha_deg) against Table 3.

    α is checked against the α_net envelope (δ = 0 at the start of every episode).
    """
    if spec is None:
        return default
    if isinstance(spec, FlightSpec):
        spec = {"mach": spec.mach, "altitude_km": spec.altitude / 1e3,
                "alpha_deg": math.degrees(spec.alpha)}
    if not isinstance(spec, Mapping):
        raise ValueError(f"{where} must be a dict with keys 'mach', 'altitude_km', "
                         f"'alpha_deg', got {type(spec).__name__}")
    allowed = {"mach", "altitude_km", "alpha_deg"}
    extra = set(spec) - allowed
    if extra:
        raise ValueError(f"{where}: unknown key(s) {_keys(extra)}; allowed: {sorted(allowed)}")
    m_lo, m_hi = envelope.mach
    h_lo, h_hi = envelope.altitude
    a_lo, a_hi = (math.degrees(v) for v in envelope.alpha_net)
    mach = _check_range(f"{where}.mach", spec.get("mach", default.mach), m_lo, m_hi)
    alt = 1e3 * _check_range(f"{where}.altitude_km",
                             spec.get("altitude_km", default.altitude / 1e3),
                             h_lo / 1e3, h_hi / 1e3, " km")
    alpha = math.radians(_check_range(f"{where}.alpha_deg",
                                      spec.get("alpha_deg", math.degrees(default.alpha)),
                                      a_lo, a_hi, " deg (Table 3 alpha_net envelope)"))
    return FlightSpec(mach, alt, alpha)


def sample_flight(rng: np.random.Generator, envelope, ref_peak: float,
                  ref_trough: float = 0.0) -> FlightSpec:
    """Uniform M, h inside Table 3; α uniform such that α + δ_ref(t) stays inside the α_net
    envelope for every level of the reference schedule (peak/trough in rad)."""
    m_lo, m_hi = envelope.mach
    h_lo, h_hi = envelope.altitude
    a_lo, a_hi = envelope.alpha_net
    lo, hi = a_lo - min(ref_trough, 0.0), a_hi - max(ref_peak, 0.0)
    if hi < lo:
        lo = hi = 0.5 * (a_lo + a_hi) - 0.5 * (ref_peak + ref_trough)
    mach = float(rng.uniform(m_lo, m_hi))
    alt = float(rng.uniform(h_lo, h_hi))
    alpha = float(rng.uniform(lo, hi)) if hi > lo else float(lo)
    return FlightSpec(mach, alt, alpha)


# ---------------------------------------------------------------------------- reference
def _params(spec: Mapping[str, Any], allowed: dict[str, float], where: str) -> dict[str, float]:
    extra = set(spec) - set(allowed) - {"type"}
    if extra:
        raise ValueError(f"{where}: unknown parameter(s) {_keys(extra)} for type "
                         f"{spec.get('type')!r}; allowed: {sorted(allowed)}")
    out = {}
    for k, v in allowed.items():
        try:
            if isinstance(spec.get(k, v), bool | np.bool_):
                raise TypeError
            out[k] = float(spec.get(k, v))
        except (TypeError, ValueError):
            raise ValueError(f"{where}.{k} = {spec.get(k)!r} must be a number") from None
        if not math.isfinite(out[k]):
            raise ValueError(f"{where}.{k} = {out[k]} must be finite")
    return out


def make_reference(spec: str | Mapping[str, Any] | ReferenceSchedule | None,
                   rng: np.random.Generator, *, delta_max: float, alpha: float | None,
                   envelope, duration: float, where: str = "reference") -> ReferenceSchedule:
    """Build the reference schedule of an episode.

    ``random_steps`` levels are uniform in [max(−δ_max, α_net,lo − α), min(δ_max,
    α_net,hi − α)] (so α_net stays inside Table 3) with hold times uniform in
    [hold_min_s, hold_max_s]; with ``alpha=None`` (not known yet) the range is [0, δ_max].
    All levels must satisfy |δ_ref| <= δ_max.
    """
    if spec is None:
        spec = "zero"
    if isinstance(spec, ReferenceSchedule):
        sched = spec
    else:
        if isinstance(spec, str):
            spec = {"type": spec}
        if not isinstance(spec, Mapping) or "type" not in spec:
            raise ValueError(f"{where} must be one of {list(REFERENCE_TYPES)}, a dict with a "
                             "'type' key, or a ReferenceSchedule")
        kind = spec["type"]
        if not isinstance(kind, str):
            raise ValueError(f"{where}.type = {kind!r}; allowed: {list(REFERENCE_TYPES)}")
        if kind == "zero":
            _params(spec, {}, where)
            sched = ReferenceSchedule()
        elif kind == "step":
            p = _params(spec, {"amplitude_deg": PAPER_STEP_DEG,
                               "t_step_s": PAPER_STEP_TIME_S}, where)
            _check_range(f"{where}.t_step_s", p["t_step_s"], 0.0, 1e6, " s")
            sched = ReferenceSchedule((p["t_step_s"],), (math.radians(p["amplitude_deg"]),))
        elif kind == "step_up_down":
            p = _params(spec, {"amplitude_deg": PAPER_STEP_DEG, "t_up_s": PAPER_STEP_TIME_S,
                               "t_down_s": PAPER_STEP_DOWN_TIME_S}, where)
            _check_range(f"{where}.t_up_s", p["t_up_s"], 0.0, 1e6, " s")
            _check_range(f"{where}.t_down_s", p["t_down_s"], p["t_up_s"] + 1e-6, 1e6, " s")
            sched = ReferenceSchedule((p["t_up_s"], p["t_down_s"]),
                                      (math.radians(p["amplitude_deg"]), 0.0))
        elif kind == "random_steps":
            p = _params(spec, {"hold_min_s": 0.2, "hold_max_s": 0.6}, where)
            _check_range(f"{where}.hold_min_s", p["hold_min_s"], 1e-3, 1e6, " s")
            _check_range(f"{where}.hold_max_s", p["hold_max_s"], p["hold_min_s"], 1e6, " s")
            a_lo, a_hi = envelope.alpha_net
            if alpha is None:
                lo, hi = 0.0, delta_max
            else:
                lo, hi = max(-delta_max, a_lo - alpha), min(delta_max, a_hi - alpha)
            times, values, t = [], [], 0.0
            while True:
                t += float(rng.uniform(p["hold_min_s"], p["hold_max_s"]))
                if t >= duration:
                    break
                times.append(t)
                values.append(float(rng.uniform(lo, hi)))
            sched = ReferenceSchedule(tuple(times), tuple(values))
        else:
            raise ValueError(f"{where}.type = {kind!r}; allowed: {list(REFERENCE_TYPES)}")
    if max(abs(sched.peak), abs(sched.trough)) > delta_max + 1e-12:
        raise ValueError(f"{where}: |delta_ref| reaches "
                         f"{math.degrees(max(abs(sched.peak), abs(sched.trough))):.4g} deg; "
                         f"allowed [-{math.degrees(delta_max):g}, {math.degrees(delta_max):g}] "
                         "deg (delta_limit_deg)")
    return sched


# ---------------------------------------------------------------------------- disturbance
def make_disturbance(spec: str | Mapping[str, Any] | AlphaPulse | None,
                     rng: np.random.Generator, *, duration: float,
                     where: str = "disturbance") -> AlphaPulse:
    """α_net pulse of an episode (Sec. VI.B): +amplitude for t_start <= t < t_start + Δt.

    ``random_pulse``: t_start uniform in [0.01 s, duration/2], Δt uniform in
    [0.01, 0.1] s, amplitude uniform in [2°, 8°].
    """
    name = spec if isinstance(spec, str) else None  # (an array spec must not compare)
    if spec is None or name == "none":
        return AlphaPulse()
    if isinstance(spec, AlphaPulse):
        pl = spec
    elif name == "paper_short":
        pl = AlphaPulse(0.01, 0.03, math.radians(8.0))
    elif name == "paper_long":
        pl = AlphaPulse(0.01, 0.1, math.radians(8.0))
    elif name == "random_pulse":
        pl = AlphaPulse(float(rng.uniform(0.01, max(0.01, 0.5 * duration))),
                        float(rng.uniform(0.01, 0.1)),
                        math.radians(float(rng.uniform(2.0, 8.0))))
    elif isinstance(spec, Mapping):
        allowed = {"t_start_s", "duration_s", "amplitude_deg"}
        extra = set(spec) - allowed
        if extra:
            raise ValueError(f"{where}: unknown key(s) {_keys(extra)}; allowed: "
                             f"{sorted(allowed)}")
        t0 = _check_range(f"{where}.t_start_s", spec.get("t_start_s", 0.01), 0.0, 1e6, " s")
        dt = _check_range(f"{where}.duration_s", spec.get("duration_s", 0.03), 0.0, 1e6, " s")
        amp = _check_range(f"{where}.amplitude_deg", spec.get("amplitude_deg", 8.0),
                           -10.0, 10.0, " deg")
        pl = AlphaPulse(t0, dt, math.radians(amp))
    else:
        raise ValueError(f"{where} = {spec!r}; allowed: None, {list(DISTURBANCE_TYPES)}, a "
                         "dict {t_start_s, duration_s, amplitude_deg} or an AlphaPulse")
    try:
        vals = [float(pl.t_start), float(pl.duration), float(pl.amplitude)]
    except (TypeError, ValueError):
        raise ValueError(f"{where} = {pl!r}: t_start, duration, amplitude must be "
                         "numbers") from None
    t0, dt, amp = vals
    if not (all(math.isfinite(v) for v in vals) and abs(amp) <= math.radians(10.0) + 1e-12
            and dt >= 0 and t0 >= 0):
        raise ValueError(f"{where} = {pl!r}: amplitude {math.degrees(amp):.4g} deg must lie "
                         "in [-10, 10] deg and t_start, duration must be finite and >= 0")
    if (t0, dt, amp) != (pl.t_start, pl.duration, pl.amplitude):
        pl = AlphaPulse(t0, dt, amp)  # plain floats into the simulator
    return pl
