"""DEIM hyper-reduction of the surface heat flux of the POD thermal ROM.

The POD ROM (:class:`hsv_gym.thermal.pod.ThermalROM`) is linear between flux refreshes,
but each refresh evaluates the nonlinear Eckert flux q(T_w) on every skin panel and
projects it, g = H (B q + f₀): O(P) transcendental evaluations plus two P × r products
per refresh, which dominate a ROM step. The discrete empirical interpolation method
(DEIM; Chaturantabut & Sorensen, SIAM J. Sci. Comput. 32, 2010) approximates

    q ≈ U (S U)⁺ S q,

with U (P × k) the leading POD modes of flux snapshots and S the selection of a few
panels chosen greedily from U (``deim_points``; with oversampling the pseudo-inverse
makes it gappy POD). The refresh then needs the wall temperature and the flux only at
the selected panels: g = (H B U (S U)⁺) q_S + H f₀.

The flux depends on the flight condition through the edge states and on the thermal
state through T_w; the snapshots (:func:`flux_snapshots`) are taken along ROM marches
over the Table 3 envelope with the full flux, so the basis spans what the ROM visits.
A :class:`FluxSample` is an operator set for the same compiled march kernel: it only
replaces the panel rows and the projection matrices (:meth:`ThermalROM.march` with
``flux_sample=``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["FluxSample", "deim_points", "flux_snapshots", "build_flux_sample"]

Array = NDArray[np.float64]


def deim_points(U: Array) -> NDArray[np.int64]:
    """Greedy DEIM interpolation indices of the columns of U (n × k), one per column:
    the entry of largest residual of each mode interpolated by the previous ones."""
    U = np.asarray(U, dtype=float)
    if U.ndim != 2 or U.shape[1] < 1 or U.shape[1] > U.shape[0]:
        raise ValueError(f"U must be (n, k) with 1 <= k <= n, got {U.shape}")
    idx = [int(np.argmax(np.abs(U[:, 0])))]
    for j in range(1, U.shape[1]):
        c = np.linalg.solve(U[idx, :j], U[idx, j])
        r = U[:, j] - U[:, :j] @ c
        r[idx] = 0.0
        idx.append(int(np.argmax(np.abs(r))))
    return np.array(idx, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class FluxSample:
    """Sampled panels ``index`` (k,) and the interpolation matrix ``interp`` (P × k): the
    full flux q ≈ interp @ q[index]. ``info``: basis size, energy, training figures."""

    index: NDArray[np.int64]
    interp: Array
    info: dict[str, Any]

    def __post_init__(self) -> None:
        idx = np.asarray(self.index)
        if idx.ndim != 1 or self.interp.shape != (self.interp.shape[0], idx.size):
            raise ValueError("FluxSample: interp must be (P, k) for k = index.size")

    @property
    def n_points(self) -> int:
        return int(self.index.size)


def flux_snapshots(rom, cases, duration: float, dt: float, every: int = 1, *,
                   progress: bool = False) -> Array:
    """Net wall flux snapshots (P × n) [W/m²] along full-flux ROM marches of ``cases``
    (rows (M, α_net, h, T0), as :func:`hsv_gym.thermal.pod.sample_envelope`), every
    ``every``-th step of ``dt`` [s]. ``progress``: a progress bar (stderr) over the
    cases."""
    from tqdm.auto import tqdm

    from hsv_gym.thermal.model import FlightSchedule

    cols: list[Array] = []
    for M, alpha, h, T0 in tqdm(np.asarray(cases, dtype=float), disable=not progress,
                                desc="DEIM flux snapshots (pre-heats)", leave=False):
        hist = rom.march(float(T0), duration, dt, (M, h, alpha), record_every=dt * every,
                         reconstruct=False)
        prep = FlightSchedule(rom.surface, (M, h, alpha)).at(0.0)
        Tw = rom.Tw_mean[None, :] + hist.a @ rom.P_r.T
        cols.extend(prep.flux_and_shear(T)[0] for T in Tw)
    return np.array(cols).T


def build_flux_sample(rom, cases, duration: float, dt: float, *, energy: float = 1 - 1e-9,
                      max_modes: int = 80, oversample: float = 1.5,
                      every: int = 1, progress: bool = False) -> FluxSample:
    """POD of the flux snapshots (modes up to ``energy`` of the squared singular values,
    at most ``max_modes``), DEIM points, then ``oversample`` × k points in all (the
    greedy DEIM points of the next modes) and the gappy-POD interpolation matrix.
    ``progress``: a progress bar over the snapshot marches."""
    X = flux_snapshots(rom, cases, duration, dt, every, progress=progress)
    U, s, _ = np.linalg.svd(X, full_matrices=False)
    cum = np.cumsum(s**2) / np.sum(s**2)
    k = min(int(np.searchsorted(cum, energy)) + 1, max_modes, int(U.shape[1]))
    n_pts = int(min(max(k, round(oversample * k)), U.shape[1], X.shape[0]))
    pts = deim_points(U[:, :n_pts])
    Uk = U[:, :k]
    interp = Uk @ np.linalg.pinv(Uk[pts])
    rel = np.linalg.norm(interp @ X[pts] - X) / np.linalg.norm(X)
    return FluxSample(index=np.sort(pts), interp=interp[:, np.argsort(pts)],
                      info={"n_modes": k, "n_points": int(pts.size),
                            "n_snapshots": int(X.shape[1]),
                            "energy": float(cum[k - 1]), "train_rel_error": float(rel)})
