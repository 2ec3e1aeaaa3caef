"""``hsv-gym validate coupling|loads`` (see :mod:`hsv_gym.validation`).

``coupling``: cases P1/P2/P3 of Table 6. Prints ``p1_vs_p2_max_rel_diff`` (max
|P1 − P2| / max |P1| over the fuselage and probe z displacements), ``p2_vs_p3_nrmse``
(max over the probes of RMS(P3 − P2)/RMS(P2)),
``max_secant_updates``, ``fuselage_freq_hz`` (from the P2 response, sub-bin FFT peak);
``--plot DIR`` writes the Fig. 14 analogue.

``loads``: the interface loads of the reduced models at static equilibrium over a few
Table 3 flights (:data:`hsv_gym.validation.LOAD_CHECK_FLIGHTS`). Prints ``fz_rel_err``,
``my_rel_err`` (worst over the flights and over E3 and E2 of |F^{W/B} − aerodynamic
resultant| / |resultant|), ``cs_mass_seen_kg`` / ``cs_mass_rigid_kg`` (z mass the ROM's
interface load carries below the CS modes vs the full-order rigid mass),
``hinge_inertia_rel_err``, and the Sec. VI.B free fuselage oscillation with the
full-order and the E3 control surface (``vib_fuselage_freq_*``), and the reduced static
loads at the first flight against the full-order model's own equilibrium
(``full_order``); ``--no-exact`` skips E2 (full-order assembly per flight), ``--no-vib``
the oscillation, ``--no-full-order`` the full-order comparison.
"""

from __future__ import annotations

import argparse
import warnings
from typing import Any

from hsv_gym.cli import add_command, add_config_option, add_json_option, emit


def register(subparsers: Any) -> None:
    p = add_command(subparsers, "validate", run,
                    help="validation studies: `coupling` (partitioned vs monolithic), "
                    "`loads` (reduced interface loads vs resultants, CS mass seen)")
    p.add_argument("study", choices=["coupling", "loads"])
    add_config_option(p)
    p.add_argument("--duration", type=float, default=1.0, help="[s]")
    p.add_argument("--plot", metavar="DIR", default=None, help="write the Fig. 14 analogue")
    p.add_argument("--no-exact", action="store_true", help="loads: skip E2")
    p.add_argument("--no-vib", action="store_true",
                   help="loads: skip the Sec. VI.B free-oscillation check")
    p.add_argument("--no-full-order", action="store_true",
                   help="loads: skip the full-order static comparison")
    add_json_option(p)


def run(args: argparse.Namespace) -> int:
    from hsv_gym.config import load_config
    from hsv_gym.materials import MaterialRangeWarning
    from hsv_gym.rom.bundle import load_or_build
    from hsv_gym.validation import validate_coupling, validate_loads

    if args.duration <= 0:
        raise ValueError(f"--duration = {args.duration} must be > 0 s")
    cfg = load_config(args.config)
    bundle = load_or_build(cfg, progress=not args.json)
    if args.study == "loads":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MaterialRangeWarning)
            out_l = validate_loads(bundle, exact=not args.no_exact,
                                   free_oscillation=not args.no_vib,
                                   full_order=not args.no_full_order)
        emit(out_l, args.json, 28)
        return 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MaterialRangeWarning)
        res = validate_coupling(bundle, duration=args.duration)
    out = {k: v for k, v in res.items() if k not in ("t", "P1", "P2", "P3")}
    if args.plot:
        from hsv_gym.validation_plots import plot_coupling

        out["figure"] = str(plot_coupling(res, args.plot))
    emit(out, args.json, 28)
    return 0
