"""Reward terms of the pitch envs (vectorised over the batch).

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
the default 100 Hz control rate.

The terms are accumulated per substep and combined in compiled code
(:func:`hsv_gym.dynamics.step.finish_member`); this module holds the weights.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RewardWeights", "REWARD_KEYS"]

REWARD_KEYS = ("reward_moment", "reward_tracking", "reward_effort", "reward_termination")


@dataclass(frozen=True)
class RewardWeights:
    """w_m (``moment_weight``), w_t (``tracking_weight``), w_e (``effort_weight``),
    P (``termination_penalty``); all >= 0."""

    moment: float = 1.0
    tracking: float = 1.0
    effort: float = 0.1
    termination: float = 100.0

    def __post_init__(self) -> None:
        for name, kw in (("moment", "moment_weight"), ("tracking", "tracking_weight"),
                         ("effort", "effort_weight"), ("termination", "termination_penalty")):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{kw} = {v} must be finite and >= 0")
