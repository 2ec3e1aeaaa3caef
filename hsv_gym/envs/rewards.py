"""Where the reward is: the reward of the pitch envs, in numpy, beside its table.

Per control step of k = ``control_period`` aeroelastic steps j = 1..k:

.. math::

    r = \\underbrace{-w_m \\frac{1}{k}\\sum_j \\Big(\\frac{M_{y,j}^{W/B} - M_{y,j}^{qs}}
        {M_{ref}}\\Big)^2}_{\\text{reward\\_moment}}
        \\underbrace{- w_t \\frac{1}{k}\\sum_j \\Big(\\frac{\\delta_j - \\delta_{ref}(t_j)}
        {\\delta_{max}}\\Big)^2}_{\\text{reward\\_tracking}}
        \\underbrace{- w_e (a_k - a_{k-1})^2}_{\\text{reward\\_effort}}
        \\underbrace{- P\\,[\\text{terminated}]}_{\\text{reward\\_termination}}

M^{qs} is the quasi-static ("CS static", Eqs. 34-35) moment for the same loads
(``SimState.M_qs``), so the first term is the inertial/elastic oscillation of the pitching
moment the control surface exerts on the fuselage. Averaging over the k sub-steps (rather
than sampling at the control instants) keeps the 25-55 Hz surface modes from aliasing at
the default 100 Hz control rate. On a diverged step every term but the termination
penalty is zero.

The terms, their kwargs and defaults are the table :data:`hsv_gym.envs.mdp.REWARD_TERMS`;
the compiled step (:func:`hsv_gym.envs.kernel.finish_member`) computes them from the
substep sums of :func:`hsv_gym.dynamics.step.run_member`. :func:`reward_terms` is the
same arithmetic in numpy from per-substep series (tests/test_mdp.py checks that the
kernel agrees with it on recorded trajectories).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from hsv_gym.envs.mdp import REWARD_KEYS, REWARD_TERMS, REWARD_WEIGHT_MAX

__all__ = ["RewardWeights", "REWARD_KEYS", "reward_terms"]


class RewardWeights(Mapping[str, float]):
    """The weights of :data:`~hsv_gym.envs.mdp.REWARD_TERMS` by term name (also as
    attributes: ``w.moment``), validated: finite, in [0, REWARD_WEIGHT_MAX]; errors name
    the kwarg. Given positionally (table order), by weight kwarg (``moment_weight=``) or
    by term name (``moment=``); unnamed terms take the table's default. Immutable and
    hashable."""

    __slots__ = ("_w",)
    _w: dict[str, float]

    def __init__(self, *args: float, **by_kwarg: float) -> None:
        if args and by_kwarg:
            raise TypeError("RewardWeights takes positional weights or kwargs, not both")
        if args:
            if len(args) != len(REWARD_TERMS):
                raise TypeError(f"RewardWeights takes {len(REWARD_TERMS)} weights "
                                f"({[t.kwarg for t in REWARD_TERMS]}), got {len(args)}")
            by_kwarg = {t.kwarg: v for t, v in zip(REWARD_TERMS, args, strict=True)}
        alias = {t.name: t.kwarg for t in REWARD_TERMS}
        both = {k for k in by_kwarg if k in alias and alias[k] in by_kwarg}
        if both:
            raise TypeError(f"reward weight(s) {sorted(both)} given twice (by term name and "
                            "by kwarg)")
        by_kwarg = {alias.get(k, k): v for k, v in by_kwarg.items()}
        unknown = set(by_kwarg) - {t.kwarg for t in REWARD_TERMS}
        if unknown:
            raise TypeError(f"unknown reward weight(s) {sorted(unknown)}; allowed: "
                            f"{[t.kwarg for t in REWARD_TERMS]} (or the term names "
                            f"{list(alias)})")
        w: dict[str, float] = {}
        for t in REWARD_TERMS:
            v = by_kwarg.get(t.kwarg, t.default)
            try:
                if isinstance(v, bool | np.bool_):
                    raise TypeError
                f = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"{t.kwarg} = {v!r} must be a number") from None
            if not (np.isfinite(f) and 0.0 <= f <= REWARD_WEIGHT_MAX):
                raise ValueError(f"{t.kwarg} = {v!r} is out of range: must be finite, >= 0 "
                                 f"and <= {REWARD_WEIGHT_MAX:g}")
            w[t.name] = f
        object.__setattr__(self, "_w", w)

    def __getitem__(self, name: str) -> float:
        return self._w[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._w)

    def __len__(self) -> int:
        return len(self._w)

    def __getattr__(self, name: str) -> float:
        try:
            return object.__getattribute__(self, "_w")[name]
        except KeyError:
            raise AttributeError(name) from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("RewardWeights is immutable")

    def __hash__(self) -> int:
        return hash(tuple(self._w.items()))

    def __repr__(self) -> str:
        return "RewardWeights(" + ", ".join(f"{k}={v!r}" for k, v in self._w.items()) + ")"

    def __reduce__(self) -> tuple[Any, ...]:
        return (RewardWeights, tuple(self._w.values()))

    def vector(self) -> np.ndarray:
        """The weights in table order (what the compiled step reads)."""
        return np.array([self._w[t.name] for t in REWARD_TERMS], dtype=float)


def reward_terms(weights: Mapping[str, float], *, moment_y: np.ndarray,
                 moment_qs: np.ndarray, delta: np.ndarray, delta_ref: np.ndarray,
                 action: float, prev_action: float, terminated: bool, diverged: bool,
                 moment_ref: float, delta_max: float) -> dict[str, float]:
    """The reward terms of one control step (keys :data:`REWARD_KEYS`) from the substep
    series of that step: ``moment_y``, ``moment_qs`` [N·m], ``delta``, ``delta_ref`` [rad]
    at the k substep ends; the clipped action a_k and the previous one; the step's flags;
    the scales ``moment_ref`` [N·m] and ``delta_max`` [rad]. The reward is their sum."""
    k = max(len(delta), 1)
    em = (np.asarray(moment_y, dtype=float) - np.asarray(moment_qs, dtype=float)) / moment_ref
    et = (np.asarray(delta, dtype=float) - np.asarray(delta_ref, dtype=float)) / delta_max
    rate = float(action) - float(prev_action)
    terms = {
        "reward_moment": -weights["moment"] * float(np.sum(em * em)) / k,
        "reward_tracking": -weights["tracking"] * float(np.sum(et * et)) / k,
        "reward_effort": -weights["effort"] * rate * rate,
        "reward_termination": -weights["termination"] if terminated else 0.0,
    }
    if diverged:  # a diverged step keeps only the termination penalty
        terms = {k_: (v if k_ == "reward_termination" else 0.0) for k_, v in terms.items()}
    return terms
