"""Third-order piston theory on the panels of the control surface (Sec. II of the paper).

Piston theory
-------------
Ashley, H. & Zartarian, G., "Piston theory — a new aerodynamic tool for the
aeroelastician", J. Aeronaut. Sci. 23(12), 1956, pp. 1109–1118 (after Lighthill 1953):
each surface element acts as a piston in a 1-D simple wave, so its pressure depends only
on its own normal velocity ``v_n``. The isentropic simple-wave law
``p/p_r = (1 + (γ−1)/2 · v_n/a_r)^{2γ/(γ−1)}`` expanded to third order gives

    p = p_r [1 + γ (v_n/a_r) + γ(γ+1)/4 (v_n/a_r)² + γ(γ+1)/12 (v_n/a_r)³].

``v_n`` is the normal velocity of the surface INTO the fluid relative to the flow,

    v_n = (ẋ_surface − V) · n = −(V − ẋ_surface) · n,

with ``n`` the instantaneous (deformed, rotated) outward unit normal, ``V`` the wind
relative to the body and ``ẋ_surface`` the velocity of the panel centre. ``v_n > 0``
compresses. For a bottom skin (n = −z) at angle of attack α with the wind
``V = U (cos α, 0, sin α)`` (body axes: x aft, z up; flow from below), ``v_n = U sin α``.

Two flavours (``model=``):

* ``"classic"``: reference state = freestream (``p_r = p∞, a_r = a∞``, ``V = V∞``); the
  full panel inclination, including its built-in (steady) angle, enters ``v_n``.
* ``"local"``: local piston theory (Zhang, Ye & Ye, "Aeroelastic analysis for supersonic
  wings using local piston theory", Acta Mech. Sinica 25, 2009; McNamara & Friedmann,
  AIAA J. 45(8), 2007, who use piston theory about a steady-flow solution): the
  expansion is made about the steady edge state of each panel (``p_e, ρ_e, a_e`` and the
  local edge velocity ``V_e``, tangent to the base surface), ``p = p_e [1 + γ w + γ(γ+1)/4
  w² + γ(γ+1)/12 w³]`` with ``w = v_n/a_e``, ``v_n = (ẋ − V_e)·n``; the first-order term is
  ``ρ_e a_e v_n`` since ``γ p_e / a_e = ρ_e a_e``. ``v_n = 0`` on the base geometry, so the
  steady pressure is the shock-expansion value and piston theory only carries the
  perturbation. The edge state comes from :func:`hsv_gym.flow.local_edge_state`
  (tangent-wedge oblique shock on windward panels, Prandtl–Meyer expansion from the
  freestream on leeward ones; inclinations ``asin(−d·n)``), wrapped per panel by
  :func:`edge_state_from_facets`.

The cubic is monotone for γ < 3; when it would give a negative absolute pressure (strong
expansion, ``v_n/a_r ≲ −1.2``) the pressure is clipped to vacuum (``clip_vacuum``).

Loads
-----
Net panel force ``F = −(p − p∞) A n`` (the fluid pushes inward along −n). The reference
is the freestream pressure for both flavours: a closed body under uniform ``p∞`` carries
no net force, and the open skin of a control surface would otherwise see the spurious
``p∞ A n`` of the un-modelled interior. Skin friction adds ``τ = c_f q_e`` along the
local flow direction in the panel plane (:func:`friction_forces`).

Signs: ``M_y`` is the moment about +y; with x aft and z up a positive ``M_y`` is
**nose-up / leading-edge-up** (the right-hand rotation about +y takes an aft point down:
``e_y × e_x = −e_z``), the same sense as δ > 0.

Reduced (linearised-kinematics) evaluation
------------------------------------------
:class:`LinearizedPiston` keeps the piston polynomial exact and linearises only the map
from the structural DOFs to panel quantities. In the co-rotating surface frame (the
frame of the control-surface structure, rotated by δ about the hinge)

    v_n = −V_rel·n₀ + (V_rel·t) Δθ + (V_rel·b) Δθ_b + n₀·u̇_c + (δ̇ + q) n₀·(e_y × (c₀ − r_h))
          + ż n₀·Rᵀe_z + q n₀·(e_y × Rᵀ(r_h − r_cg)),

``Δθ = W_rot x``, ``Δθ_b = W_cross x``, ``n₀·u̇_c = W_disp ẋ`` (see
:mod:`hsv_gym.aero.panels`), ``V_rel`` the wind in the surface frame: the base wind
rotated exactly by ``Δ = α_net − α_net,0`` (``α_net = α + δ``; a rigid LE-up rotation δ is
exactly an increase of α). The pressure load is ``F = −(p − p∞) A n₀`` (the follower
rotation of the load by the elastic slope is neglected; the rigid δ rotation is exact
through the frame). Because the DOF→panel maps are linear, a modal reduction
``x = Φ η`` precomputes ``Ψ = W_rot Φ``, ``Ψ_b = W_cross Φ``, ``Ψ_d = W_disp Φ``
(n_panels × n_modes) and the generalised force is ``Q = Φᵀ Cᵀ F = −Ψ_dᵀ ((p − p∞) A)``
(the load projection is the transpose of the downwash interpolation), so one call costs
O(n_panels · n_modes): two mat-vecs for ``v_n``, the elementwise cubic, one mat-vec for
``Q``. Measured (numpy 2.4 / OpenBLAS on the 2-core development container, shared with
other jobs; 2,000 panels, 15 modes, all rigid inputs non-zero):
``ReducedPiston.generalized_force`` ≈ 50–90 µs per call (best-of-repeats ≈ 50 µs; about
a third is the two small gemv's, the rest elementwise work on 2,000-vectors and Python
call overhead); building the panel operators ≈ 10 ms. See
``tests/test_piston.py::test_reduced_cost``.

Usage in a ROM::

    lin = LinearizedPiston(panels, flow, hinge_point=r_h, rotation_point=r_cg)
    red = lin.reduce(Phi)                      # offline: Ψ, Ψ_b, Ψ_d, −(AΨ_d)ᵀ
    Q = red.generalized_force(eta, eta_dot, delta=d, delta_dot=dd, zdot=zf_dot, q=q)
    Q_f = red.project_forces(friction_forces(cf, edge.q, t, panels.normals, panels.areas))

``x``/``Φ`` are the ELASTIC DOFs relative to the constraint (hinge-rotation) motion,
expressed in the co-rotating frame (the paper's ``x_u^E``); the δ rotation enters only
through ``delta``/``delta_dot``, so a rigid δ constraint mode must not also sit in Φ.

Caveats: the elastic slope enters linearly (error O(slope²), see the tests); the load
direction is the base normal; the local flavour keeps the base edge state fixed and
treats a change of α + δ as a rigid rotation relative to it (rebuild the edge state with
:func:`edge_state_from_facets` when α_net drifts by more than a few degrees).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hsv_gym.aero.panels import (
    PanelSet,
    panel_slopes_operator,
)

__all__ = [
    "PistonFlow",
    "PistonEdgeState",
    "piston_coefficients",
    "piston_polynomial",
    "piston_pressure",
    "panel_forces",
    "friction_forces",
    "integrate_loads",
    "edge_state_from_facets",
    "LinearizedPiston",
    "ReducedPiston",
]

E_Y = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class PistonFlow:
    """Freestream state. ``alpha`` (rad) is the body angle of attack; the wind in body axes
    is ``V∞ = U (cos α, 0, sin α)``."""

    p_inf: float
    rho_inf: float
    a_inf: float
    U: float
    gamma: float = 1.4
    order: int = 3
    alpha: float = 0.0

    @classmethod
    def from_mach(cls, mach: float, p_inf: float, T_inf: float, *, gamma: float = 1.4,
                  R: float = 287.05, alpha: float = 0.0, order: int = 3) -> PistonFlow:
        a = float(np.sqrt(gamma * R * T_inf))
        return cls(p_inf=p_inf, rho_inf=p_inf / (R * T_inf), a_inf=a, U=mach * a,
                   gamma=gamma, order=order, alpha=alpha)

    @property
    def mach(self) -> float:
        return self.U / self.a_inf

    @property
    def q_inf(self) -> float:
        return 0.5 * self.rho_inf * self.U ** 2

    def wind(self, alpha: float | None = None) -> np.ndarray:
        """Wind relative to the body, ``U (cos α, 0, sin α)``."""
        a = self.alpha if alpha is None else alpha
        return self.U * np.array([np.cos(a), 0.0, np.sin(a)])


@dataclass(frozen=True, eq=False)
class PistonEdgeState:
    """Steady edge (boundary-layer-edge / inviscid surface) state per panel, used as the
    reference of local piston theory. ``velocity`` (n,3) is tangent to the base panels;
    ``alpha_net`` (rad) is the wind angle in the surface frame it was computed at. Built
    from the facet state :class:`hsv_gym.flow.EdgeState` by :func:`edge_state_from_facets`."""

    p: np.ndarray
    rho: np.ndarray
    a: np.ndarray
    velocity: np.ndarray
    alpha_net: float
    mach: np.ndarray | None = None
    T_ratio: np.ndarray | None = None

    @property
    def q(self) -> np.ndarray:
        """Edge dynamic pressure ½ ρ_e V_e² (for skin friction)."""
        return 0.5 * self.rho * np.sum(self.velocity ** 2, axis=1)


def piston_coefficients(gamma: float, order: int = 3) -> tuple[float, float, float]:
    """Coefficients (c1, c2, c3) of the piston series p/p_r = 1 + c1 s + c2 s² + c3 s³,
    s = v_n/a_r (Ashley & Zartarian 1956): c1 = γ, c2 = γ(γ+1)/4, c3 = γ(γ+1)/12, the
    terms above ``order`` (1, 2 or 3) zero. The one definition every piston-theory path
    (full order, reduced numpy, compiled kernels) takes its coefficients from."""
    if order not in (1, 2, 3):
        raise ValueError("order must be 1, 2 or 3")
    g = float(gamma)
    return (g, g * (g + 1.0) / 4.0 if order >= 2 else 0.0,
            g * (g + 1.0) / 12.0 if order >= 3 else 0.0)


def piston_polynomial(s, gamma: float, order: int = 3):
    """``p/p_r`` as the piston series in ``s = v_n/a_r`` truncated at ``order`` (1, 2 or 3)."""
    c1, c2, c3 = piston_coefficients(gamma, order)
    s = np.asarray(s, dtype=float)
    return 1.0 + s * (c1 + s * (c2 + s * c3))


def _ratio(v, a):
    a = np.broadcast_to(np.asarray(a, dtype=float), np.shape(v))
    out = np.zeros(np.shape(v))
    np.divide(v, a, out=out, where=a > 0)
    return out


def piston_pressure(flow: PistonFlow, normals, surface_velocity=None, *, order: int | None = None,
                    model: str = "classic", edge: PistonEdgeState | None = None, wind=None,
                    clip_vacuum: bool = True) -> np.ndarray:
    """Absolute piston-theory pressure (Pa) on panels with outward unit ``normals`` (n,3).

    ``surface_velocity`` (n,3) m/s is the panel-centre velocity in the same axes (None:
    at rest). ``model="classic"``: ``v_n = (ẋ − V)·n`` with ``V = wind`` (default
    ``flow.wind()``), reference ``p∞, a∞``. ``model="local"``: ``V = edge.velocity``,
    reference ``edge.p, edge.a``. ``order`` defaults to ``flow.order``.
    """
    n = np.asarray(normals, dtype=float)
    order = flow.order if order is None else order
    p_r: float | np.ndarray
    a_r: float | np.ndarray
    if model == "classic":
        V = flow.wind() if wind is None else np.asarray(wind, dtype=float)
        p_r, a_r = flow.p_inf, flow.a_inf
    elif model == "local":
        if edge is None:
            raise ValueError("model='local' needs a PistonEdgeState")
        V = edge.velocity if wind is None else np.asarray(wind, dtype=float)
        p_r, a_r = edge.p, edge.a
    else:
        raise ValueError(f"unknown model {model!r}")
    rel = -np.broadcast_to(V, n.shape)
    if surface_velocity is not None:
        rel = rel + np.asarray(surface_velocity, dtype=float)
    v_n = np.sum(rel * n, axis=1)
    p = p_r * piston_polynomial(_ratio(v_n, a_r), flow.gamma, order)
    return np.maximum(p, 0.0) if clip_vacuum else p


def panel_forces(p, normals, areas, p_ref: float = 0.0) -> np.ndarray:
    """Panel pressure forces ``−(p − p_ref) A n`` (n,3). Pass ``p_ref = p∞`` for net loads
    (see module docstring); the default 0 gives the absolute-pressure force."""
    dp = np.asarray(p, dtype=float) - p_ref
    return -(dp * np.asarray(areas, dtype=float))[:, None] * np.asarray(normals, dtype=float)


def friction_forces(cf, q_edge, flow_dir, normals, areas) -> np.ndarray:
    """Skin-friction forces (n,3): ``c_f q_e A`` along ``flow_dir`` projected on each panel.

    ``flow_dir`` (3,) or (n,3) is the local (edge) flow direction; its component along the
    normal is removed and the rest normalised (panels with the flow along the normal get
    no friction). The force on the body points downstream.
    """
    n = np.asarray(normals, dtype=float)
    d = np.broadcast_to(np.asarray(flow_dir, dtype=float), n.shape)
    t = d - np.sum(d * n, axis=1)[:, None] * n
    nt = np.linalg.norm(t, axis=1)
    scale = np.zeros_like(nt)
    np.divide(np.asarray(cf, dtype=float) * np.asarray(q_edge, dtype=float)
              * np.asarray(areas, dtype=float), nt, out=scale, where=nt > 1e-12)
    return scale[:, None] * t


def integrate_loads(panelset: PanelSet, forces, ref_point=(0.0, 0.0, 0.0),
                    alpha: float = 0.0) -> dict:
    """Resultants of panel forces (applied at the centroids).

    Returns ``force`` (3,), ``moment`` (3,) about ``ref_point``; ``lift_n`` (along
    ``(−sin α, 0, cos α)``), ``drag_n`` (along the wind ``(cos α, 0, sin α)``),
    ``side_force_n`` (+y), ``normal_force_n`` (+z body), ``axial_force_n`` (+x body, aft),
    ``moment_y_nm`` (about +y through ``ref_point``: positive nose-up / LE-up).
    """
    F = np.asarray(forces, dtype=float)
    r = panelset.centroids - np.asarray(ref_point, dtype=float)[None, :]
    Ft = F.sum(axis=0)
    Mt = np.cross(r, F).sum(axis=0)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return {
        "force": Ft,
        "moment": Mt,
        "lift_n": float(-sa * Ft[0] + ca * Ft[2]),
        "drag_n": float(ca * Ft[0] + sa * Ft[2]),
        "side_force_n": float(Ft[1]),
        "normal_force_n": float(Ft[2]),
        "axial_force_n": float(Ft[0]),
        "moment_y_nm": float(Mt[1]),
    }


def edge_state_from_facets(facet_state, normals, alpha_net: float) -> PistonEdgeState:
    """Wrap an ``hsv_gym.flow.EdgeState``-like object (attributes ``p_e, rho_e, T_e,
    U_e, M_e, gamma, R``; one entry per panel, e.g. from ``hsv_gym.flow.local_edge_state``
    with the inclinations ``asin(−d·n)``) as a piston-theory :class:`PistonEdgeState`: the
    edge velocity is ``U_e`` along the wind ``d = (cos α_net, 0, sin α_net)`` projected on
    each panel, ``a_e = √(γ R T_e)``."""
    n = np.asarray(normals, dtype=float)
    d = np.array([np.cos(alpha_net), 0.0, np.sin(alpha_net)])
    t = d[None, :] - (n @ d)[:, None] * n
    nt = np.linalg.norm(t, axis=1)
    t = np.divide(t, nt[:, None], out=np.zeros_like(t), where=nt[:, None] > 1e-12)
    a = np.sqrt(facet_state.gamma * facet_state.R * np.asarray(facet_state.T_e, dtype=float))
    return PistonEdgeState(p=np.asarray(facet_state.p_e, dtype=float),
                           rho=np.asarray(facet_state.rho_e, dtype=float), a=a,
                           velocity=np.asarray(facet_state.U_e, dtype=float)[:, None] * t,
                           alpha_net=float(alpha_net),
                           mach=np.asarray(facet_state.M_e, dtype=float))


def _rot_y(phi: float) -> np.ndarray:
    """Right-hand rotation matrix about +y by ``phi``."""
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _base_wind(flow: PistonFlow, n_panels: int, model: str, edge: PistonEdgeState | None,
               delta0: float):
    """(V_b (n,3), α_net,0, p_r, a_r) of the base state in the surface frame."""
    if model == "classic":
        a0 = flow.alpha + delta0
        V = np.broadcast_to(flow.wind(a0), (n_panels, 3)).copy()
        return V, a0, np.full(n_panels, flow.p_inf), np.full(n_panels, flow.a_inf)
    if model == "local":
        if edge is None:
            raise ValueError("model='local' needs a PistonEdgeState")
        return (np.asarray(edge.velocity, dtype=float), edge.alpha_net,
                np.asarray(edge.p, dtype=float), np.asarray(edge.a, dtype=float))
    raise ValueError(f"unknown model {model!r}")


class LinearizedPiston:
    """Piston theory with exact polynomial and linear DOF→panel kinematics (see module doc).

    Parameters
    ----------
    panels : base (undeformed, δ = 0 surface-frame) panel set.
    flow : freestream; ``flow.alpha`` is the body angle of attack.
    hinge_point : point on the hinge axis (parallel to y), surface frame = body frame at δ=0.
    delta0 : deflection of the base state (classic model: sets the reference slope
        direction only; the wind rotation itself is exact for any δ).
    model, edge : ``"classic"`` or ``"local"`` (edge state of the base geometry; its
        ``alpha_net`` is the base α + δ).
    rotation_point : body pitch-rate pivot (e.g. the vehicle c.g.), default the hinge.
    """

    def __init__(self, panels: PanelSet, flow: PistonFlow, *, hinge_point=(0.0, 0.0, 0.0),
                 delta0: float = 0.0, model: str = "classic",
                 edge: PistonEdgeState | None = None,
                 order: int | None = None, rotation_point=None, clip_vacuum: bool = True):
        self.panels = panels
        self.flow = flow
        self.model = model
        self.order = flow.order if order is None else order
        self.clip_vacuum = clip_vacuum
        n0 = panels.normals
        V_b, a0, p_r, a_r = _base_wind(flow, panels.n_panels, model, edge, delta0)
        self.alpha_net0 = a0
        self.p_r, self.a_r = p_r, a_r
        d0 = np.array([np.cos(a0), 0.0, np.sin(a0)])
        self.W_rot, self.W_cross, self.t, self.b = panel_slopes_operator(panels, d0, cross=True)
        self.W_disp = panels.N_to_panel
        # wind rotated by Δ about -y: V = cosΔ V_b − sinΔ (e_y×V_b) + e_y V_by (1 − cosΔ)
        eyV = np.cross(E_Y[None, :], V_b)
        K = np.stack([
            np.stack([np.sum(V_b * e, 1), np.sum(eyV * e, 1), V_b[:, 1] * e[:, 1]])
            for e in (n0, self.t, self.b)])                       # (3 frames, 3 terms, n)
        self._K = np.ascontiguousarray(K.transpose(1, 0, 2).reshape(3, -1))
        self.r_h = np.asarray(hinge_point, dtype=float)
        self.r_cg = self.r_h if rotation_point is None else np.asarray(rotation_point, float)
        self._d_hcg = self.r_h - self.r_cg
        self.arm = np.sum(n0 * np.cross(E_Y[None, :], panels.centroids - self.r_h[None, :]), 1)
        # rigid-motion columns: [arm, n0x, n0y, n0z] (see _rigid_coeffs)
        self._R = np.ascontiguousarray(np.column_stack([self.arm, n0]))
        self._inv_a = np.zeros_like(self.a_r)
        np.divide(1.0, self.a_r, out=self._inv_a, where=self.a_r > 0)
        self._c = piston_coefficients(flow.gamma, self.order)
        self.An = panels.areas[:, None] * n0                       # (n,3)
        self.cxAn = np.cross(panels.centroids - self.r_h[None, :], self.An)

    def wind_components(self, alpha_net: float):
        """``(V·n₀, V·t, V·b)`` per panel for the wind at ``alpha_net`` (surface frame)."""
        dA = alpha_net - self.alpha_net0
        c, s = np.cos(dA), np.sin(dA)
        out = (np.array([c, -s, 1.0 - c]) @ self._K).reshape(3, -1)
        return out[0], out[1], out[2]

    def _rigid_coeffs(self, delta, delta_dot, zdot, q) -> np.ndarray:
        """Coefficients of the columns ``[arm, n0x, n0y, n0z]``: rotation rate about the
        hinge, ż seen in the surface frame ``Rᵀe_z = (−sin δ, 0, cos δ)``, and the
        transport term of the body pitch rate ``q e_y × Rᵀ(r_h − r_cg)``."""
        c, s = np.cos(delta), np.sin(delta)
        wx, wz = -zdot * s, zdot * c
        if q != 0.0:
            dx, dz = self._d_hcg[0], self._d_hcg[2]
            # Rᵀd = (c dx − s dz, d_y, s dx + c dz);  e_y × v = (v_z, 0, −v_x)
            wx += q * (s * dx + c * dz)
            wz -= q * (c * dx - s * dz)
        return np.array([delta_dot + q, wx, 0.0, wz])

    def normal_velocity(self, dtheta=0.0, dtheta_b=0.0, wdot=0.0, *, alpha: float | None = None,
                        delta: float = 0.0, delta_dot: float = 0.0, zdot: float = 0.0,
                        q: float = 0.0) -> np.ndarray:
        """Panel piston velocity from panel-level slopes ``dtheta`` (= W_rot x),
        ``dtheta_b`` (= W_cross x), normal surface velocity ``wdot`` (= W_disp ẋ) and the
        rigid inputs (δ total deflection, rad; δ̇, ż, body pitch rate q)."""
        a = self.flow.alpha if alpha is None else alpha
        Vn, Vt, Vb = self.wind_components(a + delta)
        v = self._R @ self._rigid_coeffs(delta, delta_dot, zdot, q)
        v -= Vn
        v += wdot
        v += Vt * dtheta
        v += Vb * dtheta_b
        return v

    def pressure(self, v_n) -> np.ndarray:
        """Absolute pressure from the piston velocity (exact cubic, optional vacuum clip)."""
        s = np.asarray(v_n, dtype=float) * self._inv_a
        g1, c2, c3 = self._c
        p = s * c3
        p += c2
        p *= s
        p += g1
        p *= s
        p += 1.0
        p *= self.p_r
        if self.clip_vacuum:
            np.maximum(p, 0.0, out=p)
        return p

    def panel_pressure(self, x=None, xdot=None, **rigid) -> np.ndarray:
        """Pressure for physical elastic DOFs ``x``, ``ẋ`` (surface frame) and rigid inputs."""
        dth = 0.0 if x is None else self.W_rot @ x
        dthb = 0.0 if x is None else self.W_cross @ x
        wd = 0.0 if xdot is None else self.W_disp @ xdot
        return self.pressure(self.normal_velocity(dth, dthb, wd, **rigid))

    def panel_forces(self, p) -> np.ndarray:
        """Net pressure forces ``−(p − p∞) A n₀`` (n,3), surface frame."""
        return -(np.asarray(p) - self.flow.p_inf)[:, None] * self.An

    def generalized_force(self, x=None, xdot=None, **rigid) -> np.ndarray:
        """Full-order nodal load vector ``Cᵀ F = −W_dispᵀ((p − p∞) A)`` (n_dof,)."""
        p = self.panel_pressure(x, xdot, **rigid)
        return -(self.W_disp.T @ ((p - self.flow.p_inf) * self.panels.areas))

    def resultants(self, p, *, delta: float = 0.0, ref_point=None):
        """Body-axes force (3,) and moment (3,) about ``ref_point`` (default hinge point;
        ``M[1]`` positive LE-up). The surface-frame loads are rotated by δ about the
        hinge."""
        dp = np.asarray(p) - self.flow.p_inf
        R = _rot_y(delta)
        F = R @ (-(dp @ self.An))
        M = R @ (-(dp @ self.cxAn))
        if ref_point is not None:
            M = M + np.cross(self.r_h - np.asarray(ref_point, dtype=float), F)
        return F, M

    def reduce(self, Phi) -> ReducedPiston:
        """Precompute the modal maps for ``x = Φ η`` (Φ: n_dof × n_modes)."""
        return ReducedPiston(self, Phi)


class ReducedPiston:
    """Modal form of :class:`LinearizedPiston`: ``Ψ = W_rot Φ``, ``Ψ_b = W_cross Φ``,
    ``Ψ_d = W_disp Φ`` (dense n_panels × n_modes), ``Q = −Ψ_dᵀ((p − p∞) A)``.
    Per call O(n_panels · n_modes)."""

    def __init__(self, lin: LinearizedPiston, Phi):
        Phi = np.asarray(Phi, dtype=float)
        self.lin = lin
        self.Psi_rot = np.asarray(lin.W_rot @ Phi)
        self.Psi_cross = np.asarray(lin.W_cross @ Phi)
        self.Psi_disp = np.ascontiguousarray(lin.W_disp @ Phi)
        self._Psi_rc = np.ascontiguousarray(np.vstack([self.Psi_rot, self.Psi_cross]))
        self._GT = np.ascontiguousarray((-(lin.panels.areas[:, None] * self.Psi_disp)).T)
        self._G0 = self._GT.sum(axis=1) * lin.flow.p_inf
        self._CPhi: np.ndarray | None = None
        self._Phi = Phi

    @property
    def n_modes(self) -> int:
        return int(self.Psi_rot.shape[1])

    def panel_pressure(self, eta=None, eta_dot=None, **rigid) -> np.ndarray:
        lin = self.lin
        n = lin.panels.n_panels
        if eta is None:
            dth = dthb = 0.0
        else:
            rc = self._Psi_rc @ eta
            dth, dthb = rc[:n], rc[n:]
        wd = 0.0 if eta_dot is None else self.Psi_disp @ eta_dot
        return lin.pressure(lin.normal_velocity(dth, dthb, wd, **rigid))

    def generalized_force(self, eta=None, eta_dot=None, **rigid) -> np.ndarray:
        """Modal aerodynamic force ``Φᵀ Cᵀ F`` (n_modes,)."""
        return self._GT @ self.panel_pressure(eta, eta_dot, **rigid) - self._G0

    def project_forces(self, forces) -> np.ndarray:
        """``Φᵀ Cᵀ F`` for arbitrary panel forces (n,3), e.g. skin friction."""
        if self._CPhi is None:
            self._CPhi = np.asarray(self.lin.panels.C @ self._Phi)
        return self._CPhi.T @ np.asarray(forces, dtype=float).reshape(-1)
