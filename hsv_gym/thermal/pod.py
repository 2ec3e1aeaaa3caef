"""POD thermal reduced-order model (Sec. V, Fig. 12).

Pipeline (:func:`build_thermal_rom`)
    1. :func:`sample_envelope` — Latin hypercube over the Table 3 envelope
       (5 ≤ M ≤ 8, 0 ≤ α_net ≤ 4°, 25 ≤ h ≤ 45 km, 293 ≤ T0 ≤ 1500 K).
    2. :func:`collect_snapshots` — full-order runs from uniform T0 (in parallel processes),
       recorded every ``cfg.thermal.snapshot_dt``; the initial states are snapshots too.
    3. :func:`build_pod` — thin SVD of the mean-subtracted snapshot matrix (method of
       snapshots when n_dof > 2 n_snap). ``T_mean`` (the snapshot mean) is the paper's
       reference thermal state for the structural modes.
    4. :class:`ThermalROM` — Galerkin projection of ``C Ṫ + K T = B q`` on
       ``T ≈ T_mean + Ψ a``:  ``C_r ȧ + K_r a = B_r q − Ψᵀ K T_mean`` with
       ``C_r = ΨᵀCΨ``, ``K_r = ΨᵀKΨ``, ``B_r = ΨᵀB`` (Ψ has orthonormal columns).

The ROM is marched like the FOM (implicit, matrix inverted once per Δt; flux held over
each refresh interval and re-evaluated from the reconstructed **surface** temperature
``P_wall (T_mean + Ψ a)`` only, with ``P_wall Ψ`` precomputed: a refresh is
O(n_panels · n_modes)).

Accuracy note (paper config, held-out M 6.5/α_net 2°/h 35 km from 293 K, 400 s): the
L∞ error is governed by snapshot coverage of the laminar–turbulent transition zone, whose
chordwise position moves with M and h: 6–13 % with the paper's 10 runs (25–27 modes,
three LHS seeds), 1.3–2.1 % with 20 runs and 0.9–1.6 % with 40 runs (32 modes). Raise
``cfg.thermal.n_snapshot_runs`` for the paper's < 3 %.

Cold-start runs (``cfg.thermal.cold_start_runs``, :func:`cold_start_cases`): the envs
always pre-heat from 293 K, and the Latin hypercube's T0 ∈ [293, 1500] K misses the
cold-start corners of the flight box (a cold start at M 8 / 25 km / 4° ends hotter, one at
M 5 / 45 km / 0° colder than any LHS run), so the corners (and edge mid-points) of
(M, α_net, h) are run from 293 K as well.

No file I/O here: callers persist the ROM (it is a plain picklable object).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.stats import qmc

from hsv_gym._jit import guard_cache, njit
from hsv_gym.config import HsvConfig
from hsv_gym.flow_kernels import flux_from_constants
from hsv_gym.thermal.heating import SIGMA_SB, SurfaceFlow
from hsv_gym.thermal.model import (
    T_SANITY_MAX,
    T_SANITY_MIN,
    FlightSchedule,
    ThermalDivergenceError,
    ThermalHistory,
    ThermalModel,
    _n_steps,
    _steps,
    build_thermal_model,
)

guard_cache()  # stale numba caches of the compiled set are dropped first

__all__ = [
    "PODBasis",
    "ThermalROM",
    "sample_envelope",
    "cold_start_cases",
    "snapshot_cases",
    "collect_snapshots",
    "build_pod",
    "build_thermal_rom",
    "rom_check",
    "paper_case",
]

Array = NDArray[np.float64]


# --------------------------------------------------------------------------- sampling
def sample_envelope(cfg: HsvConfig, n: int, seed: int = 0) -> Array:
    """Latin-hypercube sample of the Table 3 envelope.

    Returns (n, 4) rows ``(mach, alpha_net [rad], altitude [m], T0 [K])``
    (``scipy.stats.qmc.LatinHypercube``, reproducible with ``seed``).
    """
    env = cfg.envelope
    lo = np.array([env.mach[0], env.alpha_net[0], env.altitude[0], env.initial_temperature[0]])
    hi = np.array([env.mach[1], env.alpha_net[1], env.altitude[1], env.initial_temperature[1]])
    u = qmc.LatinHypercube(d=4, seed=seed).random(int(n))
    return qmc.scale(u, lo, hi)


def cold_start_cases(cfg: HsvConfig, kind: str | None = None) -> Array:
    """Cold-start snapshot runs over the (M, α_net, h) box of Table 3, T0 = 293 K (the
    envs' pre-heat start; the envelope's lowest initial temperature where that is above
    293 K): ``"corners"`` the 8 corners, ``"corners_edges"`` those and the
    12 edge mid-points (20 runs), ``"none"`` none. Default kind:
    ``cfg.thermal.cold_start_runs``. Rows ``(mach, alpha_net [rad], altitude [m], T0)``.

    The box centre (the paper's condition, the held-out case of :func:`rom_check`) and
    the face centres are never members."""
    kind = cfg.thermal.cold_start_runs if kind is None else kind
    if kind == "none":
        return np.zeros((0, 4))
    if kind not in ("corners", "corners_edges"):
        raise ValueError(f"cold_start_runs = {kind!r}; allowed: 'none', 'corners', "
                         "'corners_edges'")
    env = cfg.envelope
    T0 = float(max(293.0, env.initial_temperature[0]))
    rows = []
    for i in (0, 1, 2):
        for j in (0, 1, 2):
            for k in (0, 1, 2):
                n_mid = (i == 1) + (j == 1) + (k == 1)
                if n_mid == 0 or (n_mid == 1 and kind == "corners_edges"):
                    rows.append([0.5 * i * (env.mach[1] - env.mach[0]) + env.mach[0],
                                 0.5 * j * (env.alpha_net[1] - env.alpha_net[0])
                                 + env.alpha_net[0],
                                 0.5 * k * (env.altitude[1] - env.altitude[0])
                                 + env.altitude[0], T0])
    return np.array(rows)


def snapshot_cases(cfg: HsvConfig, seed: int = 0) -> Array:
    """All snapshot runs of :func:`build_thermal_rom`: the ``n_snapshot_runs``
    Latin-hypercube cases (:func:`sample_envelope`) followed by the cold-start runs
    (:func:`cold_start_cases`)."""
    return np.concatenate([sample_envelope(cfg, cfg.thermal.n_snapshot_runs, seed),
                           cold_start_cases(cfg)], axis=0)


def paper_case(cfg: HsvConfig) -> tuple[float, float, float, float]:
    """The paper's condition from cfg.flight: (M, α_net = α + δ0, h, T0)."""
    f = cfg.flight
    return (f.mach, f.alpha + f.delta0, f.altitude, f.initial_temperature)


# ------------------------------------------------------------------------- snapshots
_WORKER_MODEL: ThermalModel | None = None


def _die_with_parent(parent_pid: int) -> None:
    """In a worker: ask the kernel for SIGTERM when the parent process dies (Linux
    ``prctl(PR_SET_PDEATHSIG)``), so a build killed with SIGKILL/SIGTERM leaves no worker
    running; elsewhere a no-op. Exits at once if the parent is already gone."""
    import os
    import signal
    import sys

    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(1)


def _init_worker(model: ThermalModel, parent_pid: int | None = None) -> None:
    global _WORKER_MODEL
    if parent_pid is not None:
        _die_with_parent(parent_pid)
    _WORKER_MODEL = model


def _terminate(ex: ProcessPoolExecutor) -> None:
    """Cancel the pending runs and terminate the worker processes of ``ex``."""
    procs = list(getattr(ex, "_processes", {}).values())
    ex.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    for proc in procs:
        proc.join(timeout=5)


def _run_case(model: ThermalModel | None, case: Sequence[float], duration: float, dt: float,
              record_every: float | None, refresh_dt: float | None) -> Array:
    m = _WORKER_MODEL if model is None else model
    assert m is not None
    M, alpha, h, T0 = (float(v) for v in case)
    hist = m.march(m.uniform(T0), duration, dt, (M, h, alpha), refresh_dt=refresh_dt,
                   record_every=record_every)
    return hist.T


def collect_snapshots(
    model: ThermalModel,
    cases: Array | Sequence[Sequence[float]],
    duration: float,
    dt: float,
    record_every: float | None,
    n_workers: int = 2,
    progress: bool = True,
    refresh_dt: float | None = None,
) -> Array:
    """Full-order runs for each case row ``(M, α_net, h, T0)`` → snapshots (n_dof, n_snap).

    Runs are distributed over ``n_workers`` processes (``ProcessPoolExecutor``; the model is
    sent once per worker); ``n_workers <= 1`` runs serially in-process. The workers end
    with the build: they are terminated when it raises or is interrupted, and (Linux) the
    kernel signals them when the building process dies, even by SIGKILL. Columns are ordered
    by case, then time (including the initial state of each run).
    """
    cases = np.atleast_2d(np.asarray(cases, dtype=float))
    results: list[Array | None] = [None] * len(cases)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(cases), desc="thermal snapshots", unit="run")
    try:
        if n_workers <= 1 or len(cases) == 1:
            for i, c in enumerate(cases):
                results[i] = _run_case(model, c, duration, dt, record_every, refresh_dt)
                if bar is not None:
                    bar.update(1)
        else:
            import os

            ex = ProcessPoolExecutor(max_workers=min(n_workers, len(cases)),
                                     initializer=_init_worker, initargs=(model, os.getpid()))
            try:
                futs = {ex.submit(_run_case, None, c, duration, dt, record_every, refresh_dt): i
                        for i, c in enumerate(cases)}
                for f in as_completed(futs):
                    results[futs[f]] = f.result()
                    if bar is not None:
                        bar.update(1)
            except BaseException:
                # interrupted (KeyboardInterrupt, SIGTERM turned into an exception) or a
                # failed run: stop the workers now rather than after their current runs
                _terminate(ex)
                raise
            ex.shutdown(wait=True)
    finally:
        if bar is not None:
            bar.close()
    return np.concatenate([r.T for r in results if r is not None], axis=1)


# ------------------------------------------------------------------------------- POD
@dataclass(frozen=True, eq=False)
class PODBasis:
    """POD basis: ``modes`` (n_dof, r) orthonormal columns, ``T_mean`` (n_dof,) snapshot mean,
    ``singular_values`` (all, descending), ``energy`` captured by the r modes."""

    modes: Array
    T_mean: Array
    singular_values: Array
    energy: float

    @property
    def n_modes(self) -> int:
        return int(self.modes.shape[1])

    def truncate(self, r: int) -> PODBasis:
        s2 = self.singular_values**2
        e = float(s2[:r].sum() / s2.sum()) if s2.sum() > 0 else 1.0
        return PODBasis(self.modes[:, :r].copy(), self.T_mean, self.singular_values, e)


def build_pod(snapshots: Array, energy: float = 0.999999, max_modes: int = 32) -> PODBasis:
    """POD of ``snapshots`` (n_dof, n_snap) about their mean.

    Keeps the fewest modes whose cumulative σ² fraction reaches ``energy``, at most
    ``max_modes`` (and at most the numerical rank). Tall matrices (n_dof > 2 n_snap) use
    the method of snapshots (eigen-decomposition of XᵀX, Sirovich 1987) followed by a QR
    re-orthonormalisation; otherwise a thin SVD.
    """
    X = np.asarray(snapshots, dtype=float)
    if X.ndim != 2 or X.shape[1] < 2:
        raise ValueError(f"snapshots must be (n_dof, n_snap >= 2); got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("snapshots contain non-finite values")
    T_mean = X.mean(axis=1)
    Xc = X - T_mean[:, None]
    n_dof, n_snap = Xc.shape
    if n_dof > 2 * n_snap:
        lam, V = np.linalg.eigh(Xc.T @ Xc)
        order = np.argsort(lam)[::-1]
        lam, V = np.maximum(lam[order], 0.0), V[:, order]
        s = np.sqrt(lam)
        U_all, s_all = None, s
    else:
        U_all, s_all, _ = np.linalg.svd(Xc, full_matrices=False)
        V = None
    s2 = s_all**2
    total = s2.sum()
    tol = s_all[0] * max(n_dof, n_snap) * 1e-13 if s_all.size and s_all[0] > 0 else 0.0
    rank = int(np.count_nonzero(s_all > max(tol, 1e-300)))
    if rank == 0:
        raise ValueError("snapshots are all equal; POD basis is empty")
    cum = np.cumsum(s2) / total
    r = int(np.searchsorted(cum, energy) + 1)
    r = max(1, min(r, int(max_modes), rank))
    if U_all is None:
        assert V is not None
        Psi = Xc @ (V[:, :r] / s_all[:r])
        Psi, R = np.linalg.qr(Psi)
        Psi *= np.sign(np.diag(R))[None, :]
    else:
        Psi = U_all[:, :r]
    return PODBasis(modes=np.ascontiguousarray(Psi), T_mean=T_mean, singular_values=s_all,
                    energy=float(cum[r - 1]))


# ------------------------------------------------------------------------------- ROM
class ThermalROM:
    """Galerkin POD ROM of the thermal model. State: POD coordinates ``a`` (n_modes,).

    Build with :meth:`from_model`. The full-order operators are not kept, only the
    projected ones, Ψ (for full-field reconstruction) and the projected output maps.
    """

    def __init__(self, model: ThermalModel, basis: PODBasis):
        Psi, Tm = basis.modes, basis.T_mean
        self.basis = basis
        self.Psi = Psi
        self.T_mean = Tm
        self.surface: SurfaceFlow = model.surface
        self.refresh_dt = model.refresh_dt
        self.n_dof = model.n_dof
        self.C_r = Psi.T @ (model.C[:, None] * Psi)
        self.K_r = Psi.T @ (model.K @ Psi)
        self.K_r = 0.5 * (self.K_r + self.K_r.T)
        self.B_r = np.asarray((model.B.T @ Psi).T)  # (r, n_panels)
        self.f0 = -(Psi.T @ (model.K @ Tm))
        self.P_r = np.asarray(model.P_wall @ Psi)  # (n_panels, r)
        self.Tw_mean = model.P_wall @ Tm
        self.Ls_r = np.asarray(model.L_shield @ Psi)
        self.Ls_mean = model.L_shield @ Tm
        self.Lk_r = np.asarray(model.L_skin @ Psi)
        self.Lk_mean = model.L_skin @ Tm
        self.E_r = model.C @ Psi
        self.E_mean = float(model.C @ Tm)
        self._ops: dict = {}

    @classmethod
    def from_model(cls, model: ThermalModel, basis: PODBasis) -> ThermalROM:
        return cls(model, basis)

    @property
    def n_modes(self) -> int:
        return int(self.Psi.shape[1])

    # ---- maps -------------------------------------------------------------------------
    def project(self, T: Array | float) -> Array:
        """POD coordinates of a full field (or a uniform temperature): Ψᵀ(T − T_mean)."""
        T = np.full(self.n_dof, float(T)) if np.ndim(T) == 0 else np.asarray(T, float)
        return self.Psi.T @ (T - self.T_mean)

    def reconstruct(self, a: Array) -> Array:
        """Full nodal temperatures T_mean + Ψ a; ``a`` may be (r,) or (n, r)."""
        a = np.asarray(a, float)
        return self.T_mean + a @ self.Psi.T if a.ndim == 2 else self.T_mean + self.Psi @ a

    def surface_temperature(self, a: Array) -> Array:
        """Wall (outer shield) temperature per panel [K], O(n_panels · n_modes)."""
        return self.Tw_mean + self.P_r @ a

    def layer_temperatures(self, a: Array) -> dict[str, Array]:
        """Thickness-averaged shield/skin temperature at every structural node [K]."""
        return {"shield": self.Ls_mean + self.Ls_r @ a, "skin": self.Lk_mean + self.Lk_r @ a}

    def energy(self, a: Array) -> float:
        return self.E_mean + float(self.E_r @ a)

    # ---- time marching ----------------------------------------------------------------
    def step_operators(self, dt: float, theta: float) -> tuple[Array, Array]:
        """(G, H) of the θ-scheme step a⁺ = G a + H (B q + f₀) over ``dt`` [s] (memoised):
        H = (C/dt + θK)⁻¹, G = H (C/dt − (1−θ)K); θ = 1 backward Euler."""
        key = (float(dt), float(theta))
        ops = self._ops.get(key)
        if ops is None:
            A = self.C_r / dt + theta * self.K_r
            H = np.linalg.inv(A)
            G = H @ (self.C_r / dt - (1.0 - theta) * self.K_r)
            ops = (G, H)
            self._ops[key] = ops
        return ops

    def advance(self, a: Array, q_panels: Array, dt: float, n_steps: int = 1,
                scheme: str = "backward_euler") -> Array:
        """Advance ``n_steps`` steps of ``dt`` with a held panel flux ``q_panels`` [W/m²]."""
        theta = 1.0 if scheme == "backward_euler" else 0.5
        G, H = self.step_operators(dt, theta)
        g = H @ (self.B_r @ q_panels + self.f0)
        for _ in range(int(n_steps)):
            a = G @ a + g
        return a

    def march(
        self,
        T0: Array | float,
        duration: float,
        dt: float,
        flight: tuple[float, float, float] | Callable[[float], tuple[float, float, float]],
        refresh_dt: float | None = None,
        record_every: float | None = None,
        scheme: str = "backward_euler",
        reconstruct: bool = True,
        flux_sample=None,
    ) -> ThermalHistory:
        """Same as :meth:`ThermalModel.march`; ``T0`` is a full field, a scalar (uniform) or
        — if of length n_modes — POD coordinates. ``history.a`` holds the coordinates;
        ``history.T`` the reconstructed fields (empty (0, n_dof) if ``reconstruct=False``).
        ``flux_sample``: a :class:`~hsv_gym.thermal.deim.FluxSample` to evaluate the
        flux at its sampled panels only (DEIM), None for all panels."""
        w0 = time.perf_counter()
        theta = {"backward_euler": 1.0, "crank_nicolson": 0.5}.get(scheme)
        if theta is None:
            raise ValueError(f"scheme = {scheme!r}; use 'backward_euler' or 'crank_nicolson'")
        if np.ndim(T0) == 1 and np.size(T0) == self.n_modes and self.n_modes != self.n_dof:
            a = np.array(T0, dtype=float)
        else:
            a = self.project(T0)
        n = _n_steps(duration, dt)
        n_ref = _steps(duration, dt, self.refresh_dt if refresh_dt is None else refresh_dt,
                       "refresh_dt")
        n_rec = _steps(duration, dt, record_every, "record_every")
        G, H = self.step_operators(dt, theta)
        HB = np.ascontiguousarray(H @ self.B_r)
        Hf = H @ self.f0
        sched = FlightSchedule(self.surface, flight)
        # the edge states of every refresh (one table entry per distinct flight condition)
        n_refresh = (n + n_ref - 1) // n_ref
        preps: list = []
        eidx = np.zeros(n_refresh, dtype=np.int64)
        for j in range(n_refresh if callable(flight) else 1):
            prep = sched.at(j * n_ref * dt)
            if not preps or prep is not preps[-1]:
                preps.append(prep)
            eidx[j] = len(preps) - 1
        consts = np.stack([p.constants for p in preps])
        srf = self.surface
        P_r, Tw_mean, area = self.P_r, self.Tw_mean, np.asarray(srf.area, dtype=float)
        if flux_sample is not None:  # DEIM: the flux at the sampled panels only
            idx, Q = flux_sample.index, flux_sample.interp
            consts, P_r, Tw_mean = consts[:, idx], P_r[idx], Tw_mean[idx]
            HB, area = HB @ Q, area @ Q
        c = np.ascontiguousarray
        n_out = 1 + sum(1 for j in range(1, n + 1) if j % n_rec == 0 or j == n)
        A = np.empty((n_out, a.size))
        A[0] = a
        ts = np.array([0.0] + [j * dt for j in range(1, n + 1) if j % n_rec == 0 or j == n])
        info = np.zeros(4)
        _march_kernel(c(G), c(HB), Hf, c(P_r), c(Tw_mean), c(consts), eidx,
                      float(srf.emissivity * SIGMA_SB), c(area), a.copy(), n, n_ref, n_rec,
                      dt, T_SANITY_MIN, T_SANITY_MAX, A, info)
        if info[0] >= 0:
            raise ThermalDivergenceError(
                f"thermal ROM diverged at t = {info[0] * dt:.4g} s: wall T in [{info[1]:.6g}, "
                f"{info[2]:.6g}] K outside [{T_SANITY_MIN}, {T_SANITY_MAX}] K or non-finite; "
                "reduce dt/refresh_dt or use more POD modes")
        q_in = float(info[3])
        if not np.all(np.isfinite(A)):
            raise ThermalDivergenceError("thermal ROM produced non-finite coordinates")
        wall = time.perf_counter() - w0
        T = self.reconstruct(A) if reconstruct else np.empty((0, self.n_dof))
        return ThermalHistory(t=ts, T=T, heat_input=q_in, a=A, wall_time_s=wall)


@njit(cache=True, fastmath={"contract", "reassoc", "arcp", "nsz"})
def _march_kernel(G, HB, Hf, P_r, Tw_mean, consts, eidx, eps_sigma, area, a, n, n_ref,
                  n_rec, dt, T_lo, T_hi, A, info):
    """The POD ROM march of :meth:`ThermalROM.march` in compiled code: every ``n_ref``
    steps the wall temperature T_w = T̄_w + P_r a, the Eckert flux q(T_w) from the
    refresh's panel constants (:func:`hsv_gym.flow_kernels.flux_from_constants`) and the
    held increment g = H (B q + f₀); every step a ← G a + g; records every ``n_rec`` steps
    and at the end into A[1:]. info = (step of a sanity failure or −1, its min/max wall T,
    heat input). The panel operators (P_r, T̄_w, constants; HB and the areas as row
    vectors against q) are those of all panels or of a DEIM sample (the flux at the
    sampled panels, HB and the areas multiplied by the interpolation matrix)."""
    r = a.shape[0]
    P = Tw_mean.shape[0]
    Tw = np.empty(P)
    q = np.empty(P)
    tau = np.empty(P)
    g = Hf.copy()
    a_new = np.empty(r)
    Q = 0.0
    q_in = 0.0
    rec = 1
    info[0] = -1.0
    for i in range(n):
        if i % n_ref == 0:
            lo = np.inf
            hi = -np.inf
            bad = False
            for p in range(P):
                acc = Tw_mean[p]
                for k in range(r):
                    acc += P_r[p, k] * a[k]
                Tw[p] = acc
                if not np.isfinite(acc):
                    bad = True
                lo = min(lo, acc)
                hi = max(hi, acc)
            if bad or hi > T_hi or lo < T_lo:
                info[0] = i
                info[1] = lo
                info[2] = hi
                return
            e = eidx[i // n_ref]
            flux_from_constants(consts[e], Tw, eps_sigma, q, tau)
            for k in range(r):
                acc = 0.0
                for p in range(P):
                    acc += HB[k, p] * q[p]
                g[k] = acc + Hf[k]
            Q = 0.0
            for p in range(P):
                Q += area[p] * q[p]
        for k in range(r):
            acc = 0.0
            for l in range(r):
                acc += G[k, l] * a[l]
            a_new[k] = acc + g[k]
        for k in range(r):
            a[k] = a_new[k]
        q_in += Q * dt
        if (i + 1) % n_rec == 0 or i + 1 == n:
            for k in range(r):
                A[rec, k] = a[k]
            rec += 1
    info[3] = q_in


# -------------------------------------------------------------------------- pipeline
def build_thermal_rom(
    cfg: HsvConfig,
    progress: bool = True,
    *,
    model: ThermalModel | None = None,
    n_workers: int = 2,
    seed: int = 0,
    dt: float | None = None,
) -> tuple[ThermalROM, dict]:
    """Snapshots over the envelope → POD → Galerkin ROM.

    Runs ``cfg.thermal.n_snapshot_runs`` LHS cases and the ``cold_start_runs`` (293 K
    corners / edges of the flight box, :func:`snapshot_cases`) of ``snapshot_duration`` s
    from uniform T0, time step ``dt`` (default ``cfg.time.preheat_dt``), flux refresh
    ``cfg.time.dt_at`` (every step when dt_at ≤ dt), snapshots every ``snapshot_dt``.

    Returns (rom, info) with info keys ``n_snapshots, n_modes, build_time_s, energy,
    cases, singular_values``.
    """
    t0 = time.perf_counter()
    th = cfg.thermal
    if model is None:
        model = build_thermal_model(cfg)
    dt = cfg.time.preheat_dt if dt is None else dt
    cases = snapshot_cases(cfg, seed)
    X = collect_snapshots(model, cases, th.snapshot_duration, dt, th.snapshot_dt,
                          n_workers=n_workers, progress=progress)
    basis = build_pod(X, th.pod_energy, th.max_pod_modes)
    rom = ThermalROM(model, basis)
    info = {
        "n_snapshots": int(X.shape[1]),
        "n_modes": rom.n_modes,
        "build_time_s": time.perf_counter() - t0,
        "energy": basis.energy,
        "cases": cases,
        "singular_values": basis.singular_values,
    }
    return rom, info


def rom_check(
    cfg: HsvConfig,
    rom: ThermalROM,
    case: Sequence[float] | None = None,
    *,
    model: ThermalModel | None = None,
    duration: float | None = None,
    dt: float | None = None,
    record_every: float | None = None,
    flux_sample=None,
) -> dict:
    """Compare the ROM with the FOM for a held-out case ``(M, α_net, h, T0)``; with a
    DEIM ``flux_sample`` also the ROM that evaluates the flux at its panels only
    (``linf_error_deim``, ``speedup_deim``).

    Default case: the paper's condition (M 6.5, α_net 2°, h 35 km, T0 293 K) — not a
    member of the LHS snapshot set. Both models run ``duration`` (default
    ``snapshot_duration``) with the same dt (default ``preheat_dt``), refresh and records
    (default ``snapshot_dt``).

    ``linf_error`` = max over time and nodes |T_rom − T_full| / max over nodes and time of
    |T_full − T0|; ``speedup`` = FOM wall time / ROM wall time (ROM time: marching in POD
    coordinates, without the full-field reconstruction used for the error).
    """
    th = cfg.thermal
    if model is None:
        model = build_thermal_model(cfg)
    case = paper_case(cfg) if case is None else tuple(float(v) for v in case)
    M, alpha, h, T0 = case
    duration = th.snapshot_duration if duration is None else duration
    dt = cfg.time.preheat_dt if dt is None else dt
    record_every = th.snapshot_dt if record_every is None else record_every
    flight = (M, h, alpha)
    full = model.march(model.uniform(T0), duration, dt, flight, record_every=record_every)
    rom.march(T0, dt, dt, flight, reconstruct=False)  # compile/load the kernel: untimed
    red = rom.march(T0, duration, dt, flight, record_every=record_every, reconstruct=False)
    T_rom = rom.reconstruct(red.a)
    scale = float(np.max(np.abs(full.T - T0)))
    err = np.abs(T_rom - full.T)
    out = {
        "n_modes": rom.n_modes,
        "linf_error": float(err.max() / max(scale, 1e-12)),
        "linf_error_K": float(err.max()),
        "speedup": full.wall_time_s / max(red.wall_time_s, 1e-12),
        "fom_wall_s": full.wall_time_s,
        "rom_wall_s": red.wall_time_s,
        "case": case,
    }
    if flux_sample is not None:  # the production ROM: DEIM flux at the sampled panels
        rom.march(T0, dt, dt, flight, reconstruct=False, flux_sample=flux_sample)
        dm = rom.march(T0, duration, dt, flight, record_every=record_every,
                       reconstruct=False, flux_sample=flux_sample)
        err_d = np.abs(rom.reconstruct(dm.a) - full.T)
        out.update({"linf_error_deim": float(err_d.max() / max(scale, 1e-12)),
                    "speedup_deim": full.wall_time_s / max(dm.wall_time_s, 1e-12),
                    "rom_deim_wall_s": dm.wall_time_s,
                    "deim_points": flux_sample.n_points,
                    "n_panels": int(rom.P_r.shape[0])})
    return out
