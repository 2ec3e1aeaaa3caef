"""Per-step cost of the production coupled step (E3 ROM + fuselage secant + aero +
thermal ROM) for two mesh levels, against the full-order (E1/P2) partitioned step on the
same meshes, measured in one run. Prints ratios, no pass/fail.

    python benchmarks/bench_sim_step.py [--steps 2000]

The design target: the production step must not depend on the full-order size,
i.e. ``E3(paper)/E3(test)`` ≈ 1 while ``E1(paper)/E1(test)`` grows with the DOF count.
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

import numpy as np


def e3_step_us(bundle, steps: int, chunk: int) -> float:
    """Per-step cost of the production coupled step (compiled kernels), called through
    ``Simulation.advance`` in chunks of ``chunk`` steps (1: one call per step)."""
    from hsv_gym.dynamics.simulation import FlightCondition, Simulation

    sim = Simulation(bundle, n=1, fuselage="spring")
    sim.reset(FlightCondition(6.5, 35000.0, math.radians(2.0)), preheat=50.0,
              fuselage_mass="balance", fuselage_frequency_hz=10.0)
    sim.warm_up()
    best = np.inf
    for _ in range(3):  # best of three: the machine is shared
        t0 = time.perf_counter()
        for _ in range(steps // chunk):
            sim.advance(0.5, chunk, record=False)
        best = min(best, (time.perf_counter() - t0) / steps)
    return 1e6 * best


def e1_step_us(bundle, steps: int) -> float:
    from hsv_gym.dynamics.reference import full_order_setup, march_full_order
    from hsv_gym.validation import heated_state

    a = heated_state(bundle, duration=50.0)
    fz = bundle.cfg.fuselage
    run = march_full_order(full_order_setup(bundle, a), steps, bundle.cfg.time.dt_ae,
                           fuselage_mass=fz.mass, fuselage_stiffness=fz.stiffness,
                           gravity=fz.gravity, tol=1e-9, max_iter=10)
    return 1e6 * run.loop_s / steps


def main() -> None:
    from hsv_gym.config import load_config
    from hsv_gym.materials import MaterialRangeWarning
    from hsv_gym.rom.bundle import load_or_build

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args()
    warnings.simplefilter("ignore", MaterialRangeWarning)
    rows = {}
    for name in ("test", "paper"):
        b = load_or_build(load_config(name))
        rows[name] = (b.structure.n_dof, e3_step_us(b, args.steps, 1),
                      e3_step_us(b, args.steps, 100),
                      e1_step_us(b, max(args.steps // 10, 50)))
    print(f"{'config':>8} {'n_dof':>7} {'E3 1/call [us]':>14} {'E3 100/call':>14} "
          f"{'E1 step [us]':>13}")
    for name, (n, e3, e3n, e1) in rows.items():
        print(f"{name:>8} {n:>7d} {e3:>14.1f} {e3n:>14.1f} {e1:>13.1f}")
    (n0, a0, c0, b0), (n1, a1, c1, b1) = rows["test"], rows["paper"]
    print(f"DOF ratio paper/test: {n1 / n0:.2f}")
    print(f"E3 production step ratio paper/test: 1/call {a1 / a0:.2f}, 100/call {c1 / c0:.2f} "
          "(target ≈ 1; the aero panels, 80 vs 480, are the only size that enters)")
    print(f"E1 full-order step ratio paper/test: {b1 / b0:.2f}")
    print(f"E1/E3 per-step speed-up on the paper mesh: 1/call {b1 / a1:.1f}x, "
          f"100/call {b1 / c1:.1f}x")


if __name__ == "__main__":
    main()
