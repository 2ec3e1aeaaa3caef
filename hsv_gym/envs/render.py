"""Rendering of the pitch envs (matplotlib, imported lazily on the first ``render()``).

The frame shows, for one batch member,

* left: the bottom-skin planform of the control surface, each quad coloured by the
  elastic z displacement of its nodes relative to the start-of-episode equilibrium
  (x_u^E = Φ (d − d₀), mm; the static thermal/aerodynamic deformation is removed so the
  structural oscillation is visible);
* right: traces of M_y^{W/B} [kN·m] and δ, δ_ref [deg] over the episode so far.

Cheap by construction: the z rows of Φ for the bottom-skin nodes are extracted once, the
figure and artists are created once and only their data change per frame.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["PitchRenderer"]


class PitchRenderer:
    def __init__(self, core: Any, mode: str = "rgb_array", size_px: tuple[int, int] = (800, 400)):
        import matplotlib

        if mode == "rgb_array":
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=(size_px[0] / 100, size_px[1] / 100), dpi=100)
            FigureCanvasAgg(self.fig)
        else:
            import matplotlib.pyplot as plt

            plt.ion()
            self.fig = plt.figure(figsize=(size_px[0] / 100, size_px[1] / 100), dpi=100)
        self._mpl = matplotlib
        self.mode = mode
        self.core = core
        from matplotlib.collections import PolyCollection

        from hsv_gym.structure.mesh import PART_BOTTOM

        bundle = core.bundle
        sm = bundle.structure
        mesh = sm.mesh
        quads = mesh.quads[mesh.part == PART_BOTTOM]
        nodes = np.unique(quads)
        # rows of Φ giving the z displacement of those nodes (restrained nodes: 0)
        pos = {int(d): j for j, d in enumerate(np.asarray(sm.u_dofs))}
        Phi = bundle.basis.Phi
        Z = np.zeros((mesh.n_nodes, Phi.shape[1]))
        for nd in nodes:
            j = pos.get(int(nd) * 6 + 2)
            if j is not None:
                Z[nd] = Phi[j]
        self._Z = Z
        self._quads = quads
        xy = mesh.nodes[:, :2]
        # figure-fraction layout: planform | colourbar (label on its right) | gap for the
        # traces' y labels | the two traces (tests/test_envs.py checks no label overlaps)
        self.ax_s = self.fig.add_axes((0.07, 0.12, 0.33, 0.76))
        self.poly = PolyCollection(xy[quads], cmap="coolwarm", edgecolors="k", linewidths=0.2)
        self.ax_s.add_collection(self.poly)
        self.ax_s.set_xlim(xy[:, 0].min() - 0.1, xy[:, 0].max() + 0.1)
        self.ax_s.set_ylim(xy[:, 1].min() - 0.1, xy[:, 1].max() + 0.1)
        self.ax_s.set_aspect("equal")
        self.ax_s.set_xlabel("x [m]")
        self.ax_s.set_ylabel("y [m]")
        self.ax_c = self.fig.add_axes((0.42, 0.12, 0.015, 0.76))
        self.cbar = self.fig.colorbar(self.poly, cax=self.ax_c)
        self.cbar.set_label(r"elastic $z - z_0$ [mm]")
        self.ax_m = self.fig.add_axes((0.61, 0.56, 0.36, 0.34))
        self.ax_d = self.fig.add_axes((0.61, 0.12, 0.36, 0.34))
        (self.l_m,) = self.ax_m.plot([], [], "b-", lw=1)
        (self.l_d,) = self.ax_d.plot([], [], "r-", lw=1, label=r"$\delta$")
        (self.l_r,) = self.ax_d.plot([], [], "k--", lw=1, label=r"$\delta_\mathrm{ref}$")
        self.ax_m.set_ylabel(r"$M_y^{W/B}$ [kN·m]")
        self.ax_d.set_ylabel(r"$\delta$ [deg]")
        self.ax_d.set_xlabel("t [s]")
        self.ax_d.legend(loc="lower right", fontsize=7)
        self.title = self.fig.suptitle("")

    def render(self, i: int = 0) -> np.ndarray | None:
        core = self.core
        st = core.sim.state
        z_nodes = self._Z @ (st.d_n[i] - core.d0[i]) * 1e3
        zq = z_nodes[self._quads].mean(axis=1)
        lim = max(float(np.max(np.abs(zq))), 1e-3)
        self.poly.set_array(zq)
        self.poly.set_clim(-lim, lim)
        tr = np.array(core.trace) if core.trace else np.zeros((0, 4))
        T = core.s.episode_duration_s
        if len(tr):
            self.l_m.set_data(tr[:, 0], tr[:, 1] / 1e3)
            self.l_d.set_data(tr[:, 0], np.degrees(tr[:, 2]))
            self.l_r.set_data(tr[:, 0], np.degrees(tr[:, 3]))
            mlim = max(float(np.max(np.abs(tr[:, 1]))) / 1e3, 1e-3) * 1.1
            self.ax_m.set_ylim(-mlim, mlim)
            dl = math.degrees(core.s.delta_max) * 1.1
            self.ax_d.set_ylim(-dl, dl)
        for ax in (self.ax_m, self.ax_d):
            ax.set_xlim(0.0, T)
        t = float(st.step[i] * core.s.dt)
        self.title.set_text(f"t = {t:.3f} s   M = {st.mach[i]:.2f}   h = "
                            f"{st.altitude[i] / 1e3:.1f} km   α = {math.degrees(st.alpha[i]):.2f}°")
        self.fig.canvas.draw()
        if self.mode == "human":
            import matplotlib.pyplot as plt

            self.fig.canvas.flush_events()
            plt.pause(1e-3)
            return None
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        canvas = self.fig.canvas
        if not isinstance(canvas, FigureCanvasAgg):
            raise TypeError(f"rgb_array rendering needs an Agg canvas, got {type(canvas)}")
        buf = np.asarray(canvas.buffer_rgba())
        return np.ascontiguousarray(buf[..., :3], dtype=np.uint8)

    def close(self) -> None:
        if self.mode == "human":
            import matplotlib.pyplot as plt

            plt.close(self.fig)
