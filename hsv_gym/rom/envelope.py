"""Envelope audit of the ROM over the Table 3 flight box, and its buckling map.

Every env episode starts from the state a 400 s pre-heat from 293 K reaches at its
flight (M, α_net, h) (:meth:`hsv_gym.dynamics.simulation.Simulation.preheated_state`).
Over a grid of such flights :func:`audit_envelope` classifies each one:

* **full-order buckled**: K*_uu (full order, at the ROM's pre-heated temperature field)
  has a non-positive eigenvalue — the heated surface itself has no stable equilibrium;
* **validated** (what ``flight_sampling="uniform_validated"`` serves,
  :func:`classify_states`): its first ``kriging_dims`` thermal POD coordinates lie inside
  the kriging training box (5 % margin, :meth:`KrigingSurrogate.extrapolating`), the
  kriged reduced stiffness k*(T) is positive definite (:func:`rom_validated`) and the
  bundle's buckling map does not mark the flight buckled (:func:`map_buckled`);

and, for the flights that are validated and not buckled, compares the ROM's lowest
heated frequencies (eigenvalues of k*, Φ mass-orthonormal; kriged k* as E3 uses it and
the exact projection Φᵀ K*_uu(T) Φ as E2) with the full-order ones (shift-invert
Lanczos on K*_uu, M_uu).

``envelope_validated_fraction`` = validated / not full-order buckled (the target is 1);
``worst_freq_rel_error_kriging`` / ``_exact`` = the largest |f_ROM − f_FO| / f_FO over
the lowest ``n_freq`` modes and the validated flights; ``fo_buckled_but_rom_validated``
lists the flights an env would serve although the full-order surface is buckled (the
target is none).

The **buckling map** (``bundle.info["envelope_map"]``, built with the ROM on the
``rom.design_grid`` flights, :func:`hsv_gym.rom.bundle._envelope_map`) holds the lowest
full-order eigenvalue of K*_uu at each grid flight's pre-heated state; the envs
interpolate it (:func:`map_lowest_eigenvalue`, trilinear) and refuse a flight given
explicitly, or redraw a sampled one, where it is ≤ ``rom.buckling_margin`` × the map's
median positive value (≤ 0 at the default margin 0) — whatever the ROM does there. The
ROM itself buckles there too when its basis holds the divergent modes (the
flexibility-weighted pool of :func:`hsv_gym.rom.structural.pooled_vibration_basis`).

The pre-heat is the thermal ROM's (the envs' state; with ``flux_sample`` the envs' DEIM
flux, otherwise all panels, ≤ 0.8 % apart), so the classification is the one an env
makes; the full-order structure is evaluated at the reconstructed temperature field
(the thermal ROM's own error is checked separately, ``hsv-gym thermal-rom check``).

Cost per flight on the paper config: one full-order thermal-stress solve and one
shift-invert eigensolve (≈ 4 s on a 2-core machine), the rest is cheap; the default
4 × 3 × 5 grid takes 4-8 minutes. :func:`classify_states` is the ROM-only part (no
full-order work) for a cheap look at many flights.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla

from hsv_gym.structure.model import arpack_start

__all__ = ["envelope_grid", "grid_axes", "full_order_modes", "map_lowest_eigenvalue",
           "map_buckled", "preheated_states", "classify_states", "rom_validated",
           "full_order_lowest", "audit_envelope", "signed_frequencies", "DEFAULT_GRID",
           "EXTRAPOLATION_MARGIN"]

#: default audit grid (n_mach, n_alpha, n_altitude): corners, edges and mid-points of
#: Table 3 (M 5/6/7/8, α_net 0/2/4°, h 25/30/35/40/45 km)
DEFAULT_GRID = (4, 3, 5)

#: margin (fraction of the box) beyond the kriging training box still counted as inside
EXTRAPOLATION_MARGIN = 0.05


def grid_axes(envelope, shape: Sequence[int] = DEFAULT_GRID
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The axes (mach, alpha_net [rad], altitude [m]) of :func:`envelope_grid`: n equally
    spaced values from the low to the high bound; a dimension of 1 takes the mid-point."""
    n_m, n_a, n_h = (int(v) for v in shape)
    if min(n_m, n_a, n_h) < 1:
        raise ValueError(f"envelope grid {tuple(shape)}: every dimension must be >= 1")

    def axis(rng, n):
        lo, hi = rng
        return np.array([0.5 * (lo + hi)]) if n == 1 else np.linspace(lo, hi, n)

    return (axis(envelope.mach, n_m), axis(envelope.alpha_net, n_a),
            axis(envelope.altitude, n_h))


def envelope_grid(envelope, shape: Sequence[int] = DEFAULT_GRID) -> np.ndarray:
    """Uniform grid over the Table 3 flight box: (n, 3) rows ``(mach, alpha_net [rad],
    altitude [m])``, Mach slowest, altitude fastest (:func:`grid_axes`)."""
    M, A, H = np.meshgrid(*grid_axes(envelope, shape), indexing="ij")
    return np.column_stack([M.ravel(), A.ravel(), H.ravel()])


def preheated_states(bundle, flights: np.ndarray, *, preheat: float | None = None,
                     T0: float = 293.0, flux_sample=None) -> np.ndarray:
    """Thermal POD coordinates (n, r) after the pre-heat (default ``cfg.time.preheat``)
    from uniform ``T0`` at each flight row ``(mach, alpha_net, altitude)`` — the state
    :meth:`Simulation.preheated_state` gives an env (with its ``flux_sample``)."""
    cfg = bundle.cfg
    th = bundle.thermal
    preheat = cfg.time.preheat if preheat is None else float(preheat)
    out = np.empty((len(flights), th.n_modes))
    for i, (M, al, h) in enumerate(np.atleast_2d(flights)):
        if preheat <= 0:
            out[i] = th.project(float(T0))
            continue
        hist = th.march(float(T0), preheat, cfg.time.preheat_dt, (float(M), float(h),
                        float(al)), reconstruct=False, record_every=preheat,
                        flux_sample=flux_sample)
        out[i] = hist.a[-1]
    return out


def signed_frequencies(lam: np.ndarray) -> np.ndarray:
    """sign(λ) √|λ| / 2π [Hz]: a negative value marks a divergent (buckled) mode."""
    lam = np.asarray(lam, float)
    return np.sign(lam) * np.sqrt(np.abs(lam)) / (2 * math.pi)


def rom_validated(bundle, a: np.ndarray, k: np.ndarray | None = None,
                  margin: float = EXTRAPOLATION_MARGIN) -> np.ndarray:
    """The envs' validated-region test for thermal states ``a`` (n, r) (or (r,)): inside
    the kriging box (``margin``) and the kriged k* (or the given ``k`` (n, m, m))
    positive definite. Returns a bool array (n,)."""
    a = np.atleast_2d(np.asarray(a, float))
    d = bundle.kriging_dims
    inside = ~bundle.surrogate.gp.extrapolating(a[:, :d], margin)
    if k is None:
        k = bundle.surrogate_batch(a)[0]
    k = np.asarray(k, float).reshape(a.shape[0], bundle.n_modes, bundle.n_modes)
    pd = np.linalg.eigvalsh(0.5 * (k + np.swapaxes(k, 1, 2)))[:, 0] > 0.0
    return inside & pd


def classify_states(bundle, a: np.ndarray, n_freq: int = 3,
                    flights: np.ndarray | None = None, preheat: float | None = None
                    ) -> dict:
    """ROM-only classification of thermal states ``a`` (n, r): ``inside_box`` (n,),
    ``box_coordinates`` (n, d) scaled to [0, 1] inside the box, ``kriged_pd`` (n,),
    ``map_buckled`` (n,) (the buckling map at ``flights`` (n, 3), :func:`map_buckled`;
    False without flights or map), ``validated`` (n,) = inside, positive definite and
    not map-buckled (what ``flight_sampling="uniform_validated"`` serves) and the kriged
    lowest ``n_freq`` frequencies (n, n_freq) [Hz, signed]."""
    a = np.atleast_2d(np.asarray(a, float))
    d = bundle.kriging_dims
    gp = bundle.surrogate.gp
    K = bundle.surrogate_batch(a)[0]
    lam = np.linalg.eigvalsh(0.5 * (K + np.swapaxes(K, 1, 2)))
    inside = ~gp.extrapolating(a[:, :d], EXTRAPOLATION_MARGIN)
    mapped = np.zeros(a.shape[0], bool)
    if flights is not None:
        for i, (M, al, h) in enumerate(np.atleast_2d(flights)):
            mapped[i] = bool(map_buckled(bundle, M, al, h, preheat))
    return {"inside_box": inside, "box_coordinates": np.atleast_2d(gp.scale(a[:, :d])),
            "kriged_pd": lam[:, 0] > 0.0, "map_buckled": mapped,
            "validated": inside & (lam[:, 0] > 0.0) & ~mapped,
            "kriged_hz": signed_frequencies(lam[:, :n_freq])}


def full_order_lowest(sm, Kstar, n: int = 3) -> np.ndarray:
    """The ``n`` algebraically lowest eigenvalues of (K*_uu, M_uu) [rad²/s²] by
    shift-invert about 0 (the ones nearest zero; with a buckled K*_uu the negative ones
    come first). Unlike :meth:`StructuralModel.modes` this does not raise on a buckled
    state."""
    Kuu = sm.partition(Kstar)["uu"].tocsc()
    Muu = sm.partition(sm.M)["uu"].tocsc()
    vals = spla.eigsh(Kuu, k=int(n), M=Muu, sigma=0.0, which="LM",
                      return_eigenvectors=False, v0=arpack_start(Kuu.shape[0]))
    return np.sort(vals)


def full_order_modes(sm, Kstar, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``n`` lowest eigenpairs of (K*_uu, M_uu) by shift-invert about 0: signed
    eigenvalues (n,) ascending and mass-normalised shapes (n_u, n). Does not raise on a
    buckled state (its first eigenvalue is then ≤ 0)."""
    Kuu = sm.partition(Kstar)["uu"].tocsc()
    Muu = sm.partition(sm.M)["uu"].tocsc()
    vals, vecs = spla.eigsh(Kuu, k=int(n), M=Muu, sigma=0.0, which="LM",
                            v0=arpack_start(Kuu.shape[0]))
    order = np.argsort(vals)
    vals, vecs = vals[order], vecs[:, order]
    vecs = vecs / np.sqrt(np.einsum("ik,ik->k", vecs, Muu @ vecs))
    return vals, vecs


def map_lowest_eigenvalue(envelope_map: dict, mach: float, alpha_net: float,
                          altitude: float) -> float:
    """Trilinear interpolation of the buckling map's lowest full-order eigenvalue
    [rad²/s²] at a flight (clamped to the map's box; a one-point axis is constant)."""
    lam = np.asarray(envelope_map["lowest_eigenvalue"], float)
    x = (float(mach), float(alpha_net), float(altitude))
    for name, v in zip(("mach", "alpha_net", "altitude"), x):
        g = np.asarray(envelope_map[name], float)
        if g.size == 1:
            lam = np.take(lam, 0, axis=0)
            continue
        v = min(max(v, g[0]), g[-1])
        j = int(np.clip(np.searchsorted(g, v, side="right") - 1, 0, g.size - 2))
        w = (v - g[j]) / (g[j + 1] - g[j])
        lam = (1.0 - w) * np.take(lam, j, axis=0) + w * np.take(lam, j + 1, axis=0)
    return float(lam)


def map_buckled(bundle, mach: float, alpha_net: float, altitude: float,
                preheat: float | None = None, T0: float = 293.0) -> bool | None:
    """Whether the full-order surface is buckled after the pre-heat at a flight, from the
    bundle's buckling map (``info["envelope_map"]``, built on ``rom.design_grid``): the
    interpolated lowest eigenvalue (:func:`map_lowest_eigenvalue`) at or below
    ``rom.buckling_margin`` (of the bundle's config, read at run time) × the map's median
    positive value. None where the bundle has no map or it holds for another pre-heat
    (``preheat`` [s], default the config's) or start temperature."""
    m = bundle.info.get("envelope_map") if isinstance(bundle.info, dict) else None
    if not m:
        return None
    preheat = bundle.cfg.time.preheat if preheat is None else float(preheat)
    if abs(preheat - float(m["preheat_s"])) > 1e-9 or abs(T0 - float(m["T0"])) > 1e-9:
        return None
    lam = np.asarray(m["lowest_eigenvalue"], float)
    pos = lam[lam > 0]
    thr = float(bundle.cfg.rom.buckling_margin) * (float(np.median(pos)) if pos.size else 0.0)
    return map_lowest_eigenvalue(m, mach, alpha_net, altitude) <= thr


def _rel_err(f, f_ref) -> float:
    """max_i |f_i − f_ref,i| / |f_ref,i|."""
    return float(np.max(np.abs(np.subtract(f, f_ref)) / np.abs(f_ref)))


@dataclass(frozen=True)
class _Row:
    mach: float
    alpha_net_deg: float
    altitude_km: float
    fo_buckled: bool
    inside_box: bool
    kriged_pd: bool
    map_buckled: bool
    validated: bool
    fo_hz: list
    rom_exact_hz: list
    rom_kriging_hz: list
    err_exact: float
    err_kriging: float
    box_coordinates: list


def audit_envelope(bundle, flights: np.ndarray | None = None, *,
                   grid: Sequence[int] = DEFAULT_GRID, n_freq: int = 3,
                   preheat: float | None = None, flux_sample=None,
                   full_order: bool = True, progress: bool = False) -> dict:
    """Classify the flights (default: :func:`envelope_grid` of ``grid``) and compare
    the ROM's lowest ``n_freq`` heated frequencies with full order (module doc).

    Returns a dict: ``n_flights``, ``n_fo_buckled``, ``n_validated``,
    ``envelope_validated_fraction`` (validated among the not-buckled flights),
    ``worst_freq_rel_error_kriging`` / ``_exact`` and where (``worst_flight_kriging``),
    ``fo_buckled_but_rom_validated`` (flights an env would serve although the full-order
    surface is buckled; excluded by the envelope map, see ``envelope_map``), the per-flight
    ``flights`` rows and ``wall_s``. ``full_order=False`` skips the full-order work
    (buckling unknown: every flight counts as not buckled, frequencies not compared)."""
    from tqdm.auto import tqdm

    from hsv_gym.materials import MaterialRangeWarning

    t0 = time.perf_counter()
    on_grid = flights is None
    if on_grid:
        flights = envelope_grid(bundle.cfg.envelope, grid)
    flights = np.atleast_2d(np.asarray(flights, float))
    A = preheated_states(bundle, flights, preheat=preheat, flux_sample=flux_sample)
    cls = classify_states(bundle, A, n_freq, flights=flights, preheat=preheat)
    sm = bundle.structure
    Phi = bundle.basis.Phi
    rows: list[_Row] = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MaterialRangeWarning)
        for i in tqdm(range(len(flights)), desc="envelope audit", disable=not progress,
                      leave=False):
            M, al, h = flights[i]
            fo = ex = [float("nan")] * n_freq
            buckled = False
            if full_order:
                st = sm.thermal_state(bundle.thermal.layer_temperatures(A[i]))
                lam = full_order_lowest(sm, st.Kstar, n_freq)
                buckled = bool(lam[0] <= 0.0)
                fo = signed_frequencies(lam).tolist()
                Kuu = sm.partition(st.Kstar)["uu"]
                k = Phi.T @ (Kuu @ Phi)
                ex = signed_frequencies(np.linalg.eigvalsh(0.5 * (k + k.T))[:n_freq]).tolist()
            kr = cls["kriged_hz"][i].tolist()
            ok = bool(cls["validated"][i]) and not buckled and full_order
            e_ex, e_kr = ((_rel_err(ex, fo), _rel_err(kr, fo)) if ok
                          else (float("nan"), float("nan")))
            rows.append(_Row(float(M), math.degrees(al), float(h) / 1e3, buckled,
                             bool(cls["inside_box"][i]), bool(cls["kriged_pd"][i]),
                             bool(cls["map_buckled"][i]), bool(cls["validated"][i]), fo,
                             ex, kr, e_ex, e_kr, cls["box_coordinates"][i].tolist()))
    not_buckled = [r for r in rows if not r.fo_buckled]
    good = [r for r in not_buckled if r.validated]
    out: dict = {
        "grid": [int(v) for v in grid] if on_grid else None,
        "n_flights": len(rows),
        "n_fo_buckled": len(rows) - len(not_buckled),
        "n_validated": len(good),
        "envelope_validated_fraction": (len(good) / len(not_buckled)) if not_buckled
        else float("nan"),
        "n_outside_box": sum(not r.inside_box for r in not_buckled),
        "fo_buckled_but_rom_validated": [(r.mach, r.alpha_net_deg, r.altitude_km)
                                         for r in rows if r.fo_buckled and r.validated],
        "not_buckled_not_validated": [(r.mach, r.alpha_net_deg, r.altitude_km)
                                      for r in not_buckled if not r.validated],
        "n_freq": int(n_freq),
        "full_order": bool(full_order),
    }
    for kind in ("kriging", "exact"):
        errs = [getattr(r, f"err_{kind}") for r in good]
        if full_order and errs:
            j = int(np.argmax(errs))
            out[f"worst_freq_rel_error_{kind}"] = float(errs[j])
            out[f"worst_flight_{kind}"] = (good[j].mach, good[j].alpha_net_deg,
                                           good[j].altitude_km)
        else:
            out[f"worst_freq_rel_error_{kind}"] = float("nan")
            out[f"worst_flight_{kind}"] = None
    if full_order:
        fo1 = [r.fo_hz[0] for r in not_buckled]
        out["lowest_fo_hz_not_buckled"] = float(min(fo1)) if fo1 else float("nan")
    out["flights"] = [r.__dict__ for r in rows]
    out["wall_s"] = time.perf_counter() - t0
    return out
