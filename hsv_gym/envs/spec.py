"""``env.spec`` that states the env's true episode length.

The hsv_gym ids are registered without ``max_episode_steps`` (no ``TimeLimit`` wrapper):
the episode length is a physical env kwarg (``episode_duration_s`` at ``control_period``
× Δt_AE per step) and the env truncates by itself at t = ``episode_duration_s``. A fixed
registered step count would override that kwarg (``gymnasium.make(id,
episode_duration_s=4.0)`` truncated after 200 steps at t = 2 s). The spec Gymnasium
assigns to a made env (``env.unwrapped.spec = EnvSpec(..., max_episode_steps=None)``)
is reported by :class:`EpisodeLengthSpec` with ``max_episode_steps`` = the env's own
step count, so ``env.spec.max_episode_steps`` is the number of steps an episode lasts
(libraries such as sb3-contrib's ``TimeFeatureWrapper`` read it) and
``gymnasium.make(env.spec)`` rebuilds the same episode length.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

__all__ = ["EpisodeLengthSpec"]


class EpisodeLengthSpec:
    """Data descriptor for an env's ``spec`` attribute: stores the assigned
    :class:`gymnasium.envs.registration.EnvSpec` and returns a copy whose
    ``max_episode_steps`` is ``steps(env)`` (the env's true episode length)."""

    def __init__(self, steps: Callable[[Any], int]) -> None:
        self._steps = steps
        self._slot = "_hsv_spec"

    def __set_name__(self, owner: type, name: str) -> None:
        self._slot = f"_hsv_{name}"

    def __get__(self, obj: Any, objtype: type | None = None) -> Any:
        if obj is None:
            return None  # class access: no spec (as gymnasium.Env.spec)
        spec = obj.__dict__.get(self._slot)
        if spec is None:
            return None
        steps = int(self._steps(obj))
        if spec.max_episode_steps == steps:
            return spec
        return dataclasses.replace(spec, max_episode_steps=steps)

    def __set__(self, obj: Any, value: Any) -> None:
        obj.__dict__[self._slot] = value
