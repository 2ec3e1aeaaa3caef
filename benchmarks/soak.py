"""Soak the pitch envs: both env ids over the Table 3 envelope, random / bang-bang / chirp
actions, resets included; reports crashes, non-finite values, terminations, RSS growth.

    python benchmarks/soak.py --steps 1000000 --json          # paper config (minutes)
    python benchmarks/soak.py --config test --steps 5000 --flight-sampling uniform \\
        --env-kwargs '{"preheat_s": 20}'

Exit status 1 when a target (0 crashes, 0 non-finite, RSS growth < 50 MB) is missed.
The logic lives in :mod:`hsv_gym.soak`.
"""

from __future__ import annotations

import argparse
import json
import sys

from hsv_gym.soak import PATTERNS, soak


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000,
                    help="member-steps in total, split over the env ids (default 1e6)")
    ap.add_argument("--config", default="paper")
    ap.add_argument("--num-envs", type=int, default=9, help="vector env members per env id")
    ap.add_argument("--flight-sampling", default="uniform_validated",
                    choices=("fixed", "uniform", "uniform_validated"))
    ap.add_argument("--patterns", default=",".join(PATTERNS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1, help="numba threads of the vector env")
    ap.add_argument("--env-kwargs", default="{}", help="JSON dict of extra env kwargs")
    ap.add_argument("--json", action="store_true", help="print the report as JSON")
    ap.add_argument("--quiet", action="store_true", help="no progress lines (stderr)")
    args = ap.parse_args(argv)
    if not args.quiet:
        sys.stdout, real = sys.stderr, sys.stdout  # progress to stderr
    rep = soak(args.steps, config=args.config, num_envs=args.num_envs,
               flight_sampling=args.flight_sampling,
               patterns=[p for p in args.patterns.split(",") if p], seed=args.seed,
               num_threads=args.threads, env_kwargs=json.loads(args.env_kwargs),
               progress=not args.quiet)
    if not args.quiet:
        sys.stdout = real
    d = rep.to_dict()
    if args.json:
        print(json.dumps(d, indent=2))
    else:
        for k in ("steps", "episodes", "truncations", "forced_resets", "crashes", "nonfinite",
                  "nonfinite_info", "out_of_bounds", "terminations", "rss_warm_mb",
                  "rss_end_mb", "rss_growth_mb", "wall_s", "steps_per_s", "passed"):
            print(f"{k}: {d[k]}")
        for c in rep.crash_samples:
            print(f"crash: {c}")
    return 0 if rep.passed else 1


if __name__ == "__main__":
    raise SystemExit(main())
