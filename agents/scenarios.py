"""Versioned scenario sets for training and evaluation of pitch controllers.

A *scenario* is everything that makes one episode what it is: the flight condition
(Mach, altitude, vehicle α), the reference deflection schedule, the α_net disturbance and
the pre-heat duration (heating). The env exposes the first three as
``reset(options={"flight", "reference", "disturbance"})`` and the pre-heat as the
``preheat_s`` env kwarg, so :class:`Scenario` carries both and the evaluation harness
builds one env per distinct pre-heat.

Sets are *versioned*: a released set (``HELDOUT_V1``, ``EVAL_V1``) is never edited; a
change is a new name (``..._V2``), so numbers in old reports stay comparable.

Training vs held-out split (per env family)
-------------------------------------------
Training (:class:`TrainingDistribution`, ``train_v1``) draws, per episode,

* Mach on the grid 5.5, 5.75, …, 7.5 and altitude on 28, 29, …, 42 km (a grid, so the
  env's pre-heated thermal states are cached and resets stay cheap), the env's default α
  (SurfacePitch: 0.1°; CoupledPitch: α ∈ {1, 1.5, 2}°),
* the default 400 s pre-heat (the env kwarg is fixed during training),
* references: up-steps of random amplitude/time and ``random_steps`` (SurfacePitch);
  random α_net pulses plus small steps (CoupledPitch).

``train_v2`` is ``train_v1`` with the pre-heat drawn per episode as well (the
``preheat_s`` reset option), from 200, 400, …, 1000 s: a training distribution that covers
the heating envelope, not one thermal history. It never draws the held-out pre-heats
(100 s and 1200 s); at M 6.5 / 35 km their thermal observations lie inside (1200 s) or
at the edge of (100 s: first thermal input 0.350 vs the grid's lowest 0.357) the range
its starts span. ``train_v2`` was added after ``heldout_v1`` showed that learned
controllers trained on one pre-heat extrapolate badly to others (see
``agents/results/benchmark-history.md``), so on its heating rows ``heldout_v1`` tests
interpolation, and a result on ``train_v2`` is not an unseen test of that choice.

``HELDOUT_V1`` uses only conditions outside that: Mach 5.0 and 8.0, altitudes 25-30 and
45 km (M 8 at 30 km rather than 25 km: at M ≥ 7.5 below ~28 km the heated surface diverges
aeroelastically within the episode even under the open-loop command, and with a 1200 s
pre-heat already at 30 km), pre-heats of 100 s and 1200 s (a colder and a hotter,
lower-frequency structure) at M 6.5 / 35 km, and reference schedules of kinds never drawn
in training (Eq. 39 up-down, a staircase, a late small step); plus the paper's own
Sec. VI.C case as a pinned row.

``HELDOUT_V2`` is a second, fresh held-out set, fixed before any controller was evaluated
on it: other corners (Mach 5.25 and 7.75 at 27/33 and 44 km), other reference kinds (a
down-staircase, a pulse train, an early small and a late large step; CoupledPitch: the
long pulse at α 1.75° and a step with a late small pulse at α 1.25°), and pre-heats of
100, 700 and 1500 s at M 6 / 38 km (colder than, between and hotter than ``train_v2``'s
grid). It tests the choices made after looking at ``heldout_v1`` (``train_v2``, the
schedule clamp) on episodes that did not inform them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from hsv_gym.envs.variants import FAMILIES, VARIANTS, variant

__all__ = ["Scenario", "TrainingDistribution", "TRAINING_DISTRIBUTIONS", "SCENARIO_SETS",
           "get_scenario_set", "env_family", "scenario_options", "ENV_DEFAULT_ALPHA_DEG"]

#: versions of :class:`TrainingDistribution`
TRAINING_DISTRIBUTIONS = ("train_v1", "train_v2")

#: default vehicle α of each env family [deg]: the ``alpha_deg`` default of the family's
#: first row in the variant table (:data:`hsv_gym.envs.variants.VARIANTS`)
ENV_DEFAULT_ALPHA_DEG: Mapping[str, float] = MappingProxyType(
    {fam: float(next(v for v in VARIANTS if v.family == fam).defaults["alpha_deg"])
     for fam in FAMILIES})


def env_family(env_id: str) -> str:
    """The family (``"surface"``, ``"coupled"``) of a registered env id: its row of the
    variant table (:func:`hsv_gym.envs.variant`); KeyError naming the registered ids for
    any other id."""
    return variant(env_id).family


@dataclass(frozen=True)
class Scenario:
    """One evaluation episode.

    ``flight``: ``{"mach", "altitude_km", "alpha_deg"}``; ``reference``: an env reference
    spec (``"step"``, ``{"type": "step", "amplitude_deg": 2.0}``, …) or
    ``{"type": "schedule", "times_s": [...], "values_deg": [...]}`` (a piecewise-constant
    :class:`~hsv_gym.envs.scenarios.ReferenceSchedule`); ``disturbance``: an env
    disturbance spec or None; ``preheat_s``: env kwarg (None = the config's pre-heat);
    ``seed``: the reset seed (only matters for random specs).
    """

    name: str
    flight: Mapping[str, float]
    reference: Any = "step"
    disturbance: Any = None
    preheat_s: float | None = None
    seed: int = 0
    tags: tuple[str, ...] = field(default=())

    def options(self) -> dict[str, Any]:
        """The ``reset(options=...)`` dict of this scenario."""
        return scenario_options(self.flight, self.reference, self.disturbance)

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "flight": dict(self.flight), "reference": self.reference,
                "disturbance": self.disturbance, "preheat_s": self.preheat_s,
                "seed": self.seed, "tags": list(self.tags)}


def scenario_options(flight: Mapping[str, float] | None, reference: Any,
                     disturbance: Any) -> dict[str, Any]:
    """Env reset options; converts our ``{"type": "schedule"}`` reference spec."""
    from hsv_gym.envs.scenarios import ReferenceSchedule

    ref = reference
    if isinstance(ref, Mapping) and ref.get("type") == "schedule":
        ref = ReferenceSchedule(tuple(float(t) for t in ref["times_s"]),
                                tuple(math.radians(float(v)) for v in ref["values_deg"]))
    out: dict[str, Any] = {"reference": ref, "disturbance": disturbance}
    if flight is not None:
        out["flight"] = dict(flight)
    return out


def reference_peak_deg(reference: Any) -> float:
    """Largest |δ_ref| of a (deterministic) reference spec [deg]; 3.9° for random ones."""
    from hsv_gym.envs.scenarios import PAPER_STEP_DEG

    if reference in (None, "zero"):
        return 0.0
    if isinstance(reference, str):
        return PAPER_STEP_DEG
    if reference.get("type") == "schedule":
        return max(abs(float(v)) for v in reference["values_deg"])
    if reference.get("type") == "zero":
        return 0.0
    return abs(float(reference.get("amplitude_deg", PAPER_STEP_DEG)))


# ---------------------------------------------------------------------------- training
class TrainingDistribution:
    """Per-episode scenario sampler of training (``train_v1`` or ``train_v2``, see the
    module doc).

    ``sample(rng)`` returns the env ``reset`` options of one episode. ``train_v1`` does
    not vary the pre-heat (the env kwarg's, so held-out heating is out of distribution);
    ``train_v2`` adds ``options["preheat_s"]`` drawn from :attr:`PREHEAT_GRID_S`, scaled
    by ``preheat_s / 400`` when ``preheat_s`` is given (a short-pre-heat test config: the
    rule of :func:`get_scenario_set`).
    """

    MACH_GRID = tuple(np.round(np.arange(5.5, 7.5 + 1e-9, 0.25), 4))
    ALT_GRID_KM = tuple(float(h) for h in range(28, 43))
    #: ``train_v2``'s pre-heat durations [s] (drawn uniformly, after the v1 draws)
    PREHEAT_GRID_S = (200.0, 400.0, 600.0, 800.0, 1000.0)

    def __init__(self, env_id: str, version: str = "train_v1",
                 preheat_s: float | None = None) -> None:
        self.family = env_family(env_id)
        if version not in TRAINING_DISTRIBUTIONS:
            raise ValueError(f"training distribution {version!r} is unknown; allowed: "
                             f"{list(TRAINING_DISTRIBUTIONS)}")
        self.version = version
        if preheat_s is not None and not (math.isfinite(float(preheat_s))
                                          and float(preheat_s) > 0.0):
            raise ValueError(f"preheat_s = {preheat_s!r} must be a finite number > 0")
        scale = 1.0 if preheat_s is None else float(preheat_s) / 400.0
        self._preheats: tuple[float, ...] | None = (
            tuple(p * scale for p in self.PREHEAT_GRID_S) if version == "train_v2" else None)

    def preheats(self) -> tuple[float | None, ...]:
        """The pre-heats [s] episodes are drawn at; ``(None,)``: the env kwarg's only."""
        return (None,) if self._preheats is None else self._preheats

    def starts(self) -> list[tuple[dict[str, float], float | None]]:
        """Every (flight, pre-heat) an episode can start from (for priming the caches)."""
        return [(f, p) for p in self.preheats() for f in self.flights()]

    def flights(self) -> list[dict[str, float]]:
        """Every flight condition :meth:`sample` can draw (the training grid)."""
        alphas = (0.1,) if self.family == "surface" else (1.0, 1.5, 2.0)
        return [{"mach": float(m), "altitude_km": float(h), "alpha_deg": float(a)}
                for m in self.MACH_GRID for h in self.ALT_GRID_KM for a in alphas]

    def sample(self, rng: np.random.Generator) -> dict[str, Any]:
        mach = float(rng.choice(self.MACH_GRID))
        alt = float(rng.choice(self.ALT_GRID_KM))
        if self.family == "surface":
            flight = {"mach": mach, "altitude_km": alt, "alpha_deg": 0.1}
            ref: dict[str, Any] | str
            u = rng.uniform()
            if u < 0.6:
                ref = {"type": "step", "amplitude_deg": float(np.round(rng.uniform(1.0, 3.9), 2)),
                       "t_step_s": float(np.round(rng.uniform(0.01, 0.3), 2))}
            else:
                ref = {"type": "random_steps", "hold_min_s": 0.2, "hold_max_s": 0.8}
            dist = None
        else:
            alpha = float(rng.choice([1.0, 1.5, 2.0]))
            flight = {"mach": mach, "altitude_km": alt, "alpha_deg": alpha}
            if rng.uniform() < 0.5:
                ref = "zero"
            else:
                amp = float(np.round(rng.uniform(0.5, 4.0 - alpha), 2))
                ref = {"type": "step", "amplitude_deg": amp,
                       "t_step_s": float(np.round(rng.uniform(0.01, 0.3), 2))}
            dist = "random_pulse"
        out = scenario_options(flight, ref, dist)
        if self._preheats is not None:
            out["preheat_s"] = float(self._preheats[int(rng.integers(len(self._preheats)))])
        return out


# ---------------------------------------------------------------------------- sets
_STAIRCASE = {"type": "schedule", "times_s": [0.05, 0.55, 1.05], "values_deg": [1.3, 2.6, 3.9]}
_UP_DOWN = {"type": "step_up_down"}  # Eq. (39): +3.9° at 0.01 s, back to 0 at 0.4 s
_LATE_SMALL = {"type": "step", "amplitude_deg": 2.0, "t_step_s": 0.5}
_PAPER_STEP = {"type": "step"}  # Eq. (38): 3.9° at 0.01 s


def _surface_heldout_v1() -> list[Scenario]:
    a = ENV_DEFAULT_ALPHA_DEG["surface"]
    out = [Scenario("paper_sec6c", {"mach": 6.5, "altitude_km": 35.0, "alpha_deg": a},
                    _PAPER_STEP, tags=("paper", "in_envelope"))]
    corners = [(5.0, 25.0), (5.0, 45.0), (8.0, 30.0), (8.0, 45.0)]
    refs = [("step", _PAPER_STEP), ("updown", _UP_DOWN), ("stair", _STAIRCASE),
            ("late", _LATE_SMALL)]
    for j, (m, h) in enumerate(corners):
        for k, (rname, ref) in enumerate(refs):
            if (j + k) % 2:  # a Latin-square half: every corner sees two reference kinds
                continue
            out.append(Scenario(f"M{m:g}_h{h:g}_{rname}",
                                {"mach": m, "altitude_km": h, "alpha_deg": a}, ref,
                                tags=("heldout_flight", "heldout_reference"
                                      if rname != "step" else "train_reference")))
    for pre in (100.0, 1200.0):
        for rname, ref in (("step", _PAPER_STEP), ("updown", _UP_DOWN)):
            out.append(Scenario(f"preheat{pre:g}_{rname}",
                                {"mach": 6.5, "altitude_km": 35.0, "alpha_deg": a}, ref,
                                preheat_s=pre, tags=("heldout_heating",)))
    return out


def _coupled_heldout_v1() -> list[Scenario]:
    out = [Scenario("paper_sec6b_short", {"mach": 6.5, "altitude_km": 35.0, "alpha_deg": 2.0},
                    "zero", "paper_short", tags=("paper",)),
           Scenario("paper_sec6b_long", {"mach": 6.5, "altitude_km": 35.0, "alpha_deg": 2.0},
                    "zero", "paper_long", tags=("paper", "heldout_disturbance"))]
    for m, h in [(5.0, 25.0), (5.0, 45.0), (8.0, 30.0), (8.0, 45.0)]:
        out.append(Scenario(f"M{m:g}_h{h:g}_long", {"mach": m, "altitude_km": h,
                                                     "alpha_deg": 2.0},
                            "zero", "paper_long", tags=("heldout_flight",)))
        out.append(Scenario(f"M{m:g}_h{h:g}_step", {"mach": m, "altitude_km": h,
                                                     "alpha_deg": 1.0},
                            {"type": "step", "amplitude_deg": 2.5}, None,
                            tags=("heldout_flight",)))
    for pre in (100.0, 1200.0):
        out.append(Scenario(f"preheat{pre:g}_short", {"mach": 6.5, "altitude_km": 35.0,
                                                       "alpha_deg": 2.0},
                            "zero", "paper_short", preheat_s=pre, tags=("heldout_heating",)))
    return out


_DOWN_STAIR = {"type": "schedule", "times_s": [0.05, 0.55, 1.05, 1.55],
               "values_deg": [3.9, 2.6, 1.3, 0.0]}
_PULSE_TRAIN = {"type": "schedule", "times_s": [0.05, 0.35, 0.65, 0.95, 1.25],
                "values_deg": [2.0, 0.0, 2.0, 0.0, 2.0]}
_EARLY_SMALL = {"type": "step", "amplitude_deg": 1.5, "t_step_s": 0.02}
_LATE_LARGE = {"type": "step", "amplitude_deg": 3.5, "t_step_s": 0.8}
_V2_CORNERS = ((5.25, 27.0), (5.25, 44.0), (7.75, 33.0), (7.75, 44.0))
_V2_HEAT_FLIGHT = (6.0, 38.0)


def _surface_heldout_v2() -> list[Scenario]:
    a = ENV_DEFAULT_ALPHA_DEG["surface"]
    out = [Scenario("paper_sec6c", {"mach": 6.5, "altitude_km": 35.0, "alpha_deg": a},
                    _PAPER_STEP, tags=("paper", "in_envelope"))]
    refs = [("downstair", _DOWN_STAIR), ("pulses", _PULSE_TRAIN), ("early", _EARLY_SMALL),
            ("late", _LATE_LARGE)]
    for j, (m, h) in enumerate(_V2_CORNERS):
        for k, (rname, ref) in enumerate(refs):
            if (j + k) % 2:  # a Latin-square half, as in heldout_v1
                continue
            out.append(Scenario(f"M{m:g}_h{h:g}_{rname}",
                                {"mach": m, "altitude_km": h, "alpha_deg": a}, ref,
                                tags=("heldout_flight", "heldout_reference")))
    m, h = _V2_HEAT_FLIGHT
    for pre, rname, ref in ((100.0, "step", _PAPER_STEP), (700.0, "pulses", _PULSE_TRAIN),
                            (1500.0, "step", _PAPER_STEP), (1500.0, "downstair", _DOWN_STAIR)):
        out.append(Scenario(f"preheat{pre:g}_{rname}", {"mach": m, "altitude_km": h,
                                                        "alpha_deg": a}, ref,
                            preheat_s=pre, tags=("heldout_heating",)))
    return out


def _coupled_heldout_v2() -> list[Scenario]:
    late_pulse = {"t_start_s": 0.5, "duration_s": 0.05, "amplitude_deg": 4.0}
    out = []
    for m, h in _V2_CORNERS:
        out.append(Scenario(f"M{m:g}_h{h:g}_long", {"mach": m, "altitude_km": h,
                                                     "alpha_deg": 1.75},
                            "zero", "paper_long", tags=("heldout_flight",)))
        out.append(Scenario(f"M{m:g}_h{h:g}_steppulse", {"mach": m, "altitude_km": h,
                                                          "alpha_deg": 1.25},
                            {"type": "step", "amplitude_deg": 2.0, "t_step_s": 0.2},
                            late_pulse, tags=("heldout_flight", "heldout_disturbance")))
    m, h = _V2_HEAT_FLIGHT
    for pre, dname in ((100.0, "paper_short"), (700.0, "paper_short"),
                       (1500.0, "paper_short"), (1500.0, "paper_long")):
        out.append(Scenario(f"preheat{pre:g}_{dname.split('_')[1]}",
                            {"mach": m, "altitude_km": h, "alpha_deg": 1.75}, "zero", dname,
                            preheat_s=pre, tags=("heldout_heating",)))
    return out


def _surface_eval_v1() -> list[Scenario]:
    """In-distribution set for the periodic EvalCallback during training (fixed)."""
    a = ENV_DEFAULT_ALPHA_DEG["surface"]
    return [Scenario("paper_sec6c", {"mach": 6.5, "altitude_km": 35.0, "alpha_deg": a},
                     _PAPER_STEP),
            Scenario("M6_h30_step2", {"mach": 6.0, "altitude_km": 30.0, "alpha_deg": a},
                     {"type": "step", "amplitude_deg": 2.0, "t_step_s": 0.1}),
            Scenario("M7_h40_step3", {"mach": 7.0, "altitude_km": 40.0, "alpha_deg": a},
                     {"type": "step", "amplitude_deg": 3.0, "t_step_s": 0.05}),
            Scenario("M7.5_h28_rand", {"mach": 7.5, "altitude_km": 28.0, "alpha_deg": a},
                     {"type": "random_steps", "hold_min_s": 0.2, "hold_max_s": 0.8}, seed=7)]


def _coupled_eval_v1() -> list[Scenario]:
    return [Scenario("paper_sec6b_short", {"mach": 6.5, "altitude_km": 35.0, "alpha_deg": 2.0},
                     "zero", "paper_short"),
            Scenario("M6_h30_pulse", {"mach": 6.0, "altitude_km": 30.0, "alpha_deg": 1.5},
                     "zero", "random_pulse", seed=3),
            Scenario("M7_h40_step", {"mach": 7.0, "altitude_km": 40.0, "alpha_deg": 1.0},
                     {"type": "step", "amplitude_deg": 2.0, "t_step_s": 0.05}, "random_pulse",
                     seed=5)]


#: name → {family → builder}
SCENARIO_SETS = {
    "heldout_v1": {"surface": _surface_heldout_v1, "coupled": _coupled_heldout_v1},
    "heldout_v2": {"surface": _surface_heldout_v2, "coupled": _coupled_heldout_v2},
    "eval_v1": {"surface": _surface_eval_v1, "coupled": _coupled_eval_v1},
}


def get_scenario_set(name: str, env_id: str, *, limit: int | None = None,
                     preheat_s: float | None = None) -> list[Scenario]:
    """The scenarios of set ``name`` for ``env_id``.

    ``limit`` keeps the first ``limit`` scenarios (CI-sized runs); ``preheat_s``, when
    given, replaces every scenario's pre-heat (tests on the coarse config use a short
    pre-heat; such a run is *not* the released set and reports say so).
    """
    key = name.lower()
    if key not in SCENARIO_SETS:
        raise ValueError(f"scenario set {name!r} is unknown; available: {sorted(SCENARIO_SETS)}")
    out = SCENARIO_SETS[key][env_family(env_id)]()
    if limit is not None:
        if limit < 1:
            raise ValueError(f"limit = {limit} must be >= 1")
        out = out[:limit]
    if preheat_s is not None:
        # default pre-heat -> preheat_s; explicit ones scaled by preheat_s / 400 s so the
        # colder/hotter variation survives
        f = float(preheat_s) / 400.0
        out = [replace(s, preheat_s=float(preheat_s) if s.preheat_s is None
                       else s.preheat_s * f) for s in out]
    return out


def scenario_names(scenarios: Sequence[Scenario]) -> list[str]:
    return [s.name for s in scenarios]
