"""Hyper-reduction of the piston-theory loads: energy-conserving sampling and weighting.

ECSW (Farhat, Avery, Chapman & Cortial, IJNME 98, 2014; Farhat, Chapman & Avery, IJNME
102, 2015): the generalised pressure loads of the compiled step are sums over the P skin
panels,

    f = Ψ_dᵀ w,  res = Rᵀ w,  w_p = −Δp_p A_p,

(the generalised elastic forces and the rigid resultants, from which the force-summation
interface loads follow), so each panel contributes a vector c_p = (Ψ_d[p], R[p]) w_p ∈
R^(m+2). ECSW keeps a
subset E of the panels with positive weights ξ_p so that Σ_{p∈E} ξ_p c_p ≈ Σ_p c_p over
training snapshots: with the snapshot × component rows stacked into C (n_rows, P) and
b = C 1, the sparse non-negative least-squares problem min ‖C ξ − b‖, ξ ≥ 0, is solved
greedily (Lawson–Hanson active set, stopped as soon as ‖C ξ − b‖ ≤ τ ‖b‖). The weights
multiply the panel areas of :func:`hsv_gym.dynamics.operators.build_operators`
(``panels=PanelSample(index, weight)``); skin friction keeps all panels.

Pieces
------
* :func:`collect_snapshots` — full-panel training runs over the Table 3 envelope (grid
  corners, centre and a Latin hypercube of flight conditions; rigid mount with δ_cmd
  steps and random piecewise-constant commands within ±4°, spring fuselage with the VI.B
  α pulse and random commands), recording the per-panel piston velocities.
* :func:`snapshot_matrix` / :func:`ecsw_select` — the scaled contribution matrix and the
  greedy NNLS; exactness rows (per wedge facet: area and first moments of area about the
  panel centroids, so a facet-uniform pressure gives exact lift and hinge moment) are
  appended with a large weight and then enforced to round-off on the selected set.
* :func:`validate` — held-out marches with all panels vs the sample: Sec. VI.C.1 (rigid
  mount, δ_cmd step), Sec. VI.B (spring fuselage, weight = lift, 10 Hz, α pulses of
  0.03 s and 0.1 s) and two random-command runs at other flight conditions. Error
  measure of the root moment M_y^{W/B} (record key ``M_y``) per run:

      NRMSE = rms(M_y,hr − M_y,ref) / rms(M_y,ref − mean M_y,ref)   (``nrmse_osc``)

  i.e. relative to the oscillation about the run mean (the stricter one; the guard uses
  it), and also rms(M_y,hr − M_y,ref) / rms(M_y,ref) (``nrmse_rms``).
* :func:`build_hyperreduction` — candidates along the greedy path (loosest tolerance
  first), each checked by marching; the smallest whose worst-case NRMSE is ≤ ``margin``
  × target is taken (else the smallest ≤ target); if none passes, the full panel set
  (``sample=None``) with the reason in the report ("default on only if it passes").
* :func:`load_or_build` / :func:`report` — the on-disk cached result (keyed on the ROM's
  config hash and :data:`VERSION`); :func:`report` is what ``hsv-gym bench`` looks up.

Numerics never print or touch the disk; :func:`load_or_build` is the only I/O.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from scipy.optimize import nnls

from hsv_gym.dynamics.operators import PanelSample
from hsv_gym.paper_cases import (
    VIB_ALPHA,
    VIB_ALTITUDE,
    VIB_D_ALPHA,
    VIB_MACH,
    VIB_T_I,
    VIC_ALPHA,
    VIC_ALTITUDE,
    VIC_MACH,
    VIC_STEP,
    VIC_TAU_UP,
)

__all__ = [
    "VERSION",
    "Snapshots",
    "TrainingRun",
    "Scenario",
    "HyperReduction",
    "panel_contributions",
    "exactness_rows",
    "collect_snapshots",
    "snapshot_matrix",
    "compress",
    "ecsw_select",
    "ecsw_path",
    "validation_scenarios",
    "validate",
    "build_hyperreduction",
    "load_or_build",
    "report",
]

#: version of the training recipe / selection / validation (part of the cache key;
#: ecsw-2: targets f and the rigid resultants of the force-summation step)
VERSION = "ecsw-2"

#: greedy-path tolerances tried by :func:`build_hyperreduction` (loosest first); the
#: path (one NNLS per added panel) stops at the tightest, ~half the panels on the paper
#: config, beyond which a sample would save little
DEFAULT_TOLS = (3e-2, 1e-2, 5e-3, 3e-3, 2e-3, 1.5e-3, 1e-3, 7e-4, 5e-4, 3e-4, 2e-4, 1e-4)


# ============================================================================ snapshots
@dataclass(frozen=True)
class TrainingRun:
    """One training march: flight condition, mount, excitation and pre-heat."""

    mach: float
    altitude: float
    alpha: float
    fuselage: Literal["rigid", "spring"]  # spring: weight = lift balance, 10 Hz
    excitation: str  # "step" | "random" | "pulse"
    preheat: float
    duration: float
    seed: int


@dataclass(frozen=True, eq=False)
class Snapshots:
    """Per-panel inputs of the pressure loads at sampled time steps (S snapshots).

    v : (S, P) piston velocities [m/s]; p_inf, a_inf, U : (S,) free stream [Pa, m/s,
    m/s]; run : (S,) index into ``runs``; step : (S,) time step of the snapshot;
    runs : the marched :class:`TrainingRun` s; skipped : runs that failed (reason).
    """

    v: np.ndarray
    p_inf: np.ndarray
    a_inf: np.ndarray
    U: np.ndarray
    run: np.ndarray
    step: np.ndarray
    runs: tuple[TrainingRun, ...]
    skipped: tuple[tuple[TrainingRun, str], ...] = ()

    @property
    def n(self) -> int:
        return int(self.v.shape[0])

    def subset(self, mask: np.ndarray) -> Snapshots:
        m = np.asarray(mask, bool)
        return Snapshots(self.v[m], self.p_inf[m], self.a_inf[m], self.U[m], self.run[m],
                         self.step[m], self.runs, self.skipped)


def _targets(aero) -> np.ndarray:
    """(n_t, P) per-unit-panel-force maps of the targets [f (m), res (2)]."""
    return np.vstack([aero.Psi_d.T, aero.Rig.T])


def panel_contributions(aero, v: np.ndarray, p_inf, a_inf) -> np.ndarray:
    """Contribution of each panel to the targets [f, res] (S, m + 2, P):
    c_p = (Ψ_d[p], R[p]) · (−Δp_p A_p), Δp from :meth:`BatchedPiston.pressure_jump`."""
    v = np.atleast_2d(np.asarray(v, float))
    dp = aero.pressure_jump(v, np.atleast_1d(p_inf), np.atleast_1d(a_inf))
    w = -dp * aero.area[None, :]
    return _targets(aero)[None, :, :] * w[:, None, :]


def _panel_centroids(bundle) -> np.ndarray | None:
    """(P, 3) centroids of the aerodynamic panels (rebuilt from the mesh), or None if the
    rebuilt panels do not match the bundle's."""
    from hsv_gym.aero.panels import panel_set
    from hsv_gym.structure.mesh import build_mesh

    cfg = bundle.cfg
    try:
        mesh = build_mesh(cfg.geometry, cfg.mesh)
        ps = panel_set(mesh.nodes, mesh.quads[mesh.skin_elements])
    except Exception:  # noqa: BLE001 - any failure: fall back to the moment arms
        return None
    A = bundle.aero
    if (ps.areas.shape != A.area.shape or not np.allclose(ps.areas, A.area, rtol=1e-10)
            or not np.allclose(ps.normals, A.n0, atol=1e-10)):
        return None
    return np.asarray(ps.centroids, float)


def exactness_rows(bundle, kind: str = "facet") -> tuple[np.ndarray, np.ndarray]:
    """Linear constraints E ξ = e on the panel weights (E (n_e, P), e = E 1).

    kind: "none"; "area" (Σ ξ A = Σ A); "moments" (area and first moments Σ ξ A x,
    Σ ξ A y about the panel centroids); "surface" (area and moments per surface, top
    n_z > 0 / bottom); "facet" (per flat facet, panels grouped by their normal: a
    facet-uniform pressure then gives the exact lift and hinge moment, whose arm is
    linear in x, y on a flat facet). Without centroids the hinge arm stands in for x.
    """
    A = bundle.aero
    P = A.n_panels
    if kind == "none":
        return np.zeros((0, P)), np.zeros(0)
    c = _panel_centroids(bundle)
    if c is None:
        xy = np.column_stack([A.arm, np.zeros(P)])
    else:
        xy = c[:, :2]
    if kind == "area":
        groups = [np.ones(P, bool)]
        moments = False
    elif kind == "moments":
        groups, moments = [np.ones(P, bool)], True
    elif kind == "surface":
        groups, moments = [A.n0[:, 2] > 0, A.n0[:, 2] <= 0], True
    elif kind == "facet":
        _, inv = np.unique(np.round(A.n0, 6), axis=0, return_inverse=True)
        groups, moments = [inv.ravel() == k for k in range(int(inv.max()) + 1)], True
    else:
        raise ValueError(f"exact_rows kind = {kind!r}; allowed: 'none', 'area', 'moments', "
                         "'surface', 'facet'")
    rows = []
    for gmask in groups:
        a = A.area * gmask
        rows.append(a)
        if moments:
            for j in range(xy.shape[1]):
                if np.any(xy[:, j] != 0):
                    # moments about the group's centroid: well-conditioned rows
                    x0 = np.sum(a * xy[:, j]) / np.sum(a)
                    rows.append(a * (xy[:, j] - x0))
    E = np.array(rows)
    return E, E.sum(axis=1)


def _piecewise_random(rng: np.random.Generator, n_steps: int, dt: float, omega: float,
                      amp: float, hold: tuple[float, float]) -> np.ndarray:
    """Per-step command: piecewise-constant targets uniform in ±amp [rad], held for
    uniform(hold) s, in actuator-gain units (δ_cmd = ω δ_target)."""
    cmd = np.empty(n_steps)
    k = 0
    while k < n_steps:
        n = max(1, int(round(rng.uniform(*hold) / dt)))
        cmd[k:k + n] = omega * rng.uniform(-amp, amp)
        k += n
    return cmd


def _segments(cmd: np.ndarray, cuts: np.ndarray | None = None) -> list[tuple[int, int]]:
    """[start, stop) step ranges over which cmd is constant (split also at ``cuts``)."""
    n = cmd.size
    edges = {int(i) for i in np.flatnonzero(np.diff(cmd) != 0) + 1}
    if cuts is not None:
        edges |= {int(c) for c in cuts if 0 < c < n}
    e = [0, *sorted(edges), n]
    return [(a, b) for a, b in zip(e[:-1], e[1:]) if b > a]


def _training_runs(bundle, seed: int, n_lhs: int, duration: float,
                   preheats: tuple[float, ...]) -> list[TrainingRun]:
    env = bundle.cfg.envelope
    rng = np.random.default_rng(seed)
    (m0, m1), (h0, h1), (a0, a1) = env.mach, env.altitude, env.alpha_net
    pts = [(m, h, a) for m in (m0, m1) for h in (h0, h1) for a in (a0, a1)]
    pts.append((0.5 * (m0 + m1), 0.5 * (h0 + h1), 0.5 * (a0 + a1)))
    if n_lhs > 0:  # Latin hypercube over (M, h, α_net)
        u = (np.column_stack([rng.permutation(n_lhs) for _ in range(3)])
             + rng.uniform(size=(n_lhs, 3))) / n_lhs
        for um, uh, ua in u:
            pts.append((m0 + um * (m1 - m0), h0 + uh * (h1 - h0), a0 + ua * (a1 - a0)))
    runs = []
    for i, (m, h, a) in enumerate(pts):
        ph = float(preheats[i % len(preheats)])
        combos: tuple[tuple[Literal["rigid", "spring"], str], ...] = (
            ("rigid", "step"), ("rigid", "random"), ("spring", "pulse"), ("spring", "random"))
        for fus, exc in combos:
            runs.append(TrainingRun(float(m), float(h), float(a), fus, exc, ph,
                                    float(duration), int(rng.integers(2**31))))
    return runs


def _run_excitation(run: TrainingRun, n_steps: int, dt: float, omega: float):
    """(per-step commands, α pulse) of a training run."""
    from hsv_gym.dynamics.simulation import AlphaPulse

    rng = np.random.default_rng(run.seed)
    t = np.arange(n_steps) * dt
    pulse = None
    if run.excitation == "step":  # Sec. VI.C.1-like: δ_cmd = ω·(±3.9°) H(t − t_on)
        sign = 1.0 if rng.uniform() < 0.5 else -1.0
        t_on = rng.uniform(0.005, 0.05)
        cmd = omega * sign * math.radians(3.9) * (t >= t_on - 1e-12)
    elif run.excitation == "random":
        cmd = _piecewise_random(rng, n_steps, dt, omega, math.radians(4.0), (0.02, 0.15))
    elif run.excitation == "pulse":  # Sec. VI.B: α pulse of 8-10° for 20-30 ms
        cmd = np.zeros(n_steps)
        pulse = AlphaPulse(float(rng.uniform(0.005, 0.03)), float(rng.uniform(0.02, 0.03)),
                           math.radians(float(rng.uniform(8.0, 10.0))))
    else:
        raise ValueError(f"excitation = {run.excitation!r}")
    return cmd, pulse


def collect_snapshots(bundle, *, seed: int = 0, n_lhs: int = 6, duration: float = 0.5,
                      sample_every: int = 4, preheat: tuple[float, ...] = (50.0, 150.0, 400.0),
                      runs: list[TrainingRun] | None = None,
                      progress: bool = False) -> Snapshots:
    """March full-panel training runs and record the per-panel piston velocities.

    Flight conditions: the 8 corners and the centre of the Table 3 box (M, h, α_net) and
    ``n_lhs`` Latin-hypercube points; each with a rigid-mount ±3.9° δ_cmd step, a rigid-
    mount random piecewise-constant command within ±4°, a spring-fuselage (weight = lift,
    10 Hz) α pulse of 8-10° for 20-30 ms and a spring-fuselage random command. Pre-heat
    cycles through ``preheat`` [s]. Runs that fail (no equilibrium at the reset, coupling
    failure or divergence in the march) are skipped whole and listed in ``skipped``.

    Every ``sample_every`` steps (from the start state on) the state gives the piston
    velocities v = BatchedPiston.normal_velocity(U, α_net, δ, δ̇, ż, d, ḋ) with ḋ =
    (d_n − d_n−1)/Δt, ż = (z_n − z_n−1)/Δt (the kinematics of the next step's loads).
    ``progress``: a progress bar (stderr) over the runs.
    """
    from tqdm.auto import tqdm

    from hsv_gym.dynamics.simulation import Simulation, SimulationError

    cfg = bundle.cfg
    dt = float(cfg.time.dt_ae)
    omega = float(cfg.actuator.omega)
    runs = _training_runs(bundle, seed, n_lhs, duration, tuple(preheat)) if runs is None \
        else list(runs)
    sims = {f: Simulation(bundle, n=1, fuselage=f) for f in ("rigid", "spring")}
    cols: dict[str, list] = {k: [] for k in ("U", "an", "delta", "ddelta", "zdot", "d",
                                             "ddot", "p", "a", "run", "step")}
    done: list[TrainingRun] = []
    skipped: list[tuple[TrainingRun, str]] = []

    def grab(sim, r_id: int) -> None:
        s = sim.state
        cols["U"].append(s.fs[0, 0])
        cols["p"].append(s.fs[0, 1])
        cols["a"].append(s.fs[0, 2])
        cols["an"].append(sim.alpha_net()[0])
        cols["delta"].append(s.act[0, 0])
        cols["ddelta"].append(s.act[0, 1])
        cols["zdot"].append((s.q_n[0, 0] - s.q_nm1[0, 0]) / dt)
        cols["d"].append(s.d_n[0].copy())
        cols["ddot"].append((s.d_n[0] - s.d_nm1[0]) / dt)
        cols["run"].append(r_id)
        cols["step"].append(int(s.step[0]))

    from hsv_gym.dynamics.simulation import FlightCondition

    for run in tqdm(runs, disable=not progress, desc="panel sample: training runs",
                    leave=False):
        sim = sims[run.fuselage]
        n_steps = int(round(run.duration / dt))
        cmd, pulse = _run_excitation(run, n_steps, dt, omega)
        kw: dict[str, Any] = {"preheat": run.preheat, "pulse": pulse}
        if run.fuselage == "spring":
            kw.update(fuselage_mass="balance", fuselage_frequency_hz=10.0)
        try:
            with np.errstate(all="ignore"):
                sim.reset(FlightCondition(run.mach, run.altitude, run.alpha), **kw)
        except (SimulationError, ValueError, np.linalg.LinAlgError) as err:
            skipped.append((run, f"reset: {err}"))
            continue
        n0 = len(cols["run"])
        r_id = len(done)
        grab(sim, r_id)
        cuts = np.arange(sample_every, n_steps + 1, sample_every)
        why = None
        try:
            for a, b in _segments(cmd, cuts):
                sim.advance(cmd[a], b - a, record=False)
                if b % sample_every == 0:
                    grab(sim, r_id)
        except SimulationError as err:
            why = f"march: {err}"
        if why is None and not all(np.all(np.isfinite(x)) for x in cols["d"][n0:]):
            why = "march: non-finite state"
        if why is not None:
            # a diverging run (e.g. M 8, 25 km, 4°: its states grow without bound before
            # the failure) would dominate the least-squares rows: drop it whole
            for v in cols.values():
                del v[n0:]
            skipped.append((run, why))
            continue
        done.append(run)
    if not done:
        raise RuntimeError("collect_snapshots: every training run failed to start")
    A = bundle.aero
    c = {k: np.asarray(v) for k, v in cols.items()}
    v = A.normal_velocity(c["U"], c["an"], c["delta"], c["ddelta"], c["zdot"], c["d"],
                          c["ddot"])
    return Snapshots(v=v, p_inf=c["p"].astype(float), a_inf=c["a"].astype(float),
                     U=c["U"].astype(float), run=c["run"].astype(np.int64),
                     step=c["step"].astype(np.int64), runs=tuple(done),
                     skipped=tuple(skipped))


# ============================================================================ ECSW
def snapshot_matrix(bundle, snaps: Snapshots, *, increments: float = 1.0,
                    normalize_q: bool = True, chunk: int = 512,
                    scales: dict[str, np.ndarray] | None = None
                    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The ECSW training matrix, already compressed: R (k, P) with ‖R ξ − R 1‖ = ‖C ξ − C 1‖
    for the stacked scaled rows C (see :func:`compress`).

    Rows per snapshot: the m + 2 target components of the panel contributions, each
    divided by its RMS over the snapshots (so every component has comparable weight),
    after dividing the snapshot by its free-stream dynamic pressure q∞ = γ p∞ M∞²/2
    (``normalize_q``: every flight condition counts alike). With ``increments`` > 0 a
    second block, weighted by it, holds the changes from the run's first (equilibrium)
    snapshot, scaled by their own RMS: it targets the dynamic part of the loads, whose
    size is a small fraction of the static loads. Returns (R, scales) — the scales can be
    passed back to build a matrix of held-out snapshots with the same weighting.
    """
    A = bundle.aero
    T = _targets(A)
    g = A.gamma
    q = 0.5 * g * snaps.p_inf * (snaps.U / snaps.a_inf) ** 2 if normalize_q \
        else np.ones(snaps.n)
    first = np.zeros(snaps.n, dtype=np.int64)
    for r in np.unique(snaps.run):
        idx = np.flatnonzero(snaps.run == r)
        first[idx] = idx[np.argmin(snaps.step[idx])]

    def contrib(sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dp = A.pressure_jump(snaps.v[sel], snaps.p_inf[sel], snaps.a_inf[sel])
        w = -dp * A.area[None, :] / q[sel, None]
        dp0 = A.pressure_jump(snaps.v[first[sel]], snaps.p_inf[first[sel]],
                              snaps.a_inf[first[sel]])
        w0 = -dp0 * A.area[None, :] / q[first[sel], None]
        return T[None] * w[:, None, :], T[None] * (w - w0)[:, None, :]

    chunks = [np.arange(i, min(i + chunk, snaps.n)) for i in range(0, snaps.n, chunk)]
    if scales is None:
        s_tot = np.zeros(T.shape[0])
        s_inc = np.zeros(T.shape[0])
        s_abs = np.zeros(T.shape[0])
        for sel in chunks:
            c, ci = contrib(sel)
            s_tot += np.sum(c.sum(axis=2) ** 2, axis=0)
            s_inc += np.sum(ci.sum(axis=2) ** 2, axis=0)
            s_abs += np.sum(np.abs(c).sum(axis=2) ** 2, axis=0)
        n = max(snaps.n, 1)
        s_tot, s_inc, s_abs = (np.sqrt(x / n) for x in (s_tot, s_inc, s_abs))
        # floor: a component whose sum cancels (≈ 0) would otherwise dominate
        floor = 1e-3 * s_abs + 1e-300
        scales = {"total": np.maximum(s_tot, floor), "increment": np.maximum(s_inc, floor)}
    R: np.ndarray | None = None
    for sel in chunks:
        c, ci = contrib(sel)
        blocks = [(c / scales["total"][None, :, None]).reshape(-1, A.n_panels)]
        if increments > 0:
            blocks.append(increments * (ci / scales["increment"][None, :, None])
                          .reshape(-1, A.n_panels))
        M = np.vstack(blocks if R is None else [R, *blocks])
        R = np.asarray(np.linalg.qr(M, mode="r"))
    if R is None:
        raise ValueError("no snapshots: the contribution matrix is empty")
    return R, scales


def compress(C: np.ndarray, b: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(R, r) with ‖R ξ − r‖ = ‖C ξ − b‖ for every ξ (QR of [C b]; b = C 1 by default):
    the NNLS of any number of snapshot rows on a (P + 1)-row system."""
    C = np.asarray(C, float)
    b = C.sum(axis=1) if b is None else np.asarray(b, float)
    if C.shape[0] <= C.shape[1] + 1:
        return C, b
    Rb = np.asarray(np.linalg.qr(np.column_stack([C, b]), mode="r"))
    return Rb[:, :-1], Rb[:, -1]


def _exact_polish(Rs: np.ndarray, r: np.ndarray, Es: np.ndarray, e: np.ndarray,
                  w: np.ndarray) -> np.ndarray | None:
    """Weights on the selected set that satisfy E_s ξ = e to round-off: the least-squares
    fit ‖R_s ξ − r‖ under the equality constraints if it stays positive, else the smallest
    relative change of w that satisfies them; None if neither gives ξ > 0."""
    if Es.shape[0] == 0:
        return w
    k = w.size
    # null-space method for min ‖R_s ξ − r‖ s.t. E_s ξ = e
    U_, s, Vt = np.linalg.svd(Es, full_matrices=True)
    rank = int(np.sum(s > 1e-12 * s[0])) if s.size else 0
    if rank == Es.shape[0] and rank < k:
        x0 = Vt[:rank].T @ ((U_[:, :rank].T @ e) / s[:rank])
        N = Vt[rank:].T
        z = np.linalg.lstsq(Rs @ N, r - Rs @ x0, rcond=None)[0]
        xi = x0 + N @ z
        if np.all(xi > 0):
            return xi
    elif rank == Es.shape[0] == k:
        xi = np.linalg.solve(Es, e)
        return xi if np.all(xi > 0) else None
    if rank < Es.shape[0]:
        return None
    # minimal relative change: ξ = w + D Eᵀ (E D Eᵀ)⁻¹ (e − E w), D = diag(w²)
    xi = w.copy()
    for _ in range(3):
        D = xi * xi
        M = (Es * D) @ Es.T
        try:
            lam = np.linalg.solve(M, e - Es @ xi)
        except np.linalg.LinAlgError:
            return None
        xi = xi + D * (Es.T @ lam)
        if not np.all(xi > 0):
            return None
    return xi


@dataclass(frozen=True)
class PathPoint:
    """One candidate on the greedy path: the tolerance it meets, the sample and its
    relative training residual ‖C ξ − b‖/‖b‖ (after the exactness polish)."""

    tol: float
    sample: PanelSample
    residual: float
    n_iter: int


def ecsw_path(C: np.ndarray, b: np.ndarray | None = None, *, tols=DEFAULT_TOLS,
              max_panels: int | None = None, exact_rows: tuple[np.ndarray, np.ndarray]
              | None = None, exact_weight: float = 10.0, exact_rtol: float = 1e-10,
              max_iter: int | None = None) -> list[PathPoint]:
    """Greedy sparse NNLS (Lawson–Hanson active set, as in ECSW) for several tolerances at
    once: the path is the same for every tolerance, so the sample for τ is where the path
    first meets ‖C ξ − b‖ ≤ τ ‖b‖ (with the exactness rows met to ``exact_rtol``).

    C (n_rows, P), b (n_rows,) [default C 1]; exact_rows (E, e): constraints E ξ = e,
    appended to the NNLS rows, each divided by ‖E_i‖₁ and weighted by ``exact_weight``
    ‖b‖, then enforced on the selected set to round-off (:func:`_exact_polish`).
    Returns one :class:`PathPoint` per tolerance met (loosest first); a tolerance not met
    within ``max_panels`` / no further descent is left out, except that the last point of
    the path is always returned (tol = its residual) if nothing met the tightest one.
    """
    R, r = compress(C, b)
    P = R.shape[1]
    bnorm = float(np.linalg.norm(r))
    if bnorm == 0.0:
        raise ValueError("ecsw: ‖b‖ = 0")
    if exact_rows is not None and np.asarray(exact_rows[0]).size:
        E = np.asarray(exact_rows[0], float)
        e = np.asarray(exact_rows[1], float)
        if E.shape[1] != P:
            raise ValueError("exact_rows: E must have P columns")
        # unit scale per row: ‖E_i‖₁ (= e_i for an area row; the natural size of a
        # moment row, whose target about the group centroid is ≈ 0)
        sc = 1.0 / (np.sum(np.abs(E), axis=1) + 1e-300)
        En, en = E * sc[:, None], e * sc
    else:
        En, en = np.zeros((0, P)), np.zeros(0)
    lam = exact_weight * bnorm / max(1.0, math.sqrt(max(En.shape[0], 1)))
    A = np.vstack([R, lam * En])
    y = np.concatenate([r, lam * en])
    tols = sorted((float(t) for t in tols), reverse=True)
    max_panels = P if max_panels is None else int(min(max_panels, P))
    max_iter = 4 * P if max_iter is None else int(max_iter)
    sel: list[int] = []
    banned: set[int] = set()
    w = np.zeros(0)
    out: list[PathPoint] = []
    ti = 0
    last: PathPoint | None = None
    for it in range(max_iter):
        res = y - (A[:, sel] @ w if sel else 0.0)
        grad = A.T @ res
        if sel:
            grad[sel] = -np.inf
        if banned:
            grad[list(banned)] = -np.inf
        j = int(np.argmax(grad))
        if not np.isfinite(grad[j]) or grad[j] <= 0 or len(sel) >= max_panels:
            break
        trial = [*sel, j]
        wt, _ = nnls(A[:, trial], y, maxiter=50 * len(trial))
        keep = wt > 0
        if not keep[-1] and len(trial) - 1 == int(np.sum(keep)):
            banned.add(j)  # no descent from j: never try it again
            continue
        banned.clear()
        sel = [p for p, k in zip(trial, keep) if k]
        w = wt[keep]
        idx = np.array(sel, dtype=np.int64)
        xi = _exact_polish(R[:, idx], r, En[:, idx], en, w)
        if xi is None:
            continue
        if En.shape[0] and np.max(np.abs(En[:, idx] @ xi - en)) > exact_rtol:
            continue
        rel = float(np.linalg.norm(R[:, idx] @ xi - r)) / bnorm
        order = np.argsort(idx)
        last = PathPoint(rel, PanelSample(idx[order], xi[order]), rel, it + 1)
        while ti < len(tols) and rel <= tols[ti]:
            out.append(PathPoint(tols[ti], last.sample, rel, it + 1))
            ti += 1
        if ti == len(tols):
            break
    if not out and last is not None:
        out.append(last)
    return out


def ecsw_select(C: np.ndarray, b: np.ndarray | None = None, *, tol: float,
                max_panels: int | None = None,
                exact_rows: tuple[np.ndarray, np.ndarray] | None = None,
                exact_weight: float = 10.0) -> PanelSample:
    """ECSW sample: greedy NNLS min ‖C ξ − b‖, ξ ≥ 0 stopped at ‖C ξ − b‖ ≤ tol ‖b‖ (or at
    ``max_panels``), with the exactness rows (E, e) enforced (see :func:`ecsw_path`).
    C (n_rows, P); b defaults to C 1 (the full panel set)."""
    path = ecsw_path(C, b, tols=(tol,), max_panels=max_panels, exact_rows=exact_rows,
                     exact_weight=exact_weight)
    if not path:
        raise RuntimeError("ecsw_select: no admissible sample found (exactness rows could "
                           "not be met with positive weights)")
    return path[0].sample


# ============================================================================ validation
@dataclass(frozen=True)
class Scenario:
    """A held-out validation march. ``command``: ((t_from, δ_cmd), ...) piecewise constant
    in actuator-gain units (δ_cmd = ω δ), held from t_from on; or "random:<seed>" for a
    random piecewise-constant command within ±4° (held 0.03-0.3 s)."""

    name: str
    mach: float
    altitude: float
    alpha: float
    fuselage: Literal["rigid", "spring"] = "rigid"
    command: tuple | str = ((0.0, 0.0),)
    pulse: tuple[float, float, float] | None = None  # (t_start, duration, amplitude)
    duration: float = 1.0
    preheat: float | None = None
    guard: bool = False  # part of the "default on" guard

    def commands(self, n_steps: int, dt: float, omega: float) -> np.ndarray:
        if isinstance(self.command, str):
            seed = int(self.command.split(":")[1])
            return _piecewise_random(np.random.default_rng(seed), n_steps, dt, omega,
                                     math.radians(4.0), (0.03, 0.3))
        t = np.arange(n_steps) * dt  # ZOH: the command at the step's start time
        cmd = np.zeros(n_steps)
        for t0, val in sorted(self.command):
            cmd[t >= t0 - 1e-9] = val
        return cmd


def validation_scenarios(bundle) -> tuple[Scenario, ...]:
    """Sec. VI.C.1 (2 s), Sec. VI.B with Δt_α = 0.03 s and 0.1 s (1.2 s) — the guard —
    and two random-command runs (1 s) at other flight conditions, rigid and spring."""
    omega = float(bundle.cfg.actuator.omega)
    env = bundle.cfg.envelope
    (m0, m1), (h0, h1), (a0, a1) = env.mach, env.altitude, env.alpha_net
    return (
        Scenario("VI.C.1", VIC_MACH, VIC_ALTITUDE, VIC_ALPHA, "rigid",
                 ((0.0, 0.0), (VIC_TAU_UP, omega * VIC_STEP)), duration=2.0, guard=True),
        Scenario("VI.B dt_alpha=0.03", VIB_MACH, VIB_ALTITUDE, VIB_ALPHA, "spring",
                 pulse=(VIB_T_I, 0.03, VIB_D_ALPHA), duration=1.2, guard=True),
        Scenario("VI.B dt_alpha=0.1", VIB_MACH, VIB_ALTITUDE, VIB_ALPHA, "spring",
                 pulse=(VIB_T_I, 0.1, VIB_D_ALPHA), duration=1.2, guard=True),
        Scenario("random rigid", m0 + 0.2 * (m1 - m0), h0 + 0.15 * (h1 - h0),
                 a0 + 0.25 * (a1 - a0), "rigid", "random:90210", duration=1.0),
        Scenario("random spring", m0 + 0.8 * (m1 - m0), h0 + 0.85 * (h1 - h0),
                 a0 + 0.75 * (a1 - a0), "spring", "random:4711", duration=1.0),
    )


def _march_my(bundle, sc: Scenario, a0: np.ndarray, panels: PanelSample | None
              ) -> np.ndarray:
    """M_y^{W/B} (n_steps,) of a scenario from the thermal state a0 (raises
    SimulationError)."""
    from hsv_gym.dynamics.simulation import AlphaPulse, FlightCondition, Simulation

    cfg = bundle.cfg
    dt = float(cfg.time.dt_ae)
    n_steps = int(round(sc.duration / dt))
    sim = Simulation(bundle, n=1, fuselage=sc.fuselage, panels=panels)
    kw: dict[str, Any] = {}
    if sc.fuselage == "spring":
        kw.update(fuselage_mass="balance", fuselage_frequency_hz=10.0)
    pulse = AlphaPulse(*sc.pulse) if sc.pulse else None
    with np.errstate(all="ignore"):
        sim.reset(FlightCondition(sc.mach, sc.altitude, sc.alpha), thermal_state=a0[None],
                  pulse=pulse, **kw)
    cmd = sc.commands(n_steps, dt, float(cfg.actuator.omega))
    out = [sim.advance(cmd[a], b - a)["M_y"][:, 0] for a, b in _segments(cmd)]
    return np.concatenate(out)


@dataclass
class _References:
    scenarios: tuple[Scenario, ...]
    thermal: list[np.ndarray]
    my: list[np.ndarray | None]
    errors: list[str | None]


def _references(bundle, scenarios, progress: bool = False) -> _References:
    from tqdm.auto import tqdm

    from hsv_gym.dynamics.simulation import FlightCondition, Simulation, SimulationError

    th: list[np.ndarray] = []
    my: list[np.ndarray | None] = []
    errs: list[str | None] = []
    for sc in tqdm(scenarios, disable=not progress, leave=False,
                   desc="panel sample: all-panel reference marches"):
        sim = Simulation(bundle, n=1, fuselage="rigid")
        a0 = sim.preheated_state(FlightCondition(sc.mach, sc.altitude, sc.alpha),
                                 sc.preheat)
        th.append(a0)
        try:
            my.append(_march_my(bundle, sc, a0, None))
            errs.append(None)
        except (SimulationError, ValueError, np.linalg.LinAlgError) as err:
            my.append(None)
            errs.append(str(err))
    return _References(tuple(scenarios), th, my, errs)


def _area_coverage(bundle, sample: PanelSample | None) -> float:
    A = bundle.aero.area
    if sample is None:
        return 1.0
    return float(np.sum(A[sample.index] * sample.weight) / np.sum(A))


def validate(bundle, sample: PanelSample | None, *, scenarios=None,
             references: _References | None = None) -> dict:
    """March held-out scenarios with all panels and with ``sample``; per-scenario errors
    of M_y^{W/B} and their worst case.

    Per scenario: ``nrmse_osc`` = rms(M_y,hr − M_y,ref) / rms(M_y,ref − mean M_y,ref)
    (relative to the oscillation: the stricter one), ``nrmse_rms`` = rms(M_y,hr −
    M_y,ref) / rms(M_y,ref), ``max_rel`` = max|M_y,hr − M_y,ref| / max|M_y,ref − mean|.
    Top level: ``my_nrmse`` (worst ``nrmse_osc`` over all scenarios; inf if a
    hyper-reduced run fails), ``my_nrmse_rms``, ``guard_nrmse`` (worst over the guard
    scenarios VI.C.1 and VI.B), ``n_panels``, ``n_panels_full``, ``area_coverage`` =
    Σ ξ A / Σ A. The initial equilibrium of every run is the full-panel one
    (:meth:`Simulation.reset` solves it with all panels), so the hyper-reduced march
    starts with a small load mismatch; it counts in the error.
    """
    from hsv_gym.dynamics.simulation import SimulationError

    if references is None:
        references = _references(bundle, validation_scenarios(bundle) if scenarios is None
                                 else tuple(scenarios))
    per: dict[str, dict] = {}
    worst = worst_rms = worst_guard = 0.0
    for sc, a0, ref, rerr in zip(references.scenarios, references.thermal, references.my,
                                 references.errors):
        if ref is None:
            per[sc.name] = {"skipped": f"reference run failed: {rerr}", "guard": sc.guard}
            continue
        try:
            hr = _march_my(bundle, sc, a0, sample)
        except (SimulationError, ValueError, np.linalg.LinAlgError) as err:
            per[sc.name] = {"nrmse_osc": math.inf, "nrmse_rms": math.inf,
                            "error": str(err), "guard": sc.guard}
            worst = worst_rms = math.inf
            worst_guard = math.inf if sc.guard else worst_guard
            continue
        dev = hr - ref
        rms_e = float(np.sqrt(np.mean(dev ** 2)))
        osc = ref - np.mean(ref)
        d_osc = float(np.sqrt(np.mean(osc ** 2)))
        d_rms = float(np.sqrt(np.mean(ref ** 2)))
        n_osc = rms_e / d_osc if d_osc > 0 else (0.0 if rms_e == 0 else math.inf)
        n_rms = rms_e / d_rms if d_rms > 0 else (0.0 if rms_e == 0 else math.inf)
        per[sc.name] = {"nrmse_osc": n_osc, "nrmse_rms": n_rms,
                        "max_rel": float(np.max(np.abs(dev)) / max(np.max(np.abs(osc)),
                                                                   1e-300)),
                        "rms_err": rms_e, "rms_ref_osc": d_osc, "rms_ref": d_rms,
                        "mean_ref": float(np.mean(ref)), "n_steps": int(ref.size),
                        "guard": sc.guard}
        worst, worst_rms = max(worst, n_osc), max(worst_rms, n_rms)
        if sc.guard:
            worst_guard = max(worst_guard, n_osc)
    P = bundle.aero.n_panels
    return {
        "my_nrmse": worst, "my_nrmse_rms": worst_rms, "guard_nrmse": worst_guard,
        "definition": "NRMSE of M_y^{W/B} = rms(M_y_hr - M_y_ref) / rms(M_y_ref - "
                      "mean(M_y_ref)) per run (nrmse_osc), worst over the runs; nrmse_rms "
                      "divides by rms(M_y_ref) instead",
        "n_panels": P if sample is None else int(sample.index.size), "n_panels_full": P,
        "area_coverage": _area_coverage(bundle, sample), "scenarios": per,
    }


# ============================================================================ build
@dataclass(frozen=True, eq=False)
class HyperReduction:
    """The chosen sample (None: full panel set) and its report: ``my_nrmse`` (worst-case
    M_y NRMSE of the chosen sample; when none was accepted, that of the best candidate,
    while ``sample`` is None and the full set is exact), ``accepted``, ``reason``,
    ``n_panels``, ``n_panels_full``, ``area_coverage``, ``candidates``, ``training`` and
    the per-scenario ``validation``."""

    sample: PanelSample | None
    report: dict = field(default_factory=dict)

    @property
    def my_nrmse(self) -> float:
        return float(self.report.get("my_nrmse", math.nan))

    @property
    def accepted(self) -> bool:
        return bool(self.report.get("accepted", False))


def build_hyperreduction(bundle, *, target_nrmse: float = 0.005, margin: float = 0.5,
                         tols=DEFAULT_TOLS, max_panels: int | None = None, seed: int = 0,
                         exact_rows: str = "facet", increments: float = 1.0,
                         snapshots: Snapshots | None = None, scenarios=None,
                         snapshot_kw: dict | None = None,
                         progress: bool = False) -> HyperReduction:
    """ECSW sample of the pressure loads, validated by marching.

    Training snapshots (:func:`collect_snapshots`, ``seed``) → scaled, compressed matrix
    (:func:`snapshot_matrix`) → greedy path (:func:`ecsw_path`) with one candidate per
    tolerance in ``tols``. Each candidate is marched on the held-out scenarios
    (:func:`validate`; the error does not fall steadily with the panel count, so every
    candidate is checked). Chosen: the smallest candidate with worst-case NRMSE ≤
    ``margin`` × ``target_nrmse``, else the smallest ≤ ``target_nrmse``; if none passes
    (or a candidate keeps every panel), the full set (``sample=None``) and a reason.
    ``progress``: progress bars (stderr) over the training runs, the reference marches
    and the candidates.
    """
    from tqdm.auto import tqdm

    t0 = time.perf_counter()
    if snapshots is None:
        snapshots = collect_snapshots(bundle, seed=seed, progress=progress,
                                      **(snapshot_kw or {}))
    t1 = time.perf_counter()
    R, _ = snapshot_matrix(bundle, snapshots, increments=increments)
    path = ecsw_path(R, tols=tols, max_panels=max_panels,
                     exact_rows=exactness_rows(bundle, exact_rows))
    t2 = time.perf_counter()
    refs = _references(bundle, validation_scenarios(bundle) if scenarios is None
                       else tuple(scenarios), progress=progress)
    P = bundle.aero.n_panels
    cands = []
    seen: dict[int, dict] = {}
    for pt in tqdm(path, disable=not progress, leave=False,
                   desc="panel sample: candidates marched"):
        key = pt.sample.index.size
        if key in seen and np.array_equal(seen[key]["index"], pt.sample.index):
            continue
        val = validate(bundle, pt.sample, references=refs)
        cand = {"tol": pt.tol, "train_residual": pt.residual, "n_panels": key,
                "my_nrmse": val["my_nrmse"], "my_nrmse_rms": val["my_nrmse_rms"],
                "guard_nrmse": val["guard_nrmse"], "area_coverage": val["area_coverage"],
                "index": pt.sample.index, "sample": pt.sample, "validation": val}
        seen[key] = cand
        cands.append(cand)
    t3 = time.perf_counter()
    usable = [c for c in cands if c["n_panels"] < P]
    chosen = None
    rule = None
    for limit, label in ((margin * target_nrmse, f"worst NRMSE <= {margin:g} x target"),
                         (target_nrmse, "worst NRMSE <= target (no candidate with margin)")):
        ok = [c for c in usable if c["my_nrmse"] <= limit]
        if ok:
            chosen = min(ok, key=lambda c: (c["n_panels"], c["my_nrmse"]))
            rule = label
            break
    training = {"n_snapshots": snapshots.n, "n_runs": len(snapshots.runs),
                "n_skipped": len(snapshots.skipped),
                "skipped": [f"M {r.mach:.2f} h {r.altitude:.0f} a "
                            f"{math.degrees(r.alpha):.2f} {r.fuselage}/{r.excitation}: {why}"
                            for r, why in snapshots.skipped],
                "seed": seed, "exact_rows": exact_rows, "increments": increments,
                "matrix_rows_compressed": int(R.shape[0]),
                "time_snapshots_s": t1 - t0, "time_select_s": t2 - t1,
                "time_validate_s": t3 - t2}
    cand_rows = [{k: v for k, v in c.items() if k not in ("index", "sample", "validation")}
                 for c in cands]
    rep: dict[str, Any] = {"version": VERSION, "target_nrmse": target_nrmse,
                           "margin": margin, "candidates": cand_rows, "training": training,
                           "n_panels_full": P}
    if chosen is None:
        best = min(cands, key=lambda c: c["my_nrmse"]) if cands else None
        why = ("no candidate reached the target" if best is None else
               f"no candidate with fewer than {P} panels reached worst NRMSE <= "
               f"{target_nrmse:g} (best {best['my_nrmse']:.3g} with {best['n_panels']} "
               "panels)")
        # my_nrmse: the error the hyper-reduction would have (best candidate), not the 0
        # of the full set that is used instead, so a report never reads as a perfect one
        rep.update({"accepted": False, "reason": why + "; using the full panel set",
                    "my_nrmse": math.inf if best is None else best["my_nrmse"],
                    "my_nrmse_rms": math.inf if best is None else best["my_nrmse_rms"],
                    "guard_nrmse": math.inf if best is None else best["guard_nrmse"],
                    "n_panels": P, "area_coverage": 1.0,
                    "best_candidate_panels": None if best is None else best["n_panels"]})
        return HyperReduction(None, rep)
    val = chosen["validation"]
    rep.update({"accepted": True, "reason": rule, "tol": chosen["tol"],
                "train_residual": chosen["train_residual"],
                "my_nrmse": val["my_nrmse"], "my_nrmse_rms": val["my_nrmse_rms"],
                "guard_nrmse": val["guard_nrmse"], "definition": val["definition"],
                "n_panels": chosen["n_panels"], "area_coverage": val["area_coverage"],
                "validation": val["scenarios"]})
    return HyperReduction(chosen["sample"], rep)


# ============================================================================ cache (I/O)
def _cache_path(bundle: Any, stem: str, version: str) -> Path:
    from hsv_gym.cache import CACHE_FORMAT, cache_dir

    name = getattr(bundle.cfg, "name", "cfg")
    return cache_dir() / f"{stem}_{name}_{bundle.config_hash}_{version}_c{CACHE_FORMAT}.npz"


def _cache_key(bundle: Any, version: str) -> dict[str, str]:
    """The config hash, the recipe version and the ROM's own fingerprint (its format and
    bases): a ROM rebuilt with another basis under the same config never reuses a
    sample trained on the old one."""
    from hsv_gym.rom.bundle import FORMAT_VERSION

    return {"config_hash": str(bundle.config_hash), "version": version,
            "rom_format": str(FORMAT_VERSION), "rom_fingerprint": bundle.fingerprint}


def load_or_build(bundle: Any, *, rebuild: bool = False, progress: bool = False,
                  **kw: Any) -> HyperReduction:
    """The cached :class:`HyperReduction` of a bundle (built by
    :func:`build_hyperreduction` with ``kw`` and saved on a miss; :mod:`hsv_gym.cache`:
    checksummed npz + manifest, built once across processes). The cache key is the
    bundle's config hash and :data:`VERSION`; pass ``rebuild=True`` after changing
    ``kw``. ``progress``: a line when the build starts, progress bars while it runs, and
    a line a minute while waiting for another process's build (stderr)."""
    from hsv_gym.cache import cached_build, stderr_line
    from hsv_gym.jsonutil import to_jsonable

    def build() -> HyperReduction:
        if progress:
            stderr_line("hsv_gym: building the hyper-reduced panel sample of this ROM once "
                        "(ECSW + marched validation; cached)")
        hr = build_hyperreduction(bundle, progress=progress, **kw)
        return HyperReduction(hr.sample, to_jsonable(hr.report))

    def encode(hr: HyperReduction) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        s = hr.sample
        arrays = {"index": np.zeros(0, np.int64) if s is None else s.index,
                  "weight": np.zeros(0) if s is None else s.weight}
        return arrays, {"report": hr.report}

    def decode(arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> HyperReduction:
        idx, w = arrays["index"], arrays["weight"]
        sample = PanelSample(idx.astype(np.int64), w.astype(float)) if idx.size else None
        return HyperReduction(sample, meta["report"])

    return cached_build(_cache_path(bundle, "hyperreduction", VERSION), kind="ecsw",
                        key=_cache_key(bundle, VERSION), build=build, encode=encode,
                        decode=decode, rebuild=rebuild,
                        announce=stderr_line if progress else None)


def report(bundle) -> dict:
    """The hyper-reduction report of a bundle (cached; built on the first call): keys
    ``my_nrmse`` (worst M_y NRMSE of the chosen sample; of the best rejected candidate
    when ``accepted`` is False and the full set is kept),
    ``accepted``, ``reason``, ``n_panels``, ``n_panels_full``, ``area_coverage``, …"""
    return dict(load_or_build(bundle).report)


# ---------------------------------------------------------------------------- heat flux
#: version of the DEIM flux-sample build (part of its cache key)
FLUX_VERSION = "deim-1"
#: accepted when the held-out pre-heat temperature error (max over nodes and time,
#: relative to the temperature rise) against the all-panel ROM stays below this
FLUX_GUARD = 0.01


def build_flux_sample(bundle, *, energy: float = 1 - 1e-10, n_train: int = 24,
                      n_heldout: int = 12, progress: bool = False) -> tuple[Any, dict]:
    """The DEIM sample of the thermal ROM's surface flux (:mod:`hsv_gym.thermal.deim`):
    trained on full-flux ROM pre-heats (``cfg.time.preheat`` s at ``preheat_dt``) of a
    Latin hypercube of ``n_train`` Table 3 cases (seed 11, not the POD snapshot design),
    checked on ``n_heldout`` other cases (seed 99) and the paper's case. Returns
    (sample or None, report); the sample is None when the held-out error exceeds
    :data:`FLUX_GUARD`. ``progress``: progress bars (stderr) over the marches."""
    from tqdm.auto import tqdm

    from hsv_gym.thermal.deim import build_flux_sample as build
    from hsv_gym.thermal.pod import paper_case, sample_envelope

    cfg = bundle.cfg
    th = bundle.thermal
    dur, dt = float(cfg.time.preheat), float(cfg.time.preheat_dt)
    t0 = time.perf_counter()
    sample = build(th, sample_envelope(cfg, n_train, seed=11), dur, dt, energy=energy,
                   every=2, progress=progress)
    errs = []
    rec = dt * max(1, int(round(dur / 40.0 / dt)))  # about 40 records, a multiple of dt
    for M, al, h, T0 in tqdm([*sample_envelope(cfg, n_heldout, seed=99), paper_case(cfg)],
                             disable=not progress, leave=False,
                             desc="DEIM flux sample: held-out pre-heats"):
        kw = dict(reconstruct=False, record_every=rec)
        full = th.march(float(T0), dur, dt, (M, h, al), **kw)
        red = th.march(float(T0), dur, dt, (M, h, al), flux_sample=sample, **kw)
        Tf, Tr = th.reconstruct(full.a), th.reconstruct(red.a)
        errs.append(float(np.max(np.abs(Tr - Tf)) / max(np.max(np.abs(Tf - T0)), 1e-9)))
    worst = max(errs)
    rep = {**sample.info, "heldout_max_rel_T_error": worst,
           "heldout_median_rel_T_error": float(np.median(errs)), "guard": FLUX_GUARD,
           "accepted": bool(worst <= FLUX_GUARD), "n_panels_full": int(th.P_r.shape[0]),
           "build_s": time.perf_counter() - t0}
    return (sample if rep["accepted"] else None), rep


def load_or_build_flux_sample(bundle: Any, *, rebuild: bool = False, progress: bool = False
                              ) -> tuple[Any, dict[str, Any]]:
    """The cached DEIM flux sample of a bundle (built and saved on a miss, as
    :func:`load_or_build`), or None when it did not pass its guard; returns (sample or
    None, report). ``progress``: as :func:`load_or_build`."""
    from hsv_gym.cache import cached_build, stderr_line
    from hsv_gym.jsonutil import to_jsonable
    from hsv_gym.thermal.deim import FluxSample

    def build() -> tuple[Any, dict[str, Any]]:
        if progress:
            stderr_line("hsv_gym: building the DEIM sample of this ROM's pre-heat flux once "
                        "(cached)")
        sample, rep = build_flux_sample(bundle, progress=progress)
        rep = to_jsonable(rep)
        return (None if sample is None else FluxSample(sample.index, sample.interp, rep)), rep

    def encode(res: tuple[Any, dict[str, Any]]
               ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        sample, rep = res
        arrays = {"index": np.zeros(0, np.int64) if sample is None else sample.index,
                  "interp": np.zeros((0, 0)) if sample is None else sample.interp}
        return arrays, {"report": rep}

    def decode(arrays: dict[str, np.ndarray], meta: dict[str, Any]
               ) -> tuple[Any, dict[str, Any]]:
        rep = meta["report"]
        if not arrays["index"].size:
            return None, rep
        return FluxSample(arrays["index"].astype(np.int64), arrays["interp"].astype(float),
                          rep), rep

    return cached_build(_cache_path(bundle, "fluxdeim", FLUX_VERSION), kind="fluxdeim",
                        key=_cache_key(bundle, FLUX_VERSION), build=build, encode=encode,
                        decode=decode, rebuild=rebuild,
                        announce=stderr_line if progress else None)
