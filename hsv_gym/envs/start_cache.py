"""The reset caches of the pitch envs: pre-heated thermal states and whole start states.

A reset at a flight seen before need not march the pre-heat again (the thermal cache,
keyed by flight condition and pre-heat duration) nor re-equilibrate the surface (the
start-state cache, keyed by the same and α_net at t = 0): both hold exactly what a reset
recomputes bitwise the same, so they are not part of an env's state
(:mod:`hsv_gym.envs.env_state`). Both are bounded LRU maps (uniform flight sampling never
hits them).
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from hsv_gym.dynamics.simulation import FlightCondition

__all__ = ["StartStateCache", "ThermalKey", "StartKey"]

ThermalKey = tuple[float, ...]
StartKey = tuple[float, ...]


class StartStateCache:
    """Pre-heated thermal states (at most ``thermal_size``) and start states — simulator
    arena rows and the start guard's verdict — (at most ``start_size``)."""

    def __init__(self, thermal_size: int = 4096, start_size: int = 512) -> None:
        self.thermal_size = int(thermal_size)
        self.start_size = int(start_size)
        self._thermal: OrderedDict[ThermalKey, np.ndarray] = OrderedDict()
        self._start: OrderedDict[StartKey, tuple[np.ndarray, np.ndarray, str | None]] = \
            OrderedDict()

    @staticmethod
    def thermal_key(fc: FlightCondition, preheat_s: float) -> ThermalKey:
        """The key of the pre-heated state of ``fc`` after ``preheat_s`` seconds."""
        return (fc.mach, fc.altitude, fc.alpha, fc.delta0, fc.T0, float(preheat_s))

    @staticmethod
    def start_key(thermal_key: ThermalKey, alpha_net0: float) -> StartKey:
        """The key of a start state: the thermal key and the pulse's α_net at t = 0."""
        return (*thermal_key, alpha_net0)

    def thermal(self, key: ThermalKey) -> np.ndarray | None:
        return self._thermal.get(key)

    def has_thermal(self, key: ThermalKey) -> bool:
        return key in self._thermal

    def put_thermal(self, key: ThermalKey, a: np.ndarray) -> None:
        """Store a pre-heated state (the oldest entries go beyond ``thermal_size``)."""
        self._thermal[key] = a
        while len(self._thermal) > self.thermal_size:
            self._thermal.popitem(last=False)

    def start(self, key: StartKey) -> tuple[np.ndarray, np.ndarray, str | None] | None:
        return self._start.get(key)

    def put_start(self, key: StartKey, X: np.ndarray, XI: np.ndarray,
                  refusal: str | None) -> None:
        """Store a start state (copies of the arena rows) and its guard verdict."""
        self._start[key] = (X.copy(), XI.copy(), refusal)
        while len(self._start) > self.start_size:
            self._start.popitem(last=False)

    def thermal_keys(self) -> list[ThermalKey]:
        """The keys of the cached pre-heated states, oldest first."""
        return list(self._thermal)

    def start_keys(self) -> list[StartKey]:
        """The keys of the cached start states, oldest first."""
        return list(self._start)

    def __len__(self) -> int:
        return len(self._thermal) + len(self._start)
