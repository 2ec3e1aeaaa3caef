"""Immutable operator sets of the compiled step (the MuJoCo ``mjModel`` of hsv_gym).

An :class:`Operators` holds everything a step reads but never writes, packed into one
float64 and one int64 buffer (:mod:`hsv_gym.dynamics.layout`): actuator ZOH matrices,
the piston-theory panel maps, the friction maps, the reduced structural coupling and
force-summation interface operators (E3: at T_ref), the thermal ROM step and heating geometry,
the kriging surrogate, the temperature-maxima fields and the probe rows, plus the
integer settings (fuselage model, CS model, refresh mode).

The reference and production configurations are different operator sets for the same
kernels: :func:`build_operators` with ``panels=None`` uses every aerodynamic panel;
with a :class:`PanelSample` (a hyper-reduced subset with weights, see
:mod:`hsv_gym.hyperreduction`) the pressure sum runs over the sample only.

Interface coordinates: the reduced operators couple the surface to the constraint
coordinates q = (q_1 … q_nq, δ) (``C_q`` (m, nq + 1), ``A_qq``/``A_wq`` (2, nq + 1)); ``nq``
(``dims["nq"]``, the number the fuselage drives, heave z today) is read from the bundle's
``C_q``. The fuselage mode is a :class:`~hsv_gym.dynamics.modes.FuselageMode` in
``dims["fus_mode"]``. Adding a mode: a member of that enum, its ``drive_<name>`` kernel
and dispatch branch in :mod:`hsv_gym.dynamics.kernels` (``substep_member``), and here the
operator fields it needs plus a check of what it supports (as for the spring below: the
fuselage mass and spring are the heave's, nq = 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hsv_gym.dynamics import layout as L
from hsv_gym.dynamics.actuator import Actuator
from hsv_gym.dynamics.modes import FUSELAGE_MODES, FuselageMode

__all__ = ["Operators", "PanelSample", "build_operators", "FUSELAGE_MODES",
           "FuselageMode", "REFRESH_MODES"]

#: 0 frozen thermal state; 1 E3 refresh in compiled code (kriging); 2 refreshed by the
#: caller between kernel calls (E2: exact assembly at full order)
REFRESH_MODES = {"frozen": 0, "kriging": 1, "external": 2}
#: capacity of the per-field candidate sets of the running temperature maxima
MAX_CANDIDATES = 64
#: band below an anchor maximum whose nodes stay candidates [K] (2 ρ c_max)
MAXIMA_MARGIN = 4.0


@dataclass(frozen=True)
class PanelSample:
    """A weighted subset of the aerodynamic panels: ``index`` (n,) panel ids, ``weight``
    (n,) > 0 multiplying each panel's area in the pressure sums."""

    index: np.ndarray
    weight: np.ndarray

    def __post_init__(self) -> None:
        idx = np.asarray(self.index)
        w = np.asarray(self.weight, dtype=float)
        if idx.ndim != 1 or idx.shape != w.shape or idx.size == 0:
            raise ValueError("PanelSample: index and weight must be equal-length 1-D arrays")
        if not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ValueError("PanelSample: weights must be finite and > 0")


@dataclass(frozen=True, eq=False)
class Operators:
    """Packed operators: ``W`` (float64), ``WI`` (int64) with their layouts, ``dims``."""

    W: np.ndarray
    WI: np.ndarray
    w_layout: L.Layout
    wi_layout: L.Layout
    dims: dict[str, int]
    state_layout: L.Layout = field(init=False)
    state_int_layout: L.Layout = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "state_layout", L.Layout(L.STATE_FIELDS, self.dims))
        object.__setattr__(self, "state_int_layout", L.Layout(L.STATE_INT_FIELDS, self.dims))
        self.W.setflags(write=False)
        self.WI.setflags(write=False)

    def view(self, name: str) -> np.ndarray:
        """Named read-only view of a float operator (e.g. ``"QxT"``)."""
        return self.w_layout.view(self.W, name)

    def offsets(self, env_layout: L.Layout | None = None) -> np.ndarray:
        """The one offsets array the kernels take (segments SEG_W … SEG_E; SEG_E: the
        caller's extra layout ``env_layout``, empty without one)."""
        env = (env_layout.offsets if env_layout is not None
               else np.zeros(1, dtype=np.int64))
        return np.concatenate([self.w_layout.offsets, self.wi_layout.offsets,
                               self.state_layout.offsets, self.state_int_layout.offsets,
                               env]).astype(np.int64)

    def with_structure(self, ops) -> Operators:
        """A copy with the reduced right-hand-side operators of ``ops`` (E2: taken at the
        actual thermal state)."""
        W = self.W.copy()
        for name in ("C_q", "A_qq", "A_qd", "A_wq", "A_wd"):
            W[self.w_layout.slice(name)] = np.asarray(getattr(ops, name), float).reshape(-1)
        return Operators(W, self.WI.copy(), self.w_layout, self.wi_layout, dict(self.dims))


def _panel_block(aero, sample: PanelSample | None) -> dict[str, np.ndarray]:
    a = aero
    idx = np.arange(a.n_panels) if sample is None else np.asarray(sample.index, np.int64)
    w = np.ones(idx.size) if sample is None else np.asarray(sample.weight, float)
    Qx = a.t[:, 0:1] * a.Psi_rot + a.b[:, 0:1] * a.Psi_b
    Qz = a.t[:, 2:3] * a.Psi_rot + a.b[:, 2:3] * a.Psi_b
    return {"pan": np.vstack([a.n0[idx, 0], a.n0[idx, 2], a.area[idx] * w, a.arm[idx]]),
            "QxT": Qx[idx].T, "QzT": Qz[idx].T, "PdT": a.Psi_d[idx].T,
            "RigT": a.Rig[idx].T}


def _interface_size(ops, m: int, mode: FuselageMode) -> int:
    """nq, the interface coordinates the fuselage drives, from the reduced operators'
    shapes (C_q is (m, nq + 1): the driven coordinates, then δ), checked against what the
    drive of ``mode`` supports."""
    C_q = np.asarray(ops.C_q)
    if C_q.ndim != 2 or C_q.shape[0] != m or C_q.shape[1] < 2:
        raise ValueError(f"C_q has shape {C_q.shape}; expected ({m}, nq + 1), nq >= 1")
    nq = int(C_q.shape[1]) - 1
    for name in ("A_qq", "A_wq"):
        if np.asarray(getattr(ops, name)).shape != (2, nq + 1):
            raise ValueError(f"{name} has shape {np.asarray(getattr(ops, name)).shape}; "
                             f"expected (2, {nq + 1}) (C_q drives nq = {nq})")
    if nq > 2:
        raise ValueError(f"nq = {nq} driven interface coordinates; the interface loads are "
                         "the two resultants (F_z, M_y), one per driven coordinate: nq <= 2")
    if mode == FuselageMode.SPRING and nq != 1:
        raise ValueError(f"the spring fuselage drives the heave only (fus_mass, "
                         f"fus_stiffness are scalars); nq = {nq}")
    return nq


def build_operators(bundle, *, fuselage: str = "spring", cs_model: str = "rom",
                    refresh: str = "kriging", aero: bool = True, thermal: bool = True,
                    coupling_tol: float | None = None, coupling_max_iter: int | None = None,
                    panels: PanelSample | None = None, structure_ops=None) -> Operators:
    """The operator set of a :class:`~hsv_gym.rom.bundle.RomBundle`.

    fuselage: "spring" | "rigid" | "prescribed"; cs_model: "rom" (dynamic, Eqs. 21-24)
    or "static" (Eqs. 34-35); refresh: "kriging" | "external" | "frozen"; panels: a
    hyper-reduced sample of the aerodynamic panels (None = all); structure_ops: reduced
    operators to use instead of the bundle's reference ones (E2).
    """
    from hsv_gym.aero.piston import piston_coefficients
    from hsv_gym.rom.bundle import _packed_symmetric_index
    from hsv_gym.thermal.heating import SIGMA_SB

    if fuselage not in FUSELAGE_MODES:
        raise ValueError(f"fuselage = {fuselage!r}; allowed: {list(FUSELAGE_MODES)}")
    mode = FUSELAGE_MODES[fuselage]
    if cs_model not in ("rom", "static"):
        raise ValueError(f"cs_model = {cs_model!r}; allowed: 'rom', 'static'")
    if refresh not in REFRESH_MODES:
        raise ValueError(f"refresh = {refresh!r}; allowed: {list(REFRESH_MODES)}")
    cfg = bundle.cfg
    t = cfg.time
    dt = float(t.dt_ae)
    n_ht = int(round(t.dt_ht / t.dt_ae))
    n_at = int(round(t.dt_at / t.dt_ae))
    th = bundle.thermal
    surf = th.surface
    A = bundle.aero
    m = bundle.n_modes
    r = th.n_modes
    P = A.n_panels
    if surf.n_panels != P:
        raise ValueError(f"heating panels ({surf.n_panels}) and aerodynamic panels ({P}) "
                         "must be the same skin quads")
    rep, inv, front, partner = surf.facets
    gp = bundle.surrogate.gp
    sur = bundle.surrogate
    K = int(sur.y_ref.size)
    max_fields = [(th.T_mean, th.Psi), (th.Lk_mean, th.Lk_r), (th.Ls_mean, th.Ls_r)]
    max_mean = np.concatenate([np.asarray(mu, float) for mu, _ in max_fields])
    max_R = np.concatenate([np.asarray(R, float) for _, R in max_fields])
    sizes = [np.asarray(mu).size for mu, _ in max_fields]
    c_max = float(np.max(np.linalg.norm(max_R, axis=1)))
    rho = np.inf if c_max == 0.0 else MAXIMA_MARGIN / (2.0 * c_max)
    probes = list(bundle.UG_ref_probe.values())
    if len(probes) != 3:
        raise ValueError(f"the operator set expects 3 probe nodes, the bundle has "
                         f"{len(probes)}")
    block = _panel_block(A, panels)
    Pa = int(block["pan"].shape[1])
    ops = bundle.ops_ref if structure_ops is None else structure_ops
    nq = _interface_size(ops, m, mode)
    dims = {"m": m, "r": r, "P": P, "Pa": Pa, "G": int(rep.size), "nk": int(gp.X.shape[0]),
            "dk": int(gp.X.shape[1]), "K": K, "nt": int(max_mean.size), "F": 3,
            "Wc": MAX_CANDIDATES, "n_at": n_at, "n_ht": n_ht,
            "max_iter": int(cfg.coupling.max_iter if coupling_max_iter is None
                            else coupling_max_iter),
            "fus_mode": int(mode), "static": int(cs_model == "static"),
            "aero_on": int(bool(aero)), "thermal_on": int(bool(thermal)),
            "refresh_mode": REFRESH_MODES[refresh] if thermal else 0,
            "damped": int(cfg.rom.structural_damping > 0), "J": n_at // n_ht + 1,
            "nq": nq, "nq1": nq + 1, "ns": L.N_SCALARS}
    act = Actuator.from_config(cfg.actuator, dt)
    G_th, H_th = th.step_operators(dt * n_ht, 1.0)
    # powers of the thermal step for the lazy march between refreshes (kernels.
    # thermal_catch_up): a after j steps = G^j a + (Σ_{i<j} G^i) g_th, j = 0 … n_at/n_ht
    J = n_at // n_ht + 1
    r_ = G_th.shape[0]
    G_pow, S_pow = np.empty((J, r_, r_)), np.empty((J, r_, r_))
    G_pow[0], S_pow[0] = np.eye(r_), 0.0
    for j in range(1, J):
        G_pow[j] = G_th @ G_pow[j - 1]
        S_pow[j] = S_pow[j - 1] + G_pow[j - 1]
    scal = np.zeros(L.N_SCALARS)
    scal[L.S_DT] = dt
    scal[L.S_GAMMA], scal[L.S_PC2], scal[L.S_PC3] = piston_coefficients(A.gamma)
    scal[L.S_GRAVITY] = cfg.fuselage.gravity
    scal[L.S_TOL] = cfg.coupling.tol if coupling_tol is None else coupling_tol
    scal[L.S_ZETA] = cfg.rom.structural_damping
    scal[L.S_DLIM] = min(act.delta_limit, 1e300)
    scal[L.S_RLIM] = min(act.rate_limit, 1e300)
    scal[[L.S_AD00, L.S_AD01, L.S_AD10, L.S_AD11]] = act.Ad.reshape(-1)
    scal[[L.S_BD0, L.S_BD1]] = act.Bd
    scal[L.S_EPS_SIGMA] = surf.emissivity * SIGMA_SB
    scal[L.S_TR_RE] = surf.transition_reynolds
    scal[L.S_TR_RATIO] = surf.transition_ratio
    scal[L.S_KR_AMP] = gp.amplitude
    scal[L.S_MAX_MARGIN] = MAXIMA_MARGIN
    scal[L.S_MAX_RHO] = min(rho, 1e300)
    values = {
        "scalars": scal, **block,
        "PtauT": A.P_tau.T, "RtauT": A.R_tau.T,
        "C_q": ops.C_q, "A_qq": ops.A_qq, "A_qd": ops.A_qd, "A_wq": ops.A_wq,
        "A_wd": ops.A_wd,
        "G_pow": G_pow, "S_pow": S_pow, "HB": H_th @ th.B_r, "Hf": H_th @ th.f0, "P_r": th.P_r,
        "Tw_mean": th.Tw_mean, "x_run": surf.x_run, "facet_n": surf.normal[rep],
        "kr_X": gp.X, "kr_alpha": gp.alpha, "kr_ls": gp.length_scales, "kr_lo": gp.x_lo,
        "kr_hi": gp.x_hi, "kr_ymean": gp.y_mean, "kr_ystd": gp.y_std, "kr_yref": sur.y_ref,
        "kr_S": sur.S,
        "max_mean": max_mean, "max_R": max_R,
        "probe_phi": np.array([p[0] for p in probes]),
    }
    wl = L.Layout(L.OPS_FIELDS, dims)
    wil = L.Layout(L.OPS_INT_FIELDS, dims)
    ivalues = {"dims": np.array([dims[n] for n in L.DIM_NAMES]), "facet_inv": inv,
               "facet_partner": partner, "facet_front": front.astype(np.int64),
               "kr_index": _packed_symmetric_index(m).reshape(m, m),
               "max_bounds": np.concatenate([[0], np.cumsum(sizes)])}
    return Operators(wl.pack(values), wil.pack(ivalues, dtype=np.int64), wl, wil, dims)
