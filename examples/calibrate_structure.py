"""Fit the unpublished structural layout to the paper's Table 7 heated modes.

Three stages (each appends JSON lines to ``<out>/<stage>.jsonl``):

1. ``screen``: a scrambled Sobol sample of the layout family
   (:class:`hsv_gym.calibration.Layout`: span, number and chordwise extent of
   the spars, number of ribs, attachment semi-axes, hinge line, section shape) on the
   coarse mesh, heated by the config's pre-heat;
2. ``refine``: for the best screened layouts (one per distinct discrete choice), a
   Nelder–Mead search over the continuous parameters on the coarse mesh, with the
   coarse-to-fine mesh bias f_fine / f_coarse measured at the start point and applied to
   every coarse evaluation (space mapping), re-measured at the optimum;
3. ``verify``: the best refined layouts on the fine mesh and its next refinement (the
   mesh-convergence check), with the full score.

Usage::

    python examples/calibrate_structure.py --stage screen --n 256
    python examples/calibrate_structure.py --stage refine --top 4
    python examples/calibrate_structure.py --stage verify --top 3

Takes minutes per stage on 2 cores (about 1 s per coarse heated survey, 10-20 s per fine).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

from hsv_gym.calibration import Layout, evaluate, objective, score
from hsv_gym.config import load_config

SECTIONS = ("double_wedge", "hexagonal", "biconvex")
COARSE = (20, 12, 2)
FINE = (40, 24, 2)
FINER = (60, 36, 3)
PREHEAT_DT = 2.0  # s; the 400 s pre-heat's frequencies change < 0.2 % from 0.5 s


def sample_layout(u: np.ndarray) -> Layout:
    """Map a point of the unit cube (9 dims) onto the layout family."""
    return Layout(span=2.0 + 1.2 * u[0], n_spars=2 + int(u[1] * 5.999),
                  front_spar=0.03 + 0.22 * u[2], rear_spar=0.75 + 0.22 * u[3],
                  n_ribs=2 + int(u[4] * 7.999), attach_chord=0.3 + 1.7 * u[5],
                  attach_span=0.15 + 1.05 * u[6], hinge=0.35 + 0.3 * u[7],
                  section=SECTIONS[int(u[8] * 2.999)], ramp=0.25)


def append(path: Path, rec: dict[str, Any]) -> None:
    with path.open("a") as fh:
        fh.write(json.dumps(rec) + "\n")


def load(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def stage_screen(cfg, out: Path, n: int, seed: int) -> None:
    path = out / "screen.jsonl"
    done = len(load(path))
    pts = qmc.Sobol(9, scramble=True, seed=seed).random(n)
    for k in range(done, n):
        t0 = time.perf_counter()
        rec = evaluate(cfg, sample_layout(pts[k]), mesh=COARSE, preheat_dt=PREHEAT_DT)
        rec["time_s"] = time.perf_counter() - t0
        append(path, rec)
        print(f"{k:4d} J={rec['objective']:.3f} {rec.get('error', '')}", flush=True)


CONT = ("span", "front_spar", "rear_spar", "attach_chord", "attach_span", "hinge", "ramp")
BOUNDS = {"span": (1.8, 3.4), "front_spar": (0.02, 0.3), "rear_spar": (0.7, 0.98),
          "attach_chord": (0.25, 2.2), "attach_span": (0.1, 1.4), "hinge": (0.3, 0.7),
          "ramp": (0.08, 0.45)}


def refine_one(cfg, start: dict[str, Any], path: Path, maxfev: int) -> dict[str, Any]:
    base = dict(start)
    x0 = np.array([base[k] for k in CONT])
    lo = np.array([BOUNDS[k][0] for k in CONT])
    hi = np.array([BOUNDS[k][1] for k in CONT])

    def lay(x: np.ndarray) -> Layout:
        d = dict(base)
        d.update({k: float(v) for k, v in zip(CONT, np.clip(x, lo, hi))})
        return Layout(**d)

    def bias(layout: Layout) -> np.ndarray:
        c = evaluate(cfg, layout, mesh=COARSE, preheat_dt=PREHEAT_DT)
        f = evaluate(cfg, layout, mesh=FINE, preheat_dt=PREHEAT_DT)
        if not (np.isfinite(c["objective"]) and np.isfinite(f["objective"])):
            return np.ones(10)
        return np.asarray(f["frequencies_hz"]) / np.asarray(c["frequencies_hz"])

    ratio = bias(lay(x0))

    def fun(x: np.ndarray) -> float:
        rec = evaluate(cfg, lay(x), mesh=COARSE, preheat_dt=PREHEAT_DT)
        if not np.isfinite(rec["objective"]):
            return 10.0
        s = score(np.asarray(rec["frequencies_hz"]) * ratio, rec["torsion_fraction"])
        return objective(s)

    scale = 0.15 * (hi - lo)
    simplex = np.vstack([x0] + [x0 + np.eye(len(x0))[i] * scale[i] for i in range(len(x0))])
    res = minimize(fun, x0, method="Nelder-Mead",
                   options={"maxfev": maxfev, "initial_simplex": simplex, "xatol": 1e-3,
                            "fatol": 1e-4})
    best = lay(res.x)
    fine = evaluate(cfg, best, mesh=FINE, preheat_dt=PREHEAT_DT)
    rec = {"start": start, "nfev": int(res.nfev), "coarse_objective_mapped": float(res.fun),
           "fine": fine}
    append(path, rec)
    return rec


def stage_refine(cfg, out: Path, top: int, maxfev: int) -> None:
    recs = [r for r in load(out / "screen.jsonl") if np.isfinite(r["objective"])]
    recs.sort(key=lambda r: r["objective"])
    seen: set[tuple] = set()
    starts = []
    for r in recs:
        lay = r["layout"]
        key = (lay["section"], lay["n_spars"], lay["n_ribs"])
        if key in seen:
            continue
        seen.add(key)
        starts.append(lay)
        if len(starts) == top:
            break
    for s in starts:
        t0 = time.perf_counter()
        rec = refine_one(cfg, s, out / "refine.jsonl", maxfev)
        f = rec["fine"]
        print(f"{s['section']} spars {s['n_spars']} ribs {s['n_ribs']}: fine J="
              f"{f['objective']:.3f} rms {f.get('rms_log', float('nan')):.3f} "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)


def stage_verify(cfg, out: Path, top: int) -> None:
    recs = [r["fine"] for r in load(out / "refine.jsonl") if np.isfinite(r["fine"]["objective"])]
    recs.sort(key=lambda r: r["objective"])
    for r in recs[:top]:
        lay = Layout(**r["layout"])
        heated = [evaluate(cfg, lay, mesh=m) for m in (FINE, FINER)]
        f1, f2 = (np.asarray(h["frequencies_hz"]) for h in heated)
        rec = {"layout": r["layout"], "fine": heated[0], "finer": heated[1],
               "refinement_change_max": float(np.max(np.abs(f2 / f1 - 1.0)))}
        append(out / "verify.jsonl", rec)
        print(json.dumps({k: rec[k] for k in ("layout", "refinement_change_max")}),
              np.round(f1, 1), round(heated[0]["rms_log"], 3), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="paper")
    ap.add_argument("--stage", choices=["screen", "refine", "verify"], required=True)
    ap.add_argument("--out", type=Path, default=Path("calibration_out"))
    ap.add_argument("--n", type=int, default=256, help="screen: number of layouts")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--top", type=int, default=4)
    ap.add_argument("--maxfev", type=int, default=80, help="refine: evaluations per start")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    cfg = load_config(a.config)
    {"screen": lambda: stage_screen(cfg, a.out, a.n, a.seed),
     "refine": lambda: stage_refine(cfg, a.out, a.top, a.maxfev),
     "verify": lambda: stage_verify(cfg, a.out, a.top)}[a.stage]()


if __name__ == "__main__":
    main()
