"""Full-order transient heat conduction model of the control surface (Sec. III.B, Fig. 7-8).

Discretisation
--------------
* **Through-thickness stacks.** Every structural skin node carries a 1-D stack of nodes,
  outer → inner: René 41 heat shield (``n_shield`` linear elements), Min-K insulation
  (``n_insulation``), TIMETAL 834 skin (``n_skin``); adjacent layers share their interface
  node, so a stack has ``N = n_shield + n_insulation + n_skin + 1`` nodes. The leading- and
  trailing-edge nodes are shared by the top and bottom skins and carry one stack whose
  area is the sum of both sides. Stack node k of skin node s is DOF ``s·N + k`` (s = the
  position of the node in ``mesh.node_sets["skin"]``); web-interior nodes follow.
* **Through-thickness conduction** of an element of thickness h: ``κ A_s / h [[1,−1],
  [−1,1]]`` with A_s the nodal area (a quarter of each adjacent skin quad).
* **In-plane conduction** in the heat shield and the skin: the bilinear-quad conduction
  matrix of each skin quad (2×2 Gauss, in the plane of the flat quad) scaled by
  ``κ_layer · w_k``, where ``w_k`` are the trapezoid weights of the layer's nodes through
  its thickness (Σ w_k = layer thickness), applied between the stacks' k-th nodes.
  Min-K in-plane conduction is neglected (κ = 0.052 W/m/K, its lateral conductance is
  ~10⁻⁴ of the shield's and its through-thickness resistance dominates).
* **Stiffener webs** (TIMETAL 834, thickness ``layup.stiffener_thickness``) conduct in their
  own plane (bilinear quads on the structural web quads). A web node that coincides with a
  skin node is the innermost skin node of that stack (perfect contact).
* **Capacity** is lumped (diagonal, row-sum): ``ρ c_p w_k A_s`` on stack nodes and
  ``ρ c_p t_web A_q / 4`` per web-quad corner. Properties are the constant Table 1 values
  (κ, c_p, ρ from :func:`hsv_gym.materials.load_materials`), so K and C are constant and the
  time stepping matrix is factored once.
* **Boundary conditions.** Outer face: net aerothermal flux of :mod:`.heating`
  (Eckert convection − ε σ T_w⁴) per skin panel, distributed to the panel's four outer
  stack nodes with area-weighted quarters (``B``, W per W/m²). All inner faces (skin
  inner surface, webs) are adiabatic — cavity radiation and conduction into the torque
  tube/fuselage are neglected.

Time stepping
-------------
``(C/Δt + θK) T⁽ⁿ⁺¹⁾ = (C/Δt − (1−θ)K) T⁽ⁿ⁾ + B q`` with θ = 1 (backward Euler, default)
or ½ (Crank–Nicolson); the matrix is factored once with ``scipy.sparse.linalg.splu`` per
(Δt, θ). The panel flux q is re-evaluated every ``refresh_dt`` (default ``cfg.time.dt_at``
= 0.1 s, Fig. 3) from the wall temperature and flow at the start of the interval and held
constant over it. Because ``1ᵀK = 0`` the stored energy then changes by exactly the time
integral of the held flux (checked in the tests).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.linalg import splu

from hsv_gym.atmosphere import freestream
from hsv_gym.config import HsvConfig
from hsv_gym.structure.mesh import SurfaceMesh, build_mesh
from hsv_gym.thermal.heating import (
    PreparedHeating,
    SurfaceFlow,
    build_surface_flow,
    deformed_surface_flow,
)

__all__ = [
    "ThermalDivergenceError",
    "ThermalLayer",
    "ThermalHistory",
    "ThermalModel",
    "Slab1D",
    "build_thermal_model",
    "build_slab",
    "stack_weights",
    "quad_conduction",
    "table1_layers",
    "T_SANITY_MAX",
    "T_SANITY_MIN",
]

Array = NDArray[np.float64]
Flight = tuple[float, float, float]

#: Temperatures outside [T_SANITY_MIN, T_SANITY_MAX] K raise ThermalDivergenceError.
T_SANITY_MAX = 5000.0
T_SANITY_MIN = 1.0


class ThermalDivergenceError(RuntimeError):
    """The thermal solution became non-finite or left the physical sanity range."""


@dataclass(frozen=True)
class ThermalLayer:
    """One material layer of a through-thickness thermal stack (SI); the structural
    section's layer is :class:`hsv_gym.structure.laminate.Layer`."""

    name: str
    thickness: float
    kappa: float
    rho: float
    cp: float
    n_elem: int


def table1_layers(cfg: HsvConfig
                  ) -> tuple[ThermalLayer, ThermalLayer, ThermalLayer, ThermalLayer]:
    """(shield, insulation, skin, web) layers with Table 1 properties and cfg thicknesses."""
    from hsv_gym.materials import load_materials

    mats = load_materials()
    lay, th = cfg.layup, cfg.thermal
    r41, mk, ti = mats["rene41"], mats["min_k"], mats["timetal834"]
    return (
        ThermalLayer("shield", lay.shield_thickness, r41.kappa, r41.rho, r41.cp, th.n_shield),
        ThermalLayer("insulation", lay.insulation_thickness, mk.kappa, mk.rho, mk.cp,
                     th.n_insulation),
        ThermalLayer("skin", lay.skin_thickness, ti.kappa, ti.rho, ti.cp, th.n_skin),
        ThermalLayer("web", lay.stiffener_thickness, ti.kappa, ti.rho, ti.cp, 1),
    )


def stack_weights(layers: Sequence[ThermalLayer]) -> tuple[Array, list[Array], Array]:
    """Node layout of a 1-D stack.

    Returns
    -------
    z : (N,) depth of each node below the outer surface [m]
    w : per layer, (N,) trapezoid thickness weights of that layer's nodes (zero elsewhere)
    elem : (n_el, 4) rows (node_k, h_e, layer index, 0) describing each element
    """
    N = 1 + sum(L.n_elem for L in layers)
    z = np.zeros(N)
    w = [np.zeros(N) for _ in layers]
    elem = []
    k = 0
    for i, L in enumerate(layers):
        h = L.thickness / L.n_elem
        for _ in range(L.n_elem):
            z[k + 1] = z[k] + h
            w[i][k] += 0.5 * h
            w[i][k + 1] += 0.5 * h
            elem.append((k, h, i, 0))
            k += 1
    return z, w, np.array(elem, dtype=float)


def _stack_1d(layers: Sequence[ThermalLayer]) -> tuple[Array, Array]:
    """Per-unit-area lumped capacity (N,) and conductance (N, N) of a stack."""
    z, w, elem = stack_weights(layers)
    N = z.size
    c = sum(L.rho * L.cp * wi for L, wi in zip(layers, w))
    K = np.zeros((N, N))
    for k, h, i, _ in elem:
        k = int(k)
        g = layers[int(i)].kappa / h
        K[k, k] += g
        K[k + 1, k + 1] += g
        K[k, k + 1] -= g
        K[k + 1, k] -= g
    return np.asarray(c, dtype=float), K


_GP = np.array([-1.0, 1.0]) / np.sqrt(3.0)


def quad_conduction(X: Array) -> tuple[Array, Array]:
    """Bilinear-quad in-plane conduction matrices for unit κ·t, and areas.

    X : (n_e, 4, 3) nodal coordinates of flat quads (counter-clockwise in their plane).
    Returns (Ke (n_e, 4, 4) [W/K per W/(m K)·m], area (n_e,) [m²]); 2×2 Gauss quadrature.
    """
    X = np.asarray(X, dtype=float)
    e1 = X[:, 1] - X[:, 0]
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    n = np.cross(X[:, 2] - X[:, 0], X[:, 3] - X[:, 1])
    n /= np.linalg.norm(n, axis=1)[:, None]
    e2 = np.cross(n, e1)
    d = X - X[:, :1]
    xy = np.stack([np.einsum("eij,ej->ei", d, e1), np.einsum("eij,ej->ei", d, e2)], -1)
    Ke = np.zeros((X.shape[0], 4, 4))
    area = np.zeros(X.shape[0])
    sx = np.array([-1.0, 1.0, 1.0, -1.0])
    sy = np.array([-1.0, -1.0, 1.0, 1.0])
    for a in _GP:
        for b in _GP:
            dN = np.stack([0.25 * sx * (1 + sy * b), 0.25 * sy * (1 + sx * a)])  # (2, 4)
            J = np.einsum("ai,eij->eaj", dN, xy)  # (e, 2, 2)
            det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
            if np.any(det <= 0.0):
                raise ValueError("degenerate or inverted quad in conduction assembly")
            Jinv = np.stack([np.stack([J[:, 1, 1], -J[:, 0, 1]], -1),
                             np.stack([-J[:, 1, 0], J[:, 0, 0]], -1)], 1) / det[:, None, None]
            G = np.einsum("eab,bi->eai", Jinv, dN)  # (e, 2, 4)
            Ke += np.einsum("eai,eaj->eij", G, G) * det[:, None, None]
            area += det
    return Ke, area


@dataclass
class ThermalHistory:
    """Recorded temperature history. ``T`` is (n_rec, n_dof) (full-order nodal temperatures).

    ``heat_input`` is the time integral of the (held) net surface heat rate [J];
    ``a`` holds the POD coordinates (n_rec, n_modes) for ROM runs (else None).
    """

    t: Array
    T: Array
    heat_input: float = 0.0
    a: Array | None = None
    wall_time_s: float = 0.0
    #: deformed-heating runs (``march(deformation=...)``): the last nodal displacement the
    #: flux was evaluated on, (n_struct_nodes, 3) [m], and the number of shape updates
    displacement: Array | None = None
    n_deformation_updates: int = 0


def _steps(duration: float, dt: float, every: float | None, what: str) -> int:
    if every is None or every <= dt * (1 + 1e-9):
        return 1
    r = every / dt
    if abs(r - round(r)) > 1e-6 * r:
        raise ValueError(f"{what} = {every} must be an integer multiple of dt = {dt}")
    return int(round(r))


def _n_steps(duration: float, dt: float) -> int:
    if not (dt > 0 and duration >= 0):
        raise ValueError(f"need dt > 0 and duration >= 0 (got dt={dt}, duration={duration})")
    n = duration / dt
    if abs(n - round(n)) > 1e-6 * max(n, 1.0):
        raise ValueError(f"duration = {duration} must be an integer multiple of dt = {dt}")
    return int(round(n))


def check_finite(T: Array, t: float) -> None:
    """Raise ThermalDivergenceError if T has non-finite or non-physical values."""
    lo, hi = float(np.min(T)), float(np.max(T))
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi > T_SANITY_MAX or lo < T_SANITY_MIN:
        raise ThermalDivergenceError(
            f"thermal solution diverged at t = {t:.4g} s: T in [{lo:.6g}, {hi:.6g}] K is outside "
            f"the sanity range [{T_SANITY_MIN}, {T_SANITY_MAX}] K or non-finite; reduce dt or "
            "refresh_dt, or check the flight condition")


class FlightSchedule:
    """Turns a flight argument (tuple or callable t -> tuple) into cached PreparedHeating."""

    def __init__(self, surface: SurfaceFlow, flight: Flight | Callable[[float], Flight]):
        self.surface = surface
        self.flight = flight
        self._key: tuple[float, float, float] | None = None
        self._prep: PreparedHeating | None = None

    def at(self, t: float) -> PreparedHeating:
        f = self.flight(t) if callable(self.flight) else self.flight
        key = (float(f[0]), float(f[1]), float(f[2]))
        if key != self._key:
            self._prep = self.surface.prepare(freestream(key[0], key[1]), key[2])
            self._key = key
        assert self._prep is not None
        return self._prep


@dataclass(eq=False)
class ThermalModel:
    """Assembled full-order thermal model. See the module docstring for the discretisation.

    Attributes
    ----------
    mesh, surface : structural mesh and outer panel geometry
    layers : (shield, insulation, skin, web) :class:`ThermalLayer`
    C : (n_dof,) lumped capacity [J/K];  K : (n_dof, n_dof) CSR conductance [W/K]
    B : (n_dof, n_panels) CSR flux input [W per W/m²]
    P_wall : (n_panels, n_dof) CSR panel wall temperature (mean of outer nodes)
    L_shield, L_skin : (n_struct_nodes, n_dof) CSR layer-mean temperature maps
    skin_nodes : structural ids of the stacks; stack_dof : (n_skin_nodes, N) DOF ids
    web_nodes : structural ids of web-interior nodes; web_dof : their DOF ids
    outer_dofs : stack_dof[:, 0]
    refresh_dt : default flux refresh interval [s]
    """

    mesh: SurfaceMesh
    surface: SurfaceFlow
    layers: tuple[ThermalLayer, ...]
    C: Array
    K: sp.csr_matrix
    B: sp.csr_matrix
    P_wall: sp.csr_matrix
    L_shield: sp.csr_matrix
    L_skin: sp.csr_matrix
    skin_nodes: NDArray[np.int64]
    stack_dof: NDArray[np.int64]
    web_nodes: NDArray[np.int64]
    web_dof: NDArray[np.int64]
    refresh_dt: float = 0.1
    _lu_cache: dict = field(default_factory=dict, repr=False)

    # -- pickling: SuperLU objects are not picklable ----------------------------------
    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_lu_cache"] = {}
        return state

    @property
    def n_dof(self) -> int:
        return int(self.C.size)

    @property
    def n_panels(self) -> int:
        return self.surface.n_panels

    @property
    def outer_dofs(self) -> NDArray[np.int64]:
        return self.stack_dof[:, 0]

    def uniform(self, T0: float) -> Array:
        """Uniform temperature field [K]."""
        return np.full(self.n_dof, float(T0))

    def wall_temperature(self, T: Array) -> Array:
        """Outer-surface (heat-shield) temperature per panel [K] (mean of its 4 outer nodes)."""
        return self.P_wall @ T

    def layer_temperatures(self, T: Array) -> dict[str, Array]:
        """Thickness-averaged shield and skin temperature at every structural node [K].

        ``shield``/``skin`` are (n_struct_nodes,) arrays (trapezoid-weighted layer means);
        web-interior nodes get their own temperature in both.
        """
        return {"shield": self.L_shield @ T, "skin": self.L_skin @ T}

    def energy(self, T: Array) -> float:
        """Stored thermal energy Σ C_i T_i [J] (relative to 0 K)."""
        return float(self.C @ T)

    def min_max(self, T: Array) -> dict[str, tuple[float, float]]:
        """(min, max) nodal temperature overall and per layer ('all','shield','insulation',
        'skin','web') [K]."""
        T = np.asarray(T)
        out = {"all": (float(T.min()), float(T.max()))}
        z, w, _ = stack_weights(self.layers[:3])
        for i, name in enumerate(("shield", "insulation", "skin")):
            ks = np.flatnonzero(w[i] > 0)
            v = T[self.stack_dof[:, ks]]
            out[name] = (float(v.min()), float(v.max()))
        if self.web_dof.size:
            v = T[self.web_dof]
            out["web"] = (float(v.min()), float(v.max()))
        return out

    def min_temperature(self, T: Array) -> float:
        return float(np.min(T))

    def max_temperature(self, T: Array) -> float:
        return float(np.max(T))

    def heat_rate(self, T: Array, prep: PreparedHeating) -> Array:
        """Nodal heat rate B q(T_w) [W] for a prepared flight condition."""
        return self.B @ prep.net_flux(self.wall_temperature(T))

    def _factor(self, dt: float, theta: float):
        key = (float(dt), float(theta))
        lu = self._lu_cache.get(key)
        if lu is None:
            A = (sp.diags(self.C / dt) + theta * self.K).tocsc()
            lu = splu(A)
            self._lu_cache[key] = lu
        return lu

    def march(
        self,
        T0: Array | float,
        duration: float,
        dt: float,
        flight: Flight | Callable[[float], Flight],
        refresh_dt: float | None = None,
        record_every: float | None = None,
        scheme: str = "backward_euler",
        deformation: Callable[[Array], Array] | None = None,
        deform_every: float | None = None,
    ) -> ThermalHistory:
        """March the transient conduction from T0 over ``duration`` with steps ``dt``.

        Parameters
        ----------
        T0 : (n_dof,) initial temperatures or a scalar (uniform) [K]
        flight : (mach, altitude_m, alpha_net [rad]) or a callable ``t -> (mach, h, α_net)``
            evaluated at every flux refresh
        refresh_dt : flux refresh interval (default ``self.refresh_dt``); values ≤ dt refresh
            every step, otherwise it must be a multiple of dt
        record_every : recording interval (multiple of dt; default every step); t = 0 and
            the final time are always recorded
        scheme : "backward_euler" or "crank_nicolson"
        deformation : optional heating on the elastic shape: a callable ``T -> u`` giving
            the (n_struct_nodes, 3) nodal displacement [m] of ``self.mesh`` at the
            temperatures T (e.g. :func:`hsv_gym.thermal.deformed.thermal_deformation`, the
            static thermoelastic solution). It is evaluated at t = 0 and then every
            ``deform_every`` seconds; the panel normals are rebuilt from X + u
            (:func:`hsv_gym.thermal.heating.deformed_surface_flow`) and the flux of the
            following refreshes uses them until the next update. None (default): the
            undeformed panels (rigid α_net only).
        deform_every : shape update interval [s] (default: every flux refresh); a multiple
            of the flux refresh interval
        """
        import time

        w0 = time.perf_counter()
        theta = {"backward_euler": 1.0, "crank_nicolson": 0.5}.get(scheme)
        if theta is None:
            raise ValueError(f"scheme = {scheme!r}; use 'backward_euler' or 'crank_nicolson'")
        T = self.uniform(float(T0)) if np.ndim(T0) == 0 else np.array(T0, dtype=float)
        if T.shape != (self.n_dof,):
            raise ValueError(f"T0 has shape {T.shape}; expected ({self.n_dof},)")
        check_finite(T, 0.0)
        n = _n_steps(duration, dt)
        n_ref = _steps(duration, dt, self.refresh_dt if refresh_dt is None else refresh_dt,
                       "refresh_dt")
        n_rec = _steps(duration, dt, record_every, "record_every")
        n_def = 0
        if deformation is not None:
            n_def = (n_ref if deform_every is None
                     else _steps(duration, dt, deform_every, "deform_every"))
            if n_def % n_ref:
                raise ValueError(f"deform_every = {deform_every} must be a multiple of the "
                                 f"flux refresh interval {n_ref * dt:g} s")
        elif deform_every is not None:
            raise ValueError("deform_every only applies with a deformation callable")
        lu = self._factor(dt, theta)
        Cdt = self.C / dt
        Kex = (1.0 - theta) * self.K if theta < 1.0 else None
        sched = FlightSchedule(self.surface, flight)
        ts, Ts = [0.0], [T.copy()]
        q_in = 0.0
        rhs_q = np.zeros(self.n_dof)
        u_def: Array | None = None
        n_upd = 0
        for i in range(n):
            t = i * dt
            if i % n_ref == 0:
                if i:
                    check_finite(T, t)
                if n_def and i % n_def == 0:
                    u_def = np.asarray(deformation(T), dtype=float)  # type: ignore[misc]
                    sched = FlightSchedule(
                        deformed_surface_flow(self.surface, self.mesh, u_def), flight)
                    n_upd += 1
                prep = sched.at(t)
                qp = prep.net_flux(self.wall_temperature(T))
                rhs_q = self.B @ qp
                Q = float(self.surface.area @ qp)
            rhs = Cdt * T + rhs_q
            if Kex is not None:
                rhs -= Kex @ T
            T = lu.solve(rhs)
            q_in += Q * dt
            if (i + 1) % n_rec == 0 or i + 1 == n:
                ts.append((i + 1) * dt)
                Ts.append(T.copy())
        check_finite(T, n * dt)
        return ThermalHistory(t=np.array(ts), T=np.array(Ts), heat_input=q_in,
                              wall_time_s=time.perf_counter() - w0, displacement=u_def,
                              n_deformation_updates=n_upd)


def build_thermal_model(cfg: HsvConfig, mesh: SurfaceMesh | None = None, *,
                        transition_ratio: float = 2.0) -> ThermalModel:
    """Assemble the full-order thermal model for ``cfg`` (mesh built from cfg if omitted).

    ``transition_ratio``: end/onset Reynolds number of the laminar-turbulent blending zone
    (:mod:`.heating`; 1 = abrupt switch).
    """
    if mesh is None:
        mesh = build_mesh(cfg.geometry, cfg.mesh)
    shield, ins, skin, web = table1_layers(cfg)
    stack = (shield, ins, skin)
    surface = build_surface_flow(mesh, cfg.layup.emissivity, cfg.thermal.transition_reynolds,
                                 transition_ratio)
    z, w, elem = stack_weights(stack)
    N = z.size
    n_struct = mesh.n_nodes

    skin_nodes = np.asarray(mesh.node_sets["skin"], dtype=np.int64)
    web_nodes = np.asarray(mesh.node_sets["web"], dtype=np.int64)
    ns = skin_nodes.size
    stack_pos = np.full(n_struct, -1, dtype=np.int64)
    stack_pos[skin_nodes] = np.arange(ns)
    stack_dof = np.arange(ns * N, dtype=np.int64).reshape(ns, N)
    web_dof = ns * N + np.arange(web_nodes.size, dtype=np.int64)
    n_dof = ns * N + web_nodes.size
    inner_dof = np.full(n_struct, -1, dtype=np.int64)  # structural node -> inner dof
    inner_dof[skin_nodes] = stack_dof[:, -1]
    inner_dof[web_nodes] = web_dof

    # ---- skin quads: nodal areas, in-plane conduction ------------------------------
    sq = mesh.quads[surface.elements]
    Ke_s, area_s = quad_conduction(mesh.nodes[sq])
    node_area = np.zeros(ns)
    np.add.at(node_area, stack_pos[sq].ravel(), np.repeat(area_s / 4.0, 4))

    rows, cols, vals = [], [], []
    # through-thickness
    for k, h, li, _ in elem:
        k = int(k)
        g = stack[int(li)].kappa / h * node_area
        a, b = stack_dof[:, k], stack_dof[:, k + 1]
        rows += [a, b, a, b]
        cols += [a, b, b, a]
        vals += [g, g, -g, -g]
    # in-plane, shield and skin layers
    sp_idx = stack_pos[sq]  # (n_p, 4)
    for li in (0, 2):
        L = stack[li]
        for k in np.flatnonzero(w[li] > 0):
            d = stack_dof[sp_idx, k]  # (n_p, 4)
            scale = L.kappa * w[li][k]
            rows.append(np.repeat(d, 4, axis=1).ravel())
            cols.append(np.tile(d, (1, 4)).ravel())
            vals.append((scale * Ke_s).ravel())
    # webs
    wq = mesh.quads[mesh.web_elements]
    C = np.zeros(n_dof)
    if wq.size:
        Ke_w, area_w = quad_conduction(mesh.nodes[wq])
        d = inner_dof[wq]
        if np.any(d < 0):
            raise RuntimeError("web quad node without a thermal DOF (internal error)")
        rows.append(np.repeat(d, 4, axis=1).ravel())
        cols.append(np.tile(d, (1, 4)).ravel())
        vals.append((web.kappa * web.thickness * Ke_w).ravel())
        np.add.at(C, d.ravel(), np.repeat(web.rho * web.cp * web.thickness * area_w / 4.0, 4))
    K = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_dof, n_dof)
    )
    K.sum_duplicates()
    K = ((K + K.T) * 0.5).tocsr()

    # capacity of the stacks
    c_unit = sum(L.rho * L.cp * wi for L, wi in zip(stack, w))  # (N,) J/(m² K)
    C[stack_dof] += node_area[:, None] * np.asarray(c_unit)[None, :]
    if np.any(C <= 0):
        raise RuntimeError("non-positive lumped capacity (internal error)")

    # flux input and wall temperature maps
    n_p = surface.n_panels
    outer = stack_dof[sp_idx, 0]  # (n_p, 4)
    pcol = np.repeat(np.arange(n_p), 4)
    B = sp.csr_matrix((np.repeat(surface.area / 4.0, 4), (outer.ravel(), pcol)),
                      shape=(n_dof, n_p))
    P = sp.csr_matrix((np.full(4 * n_p, 0.25), (pcol, outer.ravel())), shape=(n_p, n_dof))

    def layer_map(li: int) -> sp.csr_matrix:
        ks = np.flatnonzero(w[li] > 0)
        wk = w[li][ks] / stack[li].thickness
        r = np.concatenate([np.repeat(skin_nodes, ks.size), web_nodes])
        c = np.concatenate([stack_dof[:, ks].ravel(), web_dof])
        v = np.concatenate([np.tile(wk, ns), np.ones(web_nodes.size)])
        return sp.csr_matrix((v, (r, c)), shape=(n_struct, n_dof))

    return ThermalModel(
        mesh=mesh, surface=surface, layers=(shield, ins, skin, web), C=C, K=K, B=B, P_wall=P,
        L_shield=layer_map(0), L_skin=layer_map(2), skin_nodes=skin_nodes, stack_dof=stack_dof,
        web_nodes=web_nodes, web_dof=web_dof, refresh_dt=float(cfg.time.dt_at),
    )


# ------------------------------------------------------------------ 1-D verification
@dataclass(eq=False)
class Slab1D:
    """1-D multilayer slab of unit area built with the same stack routines as the FOM.

    Node 0 is the heated outer face, node N−1 the (adiabatic) back face.
    """

    layers: tuple[ThermalLayer, ...]
    z: Array
    C: Array
    K: Array

    def march(self, T0: float | Array, duration: float, dt: float,
              flux: Callable[[float, float], float], refresh_dt: float | None = None,
              record_every: float | None = None, scheme: str = "backward_euler",
              ) -> ThermalHistory:
        """March with surface flux ``flux(t, T_surface)`` [W/m²] held over each refresh."""
        from scipy.linalg import lu_factor, lu_solve

        theta = {"backward_euler": 1.0, "crank_nicolson": 0.5}[scheme]
        T = np.full(self.z.size, float(T0)) if np.ndim(T0) == 0 else np.array(T0, float)
        n = _n_steps(duration, dt)
        n_ref = _steps(duration, dt, refresh_dt, "refresh_dt")
        n_rec = _steps(duration, dt, record_every, "record_every")
        A = lu_factor(np.diag(self.C / dt) + theta * self.K)
        Kex = (1.0 - theta) * self.K
        ts, Ts, q_in, q = [0.0], [T.copy()], 0.0, 0.0
        for i in range(n):
            if i % n_ref == 0:
                q = float(flux(i * dt, float(T[0])))
            rhs = self.C / dt * T - Kex @ T
            rhs[0] += q
            T = lu_solve(A, rhs)
            q_in += q * dt
            if (i + 1) % n_rec == 0 or i + 1 == n:
                ts.append((i + 1) * dt)
                Ts.append(T.copy())
        check_finite(T, n * dt)
        return ThermalHistory(t=np.array(ts), T=np.array(Ts), heat_input=q_in)


def build_slab(layers: Sequence[ThermalLayer]) -> Slab1D:
    """Unit-area 1-D stack (lumped capacity, linear elements) for verification."""
    z, _, _ = stack_weights(layers)
    c, K = _stack_1d(layers)
    return Slab1D(layers=tuple(layers), z=z, C=c, K=K)
