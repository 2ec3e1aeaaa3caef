"""``hsv-gym stability``: linear aeroelastic stability of the heated surface.

The production ROM linearised about its static aeroelastic equilibrium at a flight
condition (pre-heated, attachment fixed, δ held; :mod:`hsv_gym.studies.stability`).
Prints the growth rate max Re λ, the least-damped modes and the dynamic pressure; with
``--sweep-altitude`` it scans the Table 3 altitudes at the given Mach and reports where
the surface turns unstable (static divergence or flutter).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from hsv_gym.cli import add_command, add_config_option, add_json_option, emit, print_json
from hsv_gym.cli.thermal import add_flight_options, flight_from_args


def register(subparsers: Any) -> None:
    p = add_command(subparsers, "stability", run,
                    help="linear aeroelastic stability (divergence/flutter) at a flight",
                    description=__doc__)
    add_config_option(p)
    add_flight_options(p)
    p.add_argument("--preheat-s", type=float, default=None,
                   help="pre-heat before the analysis [s] (default: config, 400 s)")
    p.add_argument("--sweep-altitude", action="store_true",
                   help="scan the envelope altitudes (1 km steps) at --mach")
    add_json_option(p)


def _summary(bundle, M: float, h: float, a: float, preheat: float | None) -> dict:
    from hsv_gym.atmosphere import freestream
    from hsv_gym.dynamics.simulation import SimulationError
    from hsv_gym.studies.stability import aeroelastic_stability

    try:
        r = aeroelastic_stability(bundle, M, h, a, preheat=preheat)
    except SimulationError as err:  # no static equilibrium to linearise about
        fs = freestream(M, h)
        return {"mach": M, "altitude_km": h / 1e3, "alpha_net_deg": math.degrees(a),
                "dynamic_pressure_kpa": 0.5 * fs.rho * fs.U**2 / 1e3,
                "growth_rate_per_s": math.nan, "status": "no static equilibrium",
                "detail": str(err)}
    lam = r.eigenvalues[int(np.argmax(r.eigenvalues.real))]
    return {"mach": r.mach, "altitude_km": r.altitude_m / 1e3,
            "alpha_net_deg": math.degrees(r.alpha_net),
            "dynamic_pressure_kpa": r.dynamic_pressure / 1e3,
            "growth_rate_per_s": r.growth_rate, "status": r.status,
            "critical_mode_hz": float(abs(lam.imag) / (2 * math.pi)),
            "structural_min_eigenvalue": r.structural_min_eigenvalue,
            "surrogate_extrapolating": r.surrogate_extrapolating,
            "lowest_frequencies_hz": [float(f) for f in r.frequencies_hz[:4]]}


def run(args: argparse.Namespace) -> int:
    from hsv_gym.config import load_config
    from hsv_gym.rom.bundle import load_or_build

    cfg = load_config(args.config)
    M, h, a = flight_from_args(args, cfg)
    if args.preheat_s is not None and not (0.0 <= args.preheat_s <= 5000.0):
        raise ValueError(f"--preheat-s = {args.preheat_s:g} outside [0, 5000] s")
    bundle = load_or_build(cfg)
    if not args.sweep_altitude:
        emit(_summary(bundle, M, h, a, args.preheat_s), args.json, 26)
        return 0
    lo, hi = cfg.envelope.altitude
    rows = [_summary(bundle, M, float(z), a, args.preheat_s)
            for z in np.arange(math.ceil(lo / 1e3) * 1e3, hi + 1.0, 1e3)]
    unstable = [r for r in rows if r["status"] != "stable"]
    out = {"mach": M, "alpha_net_deg": args.alpha_deg, "rows": rows,
           "unstable_below_altitude_km": (max(r["altitude_km"] for r in unstable)
                                          if unstable else None),
           "min_unstable_dynamic_pressure_kpa": (min(r["dynamic_pressure_kpa"]
                                                     for r in unstable) if unstable else None),
           "max_stable_dynamic_pressure_kpa": max((r["dynamic_pressure_kpa"] for r in rows
                                                   if r["status"] == "stable"), default=None)}
    if args.json:
        print_json(out)
        return 0
    print(f"{'h [km]':>7} {'q [kPa]':>8} {'growth [1/s]':>13} {'min eig k*':>11}  status")
    for r in rows:
        ext = " (kriging extrapolating)" if r.get("surrogate_extrapolating") else ""
        print(f"{r['altitude_km']:7.1f} {r['dynamic_pressure_kpa']:8.1f} "
              f"{r['growth_rate_per_s']:13.3f} {r.get('structural_min_eigenvalue', math.nan):11.4g}"
              f"  {r['status']}{ext}")
    for k in ("unstable_below_altitude_km", "min_unstable_dynamic_pressure_kpa",
              "max_stable_dynamic_pressure_kpa"):
        print(f"{k}: {out[k]}")
    return 0
