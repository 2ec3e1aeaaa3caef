"""What an episode starts from, and how it is drawn: reset options, the scenario, the
redraw policy of sampled flights.

:class:`EpisodeSampler` turns a member's generator and the reset ``options`` into an
:class:`EpisodeScenario` (flight, reference schedule, disturbance, pre-heat) and owns the
redraw policy: a sampled flight whose start the core refuses (no static equilibrium,
buckled, too hot, outside the ROM's validated region) is drawn again, a given one is
refused with an error naming it. It draws random numbers only from the generator it is
handed, so a vector-env member fed the same generator as a single env draws the same
episodes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import numpy as np

from hsv_gym.dynamics.simulation import AlphaPulse, SimulationError
from hsv_gym.envs.kwargs import PitchSettings, parse_preheat
from hsv_gym.envs.scenarios import (
    FlightSpec,
    ReferenceSchedule,
    make_disturbance,
    make_reference,
    parse_flight,
    sample_flight,
)

__all__ = ["EpisodeScenario", "EpisodeSampler", "RESET_OPTION_KEYS"]

#: the keys ``reset(options=...)`` accepts
RESET_OPTION_KEYS = ("flight", "reference", "disturbance", "preheat_s")


class EpisodeScenario(NamedTuple):
    """What one episode starts from (:meth:`EpisodeSampler.draw`)."""

    flight: FlightSpec
    reference: ReferenceSchedule
    pulse: AlphaPulse
    #: pre-heat duration before the episode [s]
    preheat_s: float


class EpisodeSampler:
    """Draws episode scenarios for the settings ``settings`` (see the module doc)."""

    def __init__(self, settings: PitchSettings) -> None:
        self.s = settings

    def draw(self, rng: np.random.Generator, options: Mapping[str, Any] | None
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
        kw: dict[str, Any] = {
            "delta_max": s.delta_max, "envelope": env, "duration": s.episode_duration_s,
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

    def start(self, rng: np.random.Generator, options: Mapping[str, Any] | None,
              try_start: Callable[[EpisodeScenario, bool], SimulationError | None]) -> None:
        """Draw scenarios and hand them to ``try_start(scenario, validated)`` (which starts
        the member, or returns why it refused the start; ``validated``: the start must also
        lie in the ROM's validated region) until one starts. A sampled flight is redrawn
        at most 20 times (50 with ``flight_sampling="uniform_validated"``); a flight
        given explicitly (kwargs or ``options['flight']``) raises ValueError naming it."""
        s = self.s
        sampled = (s.flight_sampling != "fixed"
                   and not (isinstance(options, Mapping) and "flight" in options))
        validated = sampled and s.flight_sampling == "uniform_validated"
        err: SimulationError | None = None
        for _ in range(50 if validated else 20 if sampled else 1):
            scenario = self.draw(rng, options)
            err = try_start(scenario, validated)
            if err is None:
                return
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
