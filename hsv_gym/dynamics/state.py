"""Preallocated batched simulator state with named views (the MuJoCo ``mjData``).

All per-member state lives in two arenas, ``X`` float64 (N, S) and ``XI`` int64
(N, S_i), laid out by :mod:`hsv_gym.dynamics.layout` with each member's row
contiguous. Every field is a named numpy view into them (``state.d_n`` is (N, m),
``state.k`` is (N, m, m)); writing into a view writes the arena, and assigning a field
(``state.a = ...``) copies into it, so the compiled step and Python always see the same
numbers. Derived quantities have named accessors (:attr:`SimState.moment_y`,
:attr:`SimState.z`, ...) so callers need not know which column is which.

The fields are declared one by one on the class (typed descriptors, visible to mypy and
IDEs); the declarations must name exactly the layout's fields
(:data:`~hsv_gym.dynamics.layout.STATE_FIELDS`, ``STATE_INT_FIELDS``), which the class
checks when it is created.
"""

from __future__ import annotations

from typing import Any, overload

import numpy as np

from hsv_gym.dynamics import layout as L

__all__ = ["SimState"]


class _Field:
    """One state field: reading gives the (N, *shape) view into the arena (writes go
    through), assigning copies into it (``state.a = ...``)."""

    __slots__ = ("name",)

    def __init__(self) -> None:
        self.name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> _Field: ...

    @overload
    def __get__(self, obj: SimState, owner: type | None = None) -> np.ndarray: ...

    def __get__(self, obj: SimState | None, owner: type | None = None) -> Any:
        if obj is None:
            return self
        return obj._views[self.name]

    def __set__(self, obj: SimState, value: Any) -> None:
        obj._views[self.name][...] = value


class SimState:
    """Complete simulator state of N members (arrays with the batch as first axis).

    Fields (SI units, angles in rad): ``act`` (δ, δ̇), ``cmd`` δ_cmd, ``a`` thermal POD
    coordinates, ``d_n``/``d_nm1`` Ritz coordinates at levels n and n−1, ``q_n``/
    ``q_nm1`` driver coordinates (z, δ), ``f_n``/``f_nm1`` past generalised loads and
    ``r_n``/``r_nm1`` past aerodynamic resultants (F_z, M_y), ``F_wb`` F^{W/B} on (z, δ),
    ``F_w`` F^W (both by force summation, :mod:`hsv_gym.rom.structural`), ``M_qs``
    quasi-static moment,
    ``aero_res`` aerodynamic resultants (F_z, M_y); held between Δt_AT refreshes:
    ``g_th`` thermal increment, ``tau`` skin-friction shear per panel [Pa] and its
    projections ``ftau``, ``rtau`` (generalised, resultant), ``k`` k*(T),
    ``fH`` Φᵀ F^H, ``gH`` Gᵀ F^H_r; episode: ``mach``, ``altitude``, ``alpha``, ``pulse``
    (t_start, duration, amplitude), ``fus_mass``, ``fus_stiffness``, ``fs`` (U, p∞, a∞),
    ``fs_thermo`` (T∞, ρ∞, M∞, γ, R); derived at each refresh: ``H1inv``, ``kinv``,
    ``dz``, ``Fz``, ``Fwz`` (responses per unit driven coordinate q_j⁽ⁿ⁺¹⁾, z today);
    ints: ``step``, ``secant_updates``, ``status`` (layout.STATUS_*), ``max_count``,
    ``max_cand`` (the temperature maxima candidates). The driver coordinates ``q_n`` are
    (q_1 … q_nq, δ): nq driven by the fuselage (heave z: nq = 1), the deflection last.
    """

    FIELD_NAMES = tuple(n for n, _ in L.STATE_FIELDS) + tuple(
        n for n, _ in L.STATE_INT_FIELDS)

    X: np.ndarray
    XI: np.ndarray
    layout: L.Layout
    int_layout: L.Layout
    _views: dict[str, np.ndarray]

    # ------------------------------------------------------------------ the fields
    # (float arena, layout.STATE_FIELDS, in its order)
    act = _Field()
    cmd = _Field()
    a = _Field()
    d_n = _Field()
    d_nm1 = _Field()
    q_n = _Field()
    q_nm1 = _Field()
    f_n = _Field()
    f_nm1 = _Field()
    r_n = _Field()
    r_nm1 = _Field()
    F_wb = _Field()
    F_w = _Field()
    M_qs = _Field()
    aero_res = _Field()
    g_th = _Field()
    tau = _Field()
    ftau = _Field()
    rtau = _Field()
    k = _Field()
    fH = _Field()
    gH = _Field()
    mach = _Field()
    altitude = _Field()
    alpha = _Field()
    pulse = _Field()
    fus_mass = _Field()
    fus_stiffness = _Field()
    fs = _Field()
    fs_thermo = _Field()
    H1inv = _Field()
    kinv = _Field()
    dz = _Field()
    Fz = _Field()
    Fwz = _Field()
    max_a0 = _Field()
    # (int arena, layout.STATE_INT_FIELDS)
    step = _Field()
    secant_updates = _Field()
    status = _Field()
    max_count = _Field()
    max_cand = _Field()

    def __init__(self, X: np.ndarray, XI: np.ndarray, layout: L.Layout,
                 int_layout: L.Layout) -> None:
        if X.ndim != 2 or XI.ndim != 2 or X.shape[0] != XI.shape[0]:
            raise ValueError("state arenas must be (N, S) and (N, S_i)")
        if X.shape[1] != layout.width or XI.shape[1] != int_layout.width:
            raise ValueError("state arena widths do not match the layouts")
        object.__setattr__(self, "X", X)
        object.__setattr__(self, "XI", XI)
        object.__setattr__(self, "layout", layout)
        object.__setattr__(self, "int_layout", int_layout)
        views = {n: layout.view(X, n) for n in layout.names}
        views.update({n: int_layout.view(XI, n) for n in int_layout.names})
        object.__setattr__(self, "_views", views)

    @classmethod
    def zeros(cls, n: int, layout: L.Layout, int_layout: L.Layout) -> SimState:
        return cls(np.zeros((n, layout.width)), np.zeros((n, int_layout.width), np.int64),
                   layout, int_layout)

    @property
    def n(self) -> int:
        return int(self.X.shape[0])

    def __getattr__(self, name: str) -> Any:
        # only reached for names that are not attributes (the fields are descriptors)
        raise AttributeError(f"SimState has no field {name!r}")

    def __setattr__(self, name: str, value: Any) -> None:
        if name not in self._views:
            raise AttributeError(f"SimState has no field {name!r} (fields: "
                                 f"{list(self.FIELD_NAMES)})")
        object.__setattr__(self, name, value)  # the field's descriptor copies in

    # ------------------------------------------------------------------ named accessors
    @property
    def moment_y(self) -> np.ndarray:
        """Pitching moment M_y^{W/B} about the hinge line [N·m] (N,), positive nose-up."""
        return self.F_wb[:, 1]

    @property
    def force_z(self) -> np.ndarray:
        """Interface force F_z^{W/B} [N] (N,)."""
        return self.F_wb[:, 0]

    @property
    def moment_qs(self) -> np.ndarray:
        """Quasi-static (CS-static) pitching moment for the same loads [N·m] (N,)."""
        return self.M_qs

    @property
    def z(self) -> np.ndarray:
        """Attachment (fuselage) z at level n [m] (N,)."""
        return self.q_n[:, 0]

    @property
    def z_prev(self) -> np.ndarray:
        """Attachment z at level n − 1 [m] (N,)."""
        return self.q_nm1[:, 0]

    @property
    def delta(self) -> np.ndarray:
        """Deflection δ [rad] (N,)."""
        return self.act[:, 0]

    @property
    def delta_rate(self) -> np.ndarray:
        """Deflection rate δ̇ [rad/s] (N,)."""
        return self.act[:, 1]

    # ------------------------------------------------------------------ copies
    def copy(self) -> SimState:
        return SimState(self.X.copy(), self.XI.copy(), self.layout, self.int_layout)

    def select(self, idx) -> SimState:
        """A new state of the members ``idx`` (copies)."""
        return SimState(np.array(self.X[idx], copy=True, ndmin=2),
                        np.array(self.XI[idx], copy=True, ndmin=2), self.layout,
                        self.int_layout)

    @property
    def nbytes(self) -> int:
        """Bytes of the two arenas."""
        return int(self.X.nbytes + self.XI.nbytes)


def _check_declared_fields() -> None:
    declared = tuple(n for n, v in vars(SimState).items() if isinstance(v, _Field))
    if declared != SimState.FIELD_NAMES:
        raise RuntimeError(f"SimState declares the fields {declared}; the layout has "
                           f"{SimState.FIELD_NAMES} (declare one _Field per layout field, "
                           "in the layout's order)")


_check_declared_fields()
