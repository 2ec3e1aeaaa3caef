"""``hsv-gym thermal`` and ``hsv-gym thermal-rom check``: heating runs and the POD ROM check.

``hsv-gym thermal --mach 6.5 --alpha-deg 2 --altitude-km 35 --duration 400 [--model full|rom]``
marches the full-order model (or the cached POD ROM) from a uniform T0 and prints the
final min/max temperatures, the skin and shield maxima and the wall time.
``hsv-gym thermal-rom check`` builds (or loads) the ROM artifact and compares ROM and
full-order model on a held-out flight condition (the paper's condition is not one of the
Latin-hypercube snapshot cases): ``n_modes``, ``linf_error``, ``speedup`` (flux on all
panels), and for the production ROM, whose refresh evaluates the flux at the DEIM panels
only (:func:`hsv_gym.hyperreduction.load_or_build_flux_sample`, cached):
``linf_error_deim``, ``speedup_deim``, ``deim_points``, ``deim_accepted``.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numpy as np

from hsv_gym.cli import add_command, add_config_option, add_json_option, emit


def register(subparsers: Any) -> None:
    p = add_command(subparsers, "thermal", run,
                    help="aerodynamic heating of the control surface (full order or POD ROM)")
    add_config_option(p)
    add_flight_options(p)
    p.add_argument("--duration", type=float, default=400.0, help="[s]")
    p.add_argument("--t0-k", type=float, default=293.0, help="uniform initial temperature [K]")
    p.add_argument("--model", choices=["full", "rom"], default="full")
    add_json_option(p)
    q = add_command(subparsers, "thermal-rom", run_rom,
                    help="POD thermal ROM: `check` (held-out accuracy and speed-up)")
    q.add_argument("action", choices=["check"])
    add_config_option(q)
    add_json_option(q)


def add_flight_options(p: argparse.ArgumentParser) -> None:
    """``--mach``, ``--alpha-deg`` (net angle α + δ) and ``--altitude-km``."""
    p.add_argument("--mach", type=float, default=6.5)
    p.add_argument("--alpha-deg", type=float, default=2.0, help="net angle α + δ [deg]")
    p.add_argument("--altitude-km", type=float, default=35.0)


def flight_from_args(args: argparse.Namespace, cfg) -> tuple[float, float, float]:
    """(M, h [m], α_net [rad]) from the flight options, checked against Table 3."""
    env = cfg.envelope
    M, a, h = args.mach, math.radians(args.alpha_deg), 1000.0 * args.altitude_km
    for name, v, (lo, hi), unit in (("--mach", M, env.mach, 1.0),
                                    ("--alpha-deg", a, env.alpha_net, math.pi / 180),
                                    ("--altitude-km", h, env.altitude, 1000.0)):
        if not lo - 1e-12 <= v <= hi + 1e-12:
            raise ValueError(f"{name} = {v / unit:g} outside the Table 3 envelope "
                             f"[{lo / unit:g}, {hi / unit:g}]")
    return M, h, a


def run(args: argparse.Namespace) -> int:
    from hsv_gym.config import load_config

    cfg = load_config(args.config)
    M, h, a = flight_from_args(args, cfg)
    if args.duration <= 0:
        raise ValueError(f"--duration = {args.duration} must be > 0 s")
    dt = cfg.time.preheat_dt
    t0 = time.perf_counter()
    if args.model == "full":
        from hsv_gym.thermal.model import build_thermal_model

        model = build_thermal_model(cfg)
        hist = model.march(model.uniform(args.t0_k), args.duration, dt, (M, h, a),
                           record_every=args.duration)
        T = hist.T[-1]
        layers = model.layer_temperatures(T)
    else:
        from hsv_gym.rom.bundle import load_or_build

        rom = load_or_build(cfg).thermal
        hist = rom.march(args.t0_k, args.duration, dt, (M, h, a), record_every=args.duration)
        T = hist.T[-1]
        layers = rom.layer_temperatures(rom.project(T))
    out = {"model": args.model, "mach": M, "alpha_deg": args.alpha_deg,
           "altitude_km": h / 1000, "duration_s": args.duration,
           "t_min_k": float(T.min()), "t_max_k": float(T.max()),
           "t_skin_max_k": float(np.max(layers["skin"])),
           "t_shield_max_k": float(np.max(layers["shield"])),
           "wall_time_s": time.perf_counter() - t0}
    emit(out, args.json, 16)
    return 0


def run_rom(args: argparse.Namespace) -> int:
    from hsv_gym.config import load_config
    from hsv_gym.hyperreduction import load_or_build_flux_sample
    from hsv_gym.rom.bundle import load_or_build
    from hsv_gym.thermal.pod import rom_check

    cfg = load_config(args.config)
    b = load_or_build(cfg)
    sample, rep = load_or_build_flux_sample(b)
    res = rom_check(cfg, b.thermal, flux_sample=sample)
    res["deim_accepted"] = bool(rep.get("accepted"))
    res["deim_heldout_max_rel_T_error"] = rep.get("heldout_max_rel_T_error")
    out = {"n_modes": b.thermal.n_modes,
           "n_snapshots": b.info.get("thermal", {}).get("n_snapshots"),
           **{k: v for k, v in res.items() if np.isscalar(v) or isinstance(v, list | tuple)}}
    emit(out, args.json, 16)
    return 0
