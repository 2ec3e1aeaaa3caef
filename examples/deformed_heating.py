"""Effect of heating on the deformed surface on the pre-heated (Table 7) state.

Marches the full-order thermal model over the config's pre-heat (``time.preheat`` at the
config's flight condition, flux refreshed every ``time.preheat_dt``) twice or more: with
the flux on the undeformed panels (rigid α_net, the default everywhere) and with the flux
on the static thermal bowing of the structure (``ThermalModel.march(deformation=...)``,
:func:`hsv_gym.thermal.deformed.thermal_deformation`) updated every ``--deform-every``
seconds. For each run it prints one JSON line: T max / skin max / shield max [K], the
static thermal bowing w [mm] at the paper's probe nodes 37/247/475, the largest change of
the panel turning angle from the undeformed surface [deg], the heat input [MJ] and the
first ten heated frequencies [Hz].

Usage::

    nice -n 5 python examples/deformed_heating.py --config envs_config/paper.yaml \
        --deform-every 10 20
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from hsv_gym.config import load_config
from hsv_gym.structure.mesh import build_mesh
from hsv_gym.structure.model import DOF_PER_NODE, build_structure
from hsv_gym.thermal.deformed import nodal_translations, thermal_deformation
from hsv_gym.thermal.heating import deformed_surface_flow
from hsv_gym.thermal.model import build_thermal_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="envs_config/paper.yaml")
    ap.add_argument("--deform-every", type=float, nargs="*", default=[10.0],
                    help="shape update intervals of the deformed runs [s]")
    ap.add_argument("--n", type=int, default=10, help="number of modes")
    args = ap.parse_args()
    cfg = load_config(args.config)
    mesh = build_mesh(cfg.geometry, cfg.mesh)
    st = build_structure(cfg, mesh=mesh)
    th = build_thermal_model(cfg, mesh=mesh)
    fl, tm = cfg.flight, cfg.time
    flight = (fl.mach, fl.altitude, fl.alpha + fl.delta0)
    deform = thermal_deformation(st, th)
    for every in [None, *args.deform_every]:
        t0 = time.perf_counter()
        kw = {} if every is None else {"deformation": deform, "deform_every": every}
        hist = th.march(th.uniform(fl.initial_temperature), tm.preheat, tm.preheat_dt,
                        flight=flight, refresh_dt=tm.preheat_dt, record_every=tm.preheat,
                        **kw)
        t_march = time.perf_counter() - t0
        T = hist.T[-1]
        mm = th.min_max(T)
        ts = st.thermal_state(th.layer_temperatures(T))
        modes = st.modes(ts.Kstar, args.n)
        w = ts.x_T[2::DOF_PER_NODE]
        u = nodal_translations(ts.x_T, mesh.n_nodes)
        d_theta = (deformed_surface_flow(th.surface, mesh, u).turning_angles(flight[2])
                   - th.surface.turning_angles(flight[2]))
        print(json.dumps({
            "config": cfg.name, "heating": "rigid" if every is None else "deformed",
            "deform_every_s": every, "n_updates": hist.n_deformation_updates,
            "T_max_k": mm["all"][1], "skin_max_k": mm["skin"][1],
            "shield_max_k": mm["shield"][1],
            "probe_w_mm": {k: 1e3 * float(w[v]) for k, v in mesh.probes.items()},
            "max_abs_dtheta_deg": float(np.degrees(np.abs(d_theta).max())),
            "heat_input_mj": hist.heat_input / 1e6,
            "frequencies_hz": [round(float(f), 3) for f in modes.frequencies_hz],
            "torsion_fraction": [round(float(f), 3) for f in modes.torsion_fraction],
            "march_s": round(t_march, 1), "total_s": round(time.perf_counter() - t0, 1),
        }), flush=True)


if __name__ == "__main__":
    main()
