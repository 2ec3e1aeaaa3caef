"""Arena layouts of the production step: named fields packed into a few flat arrays.

The compiled control step (:mod:`hsv_gym.dynamics.step`) takes a handful of arrays, not
dozens: every array argument costs numba ~0.2 µs of dispatch, which at 60 arguments is
more than a whole HalfCheetah step. As in MuJoCo's ``mjData``, the mutable per-member
state lives in one float64 arena (N, S) and one int64 arena (N, S_i), each member's row
contiguous; the immutable operators in one float64 and one int64 buffer. A
:class:`Layout` maps field names to column offsets; the kernels read the same offsets
through the integer constants of this module (``F_*``, ``W_*``, ``I_*``), which numba
folds at compile time.

Field shapes are written in the dimension symbols ``m`` (Ritz coordinates), ``nq``
(interface coordinates driven by the fuselage: heave z today; ``nq1`` = nq + 1, the
constraint coordinates q = (q_1 … q_nq, δ) with the deflection last), ``r``
(thermal POD coordinates), ``P`` (skin panels: heating and friction), ``Pa`` (panels of
the aerodynamic pressure sum: all of them, or a hyper-reduced sample), ``G`` (planar
facets), ``nk``/``dk``/``K`` (kriging training points, inputs, outputs), ``nt``
(temperature-maxima nodes), ``F`` (maxima fields), ``Wc`` (maxima candidate capacity),
``Kr`` (reference-schedule switch capacity), ``J`` (thermal steps per Δt_AT + 1),
``ns`` (the scalar block, :data:`N_SCALARS`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["Layout", "STATE_FIELDS", "STATE_INT_FIELDS", "OPS_FIELDS", "OPS_INT_FIELDS",
           "DIM_NAMES", "SUBSTEP_STATS"]

Shape = tuple[str | int, ...]

#: integer dimensions, first entries of the int operator buffer (index = position)
DIM_NAMES = ("m", "r", "P", "Pa", "G", "nk", "dk", "K", "nt", "F", "Wc",
             "n_at", "n_ht", "max_iter", "fus_mode", "static", "aero_on", "thermal_on",
             "refresh_mode", "damped", "J", "nq")
(D_M, D_R, D_P, D_PA, D_G, D_NK, D_DK, D_K, D_NT, D_F, D_WC, D_NAT, D_NHT, D_MAXIT,
 D_FUS, D_STATIC, D_AERO, D_THERMAL, D_REFRESH, D_DAMPED, D_J, D_NQ) = range(len(DIM_NAMES))
#: fus_mode holds a :class:`hsv_gym.dynamics.modes.FuselageMode`; nq the number of
#: interface coordinates the fuselage drives (q = (q_1 … q_nq, δ): ``q_n`` has nq + 1
#: entries). The interface *loads* stay the two resultants (F_z, M_y) the envs observe:
#: driven coordinate j is conjugate to load row j (z ↔ F_z, a pitch rotation ↔ M_y), so
#: nq ≤ 2 until more resultants are added.

#: float state of one member. The first block (``act`` … ``aero_res``) is what a substep
#: changes: a member whose step fails is restored from a copy of just that block.
STATE_FIELDS: tuple[tuple[str, Shape], ...] = (
    ("act", (2,)), ("cmd", ()), ("a", ("r",)),
    ("d_n", ("m",)), ("d_nm1", ("m",)), ("q_n", ("nq1",)), ("q_nm1", ("nq1",)),
    ("f_n", ("m",)), ("f_nm1", ("m",)), ("r_n", (2,)), ("r_nm1", (2,)),
    ("F_wb", (2,)), ("F_w", (2,)), ("M_qs", ()), ("aero_res", (2,)),
    # held between Δt_AT refreshes
    ("g_th", ("r",)), ("tau", ("P",)), ("ftau", ("m",)), ("rtau", (2,)),
    ("k", ("m", "m")), ("fH", ("m",)), ("gH", (2,)),
    # flight condition and fuselage of the episode
    ("mach", ()), ("altitude", ()), ("alpha", ()), ("pulse", (3,)),
    ("fus_mass", ()), ("fus_stiffness", ()), ("fs", (3,)), ("fs_thermo", (5,)),
    # derived from k, fH at each Δt_AT refresh (see kernels.factor_member)
    # (responses per unit driven coordinate q_j⁽ⁿ⁺¹⁾: dz[j] = ∂d/∂q_j, Fz[:, j] and
    # Fwz[:, j] the (F_z, M_y) rows of F^W and F^{W/B} per unit q_j)
    ("H1inv", ("m", "m")), ("kinv", ("m", "m")), ("dz", ("nq", "m")), ("Fz", (2, "nq")),
    ("Fwz", (2, "nq")),
    # running temperature maxima (kernels.maxima_member): anchor state
    ("max_a0", ("r",)),
)
(F_ACT, F_CMD, F_A, F_DN, F_DNM1, F_QN, F_QNM1, F_FN, F_FNM1, F_RN, F_RNM1, F_FWB, F_FW,
 F_MQS, F_RES, F_GTH, F_TAU, F_FTAU, F_RTAU, F_K, F_FH, F_GH, F_MACH, F_ALT,
 F_ALPHA, F_PULSE, F_MF, F_KF, F_FS, F_FST, F_H1INV, F_KINV, F_DZ, F_FZ, F_FWZ,
 F_MAXA0) = range(len(STATE_FIELDS))
#: the fields a substep changes are fields 0 … F_DYN_LAST
F_DYN_LAST = F_RES

#: int state of one member
STATE_INT_FIELDS: tuple[tuple[str, Shape], ...] = (
    ("step", ()), ("secant_updates", ()), ("status", ()),
    ("max_count", ("F",)), ("max_cand", ("F", "Wc")),
)
I_STEP, I_SECANT, I_STATUS, I_MAXCNT, I_MAXCAND = range(len(STATE_INT_FIELDS))

#: status codes of a member after a kernel call
STATUS_OK, STATUS_SECANT, STATUS_NONFINITE, STATUS_REFRESH, STATUS_SINGULAR = range(5)

#: immutable float operators
OPS_FIELDS: tuple[tuple[str, Shape], ...] = (
    ("scalars", ("ns",)),
    # aerodynamic pressure panels (all, or the hyper-reduced sample with weighted area)
    ("pan", (4, "Pa")), ("QxT", ("m", "Pa")), ("QzT", ("m", "Pa")), ("PdT", ("m", "Pa")),
    ("RigT", (2, "Pa")),
    # skin friction over all skin panels (projected once per refresh)
    ("PtauT", ("m", "P")), ("RtauT", (2, "P")),
    # structure: Eq. (17) coupling and the force-summation interface operators
    # (columns "nq1": the constraint coordinates q = (q_1 … q_nq, δ); rows 2: F_z, M_y)
    ("C_q", ("m", "nq1")), ("A_qq", (2, "nq1")), ("A_qd", (2, "m")), ("A_wq", (2, "nq1")),
    ("A_wd", (2, "m")),
    # thermal ROM step and the heating refresh
    ("G_pow", ("J", "r", "r")), ("S_pow", ("J", "r", "r")), ("HB", ("r", "P")),
    ("Hf", ("r",)), ("P_r", ("P", "r")),
    ("Tw_mean", ("P",)), ("x_run", ("P",)), ("facet_n", ("G", 3)),
    # kriging (universal: trend + GP on the first dk coordinates)
    ("kr_X", ("nk", "dk")), ("kr_alpha", ("nk", "K")), ("kr_ls", ("dk",)),
    ("kr_lo", ("dk",)), ("kr_hi", ("dk",)), ("kr_ymean", ("K",)), ("kr_ystd", ("K",)),
    ("kr_yref", ("K",)), ("kr_S", ("K", "r")),
    # temperature maxima fields (mean + R a) and probes
    ("max_mean", ("nt",)), ("max_R", ("nt", "r")), ("probe_phi", (3, "m")),
)
(W_SCAL, W_PAN, W_QXT, W_QZT, W_PDT, W_RIGT, W_PTAUT, W_RTAUT, W_CQ,
 W_AQQ, W_AQD, W_AWQ, W_AWD, W_GPOW, W_SPOW, W_HB, W_HF, W_PR, W_TWM, W_XRUN, W_FACN, W_KRX,
 W_KRA, W_KRLS, W_KRLO, W_KRHI, W_KRYM, W_KRYS, W_KRYR, W_KRS, W_MAXM, W_MAXR,
 W_PROBE) = range(len(OPS_FIELDS))

#: positions in the ``scalars`` block
(S_DT, S_GAMMA, S_GRAVITY, S_TOL, S_ZETA, S_DLIM, S_RLIM, S_AD00, S_AD01, S_AD10, S_AD11,
 S_BD0, S_BD1, S_EPS_SIGMA, S_TR_RE, S_TR_RATIO, S_KR_AMP, S_MAX_MARGIN, S_MAX_RHO,
 S_PC2, S_PC3) = range(21)
N_SCALARS = S_PC3 + 1
#: S_GAMMA, S_PC2, S_PC3: the piston coefficients c1 = γ, c2, c3 (aero.piston_coefficients)

#: immutable int operators (after the DIM_NAMES block)
OPS_INT_FIELDS: tuple[tuple[str, Shape], ...] = (
    ("dims", (len(DIM_NAMES),)), ("facet_inv", ("P",)), ("facet_partner", ("G",)),
    ("facet_front", ("G",)), ("kr_index", ("m", "m")), ("max_bounds", (4,)),
)
J_DIMS, J_FINV, J_FPART, J_FFRONT, J_KRIDX, J_MAXB = range(len(OPS_INT_FIELDS))

#: statistics :func:`hsv_gym.dynamics.step.run_member` sums over the substeps of a call
#: when asked (the envs form their substep-mean reward terms from them)
SUBSTEP_STATS = ("moment_oscillation_sq", "tracking_error_sq")
ST_MOMENT, ST_TRACKING = range(len(SUBSTEP_STATS))
N_SUBSTEP_STATS = len(SUBSTEP_STATS)

#: segments of the one int64 offsets array the kernels get (field j of a layout starts at
#: offs[SEG + j] and ends at offs[SEG + j + 1]); SEG_E: a caller's extra layout (the
#: envs' arena, :data:`hsv_gym.envs.mdp.ENV_FIELDS`)
SEG_W = 0
SEG_WI = SEG_W + len(OPS_FIELDS) + 1
SEG_S = SEG_WI + len(OPS_INT_FIELDS) + 1
SEG_SI = SEG_S + len(STATE_FIELDS) + 1
SEG_E = SEG_SI + len(STATE_INT_FIELDS) + 1


class Layout:
    """Offsets of named fields in one flat row: ``offsets[j]`` is where field j starts,
    ``sizes[j]`` its length; ``shapes[name]`` the field's shape (row-major)."""

    def __init__(self, fields: Sequence[tuple[str, Shape]], dims: Mapping[str, int]):
        self.names = tuple(n for n, _ in fields)
        self.shapes: dict[str, tuple[int, ...]] = {}
        offs, sizes = [], []
        o = 0
        for name, spec in fields:
            shape = tuple(int(dims[s]) if isinstance(s, str) else int(s) for s in spec)
            if any(n < 0 for n in shape):
                raise ValueError(f"field {name!r}: negative size {shape}")
            self.shapes[name] = shape
            n = int(np.prod(shape)) if shape else 1
            offs.append(o)
            sizes.append(n)
            o += n
        self.offsets = np.array(offs + [o], dtype=np.int64)
        self.sizes = np.array(sizes, dtype=np.int64)
        self.width = int(o)

    def slice(self, name: str) -> slice:
        j = self.names.index(name)
        return slice(int(self.offsets[j]), int(self.offsets[j] + self.sizes[j]))

    def view(self, arena: np.ndarray, name: str) -> np.ndarray:
        """Named view of ``arena`` (…, width): shape (…, *field shape); writes go through."""
        sl = self.slice(name)
        v = arena[..., sl]
        shape = self.shapes[name]
        return v.reshape(v.shape[:-1] + shape) if shape else v[..., 0]

    def pack(self, values: Mapping[str, np.ndarray], dtype=float) -> np.ndarray:
        """One flat buffer from ``values`` (every field required, shapes checked)."""
        out = np.zeros(self.width, dtype=dtype)
        for name in self.names:
            if name not in values:
                raise KeyError(f"missing field {name!r}")
            x = np.asarray(values[name], dtype=dtype)
            if x.shape != self.shapes[name]:
                raise ValueError(f"field {name!r}: shape {x.shape}, expected "
                                 f"{self.shapes[name]}")
            out[self.slice(name)] = x.reshape(-1)
        return out
