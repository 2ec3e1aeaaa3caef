"""Aerothermal surface boundary condition of the control surface (Sec. II).

For every outer skin panel (a planar top or bottom skin quad of the double wedge) the
inviscid boundary-layer edge state is found by the **shock-expansion method in the x–z
plane**, then the convective heat flux and skin friction by Eckert's reference-
temperature method (:func:`hsv_gym.flow.eckert_heating`), and the heat shield re-radiates
``ε σ T_w⁴`` (ε = ``cfg.layup.emissivity`` = 0.85, Sec. III.B) to a 0 K background.

Flow geometry
-------------
Body axes: x aft, y outboard, z up. The free stream meets the surface at the net angle
α_net = α + δ (Eq. 37) with direction ``V̂ = (cos α_net, 0, sin α_net)`` relative to the
body. A panel with outward unit normal n̂ turns the flow by ``θ = asin(−V̂·n̂)``
(θ > 0 compression, e.g. the bottom front facet ``θ = α_net + φ`` with φ the wedge
half-angle).

* front facets (the planar facet at the leading edge of each surface and strip): weak
  oblique shock (θ > 0) or Prandtl–Meyer expansion (θ < 0) from the free stream;
* every further facet: Prandtl–Meyer expansion (or, for a concave kink, a shock) from
  the state of the facet just upstream on the *same* surface and spanwise strip, through
  the kink turning ``θ − θ_upstream`` (= −2φ at the ridge of the double wedge; one
  turning per chordwise column on the biconvex section, the classical shock-expansion
  solution of a biconvex airfoil).

Strip assumption: leading-edge sweep is neglected — the flow is treated as two-
dimensional in the x–z plane (no spanwise flow, no swept-edge normal-Mach reduction, no
leading-edge bluntness/stagnation heating). The spanwise component of n̂ only enters
through the dot product ``V̂·n̂``.  The running length x is the streamwise distance of the
panel centroid from the local leading edge (:meth:`SurfaceMesh.running_length`).

Transition
----------
The boundary layer is laminar below the edge Reynolds number ``Re_x = ρ_e U_e x / μ_e =
Re_tr`` (``cfg.thermal.transition_reynolds``) and fully turbulent above ``r_tr · Re_tr``
(``transition_ratio``, default 2); in between the laminar and turbulent (1/7-power law)
skin friction and heat flux are blended with an intermittency ``γ = s(ln(Re_x/Re_tr) /
ln r_tr)``, ``s(u) = 3u² − 2u³`` (smoothstep, 0 ≤ γ ≤ 1):
``q = (1−γ) q_lam + γ q_turb``, ``cf = (1−γ) cf_lam + γ cf_turb`` (each with its own
recovery factor). Why not the abrupt switch of :func:`hsv_gym.flow.eckert_heating`:
(i) hypersonic transition zones are long (end of transition at roughly twice the onset
Reynolds number, cf. Schneider, J. Spacecraft Rockets 36(1), 1999), and (ii) an abrupt
front that moves across the chord with M and h is a spatial discontinuity that a POD basis
of ten runs cannot represent: with the abrupt switch the held-out L∞ error of the
thermal ROM (paper config, 10 LHS runs, M 6.5/2°/35 km held out) is 28 % (projection
error 25 %, even with 64 modes or 40 runs); with the blended zone it is 6–13 % with 10 runs
and 1–2 % with 20–40 runs. With an all-laminar boundary layer it is 0.06 %.
``transition_ratio = 1`` reproduces the abrupt switch exactly.

Skin friction
-------------
``cf`` is referenced to the **edge** dynamic pressure ``q_edge = ½ ρ_e U_e²``, i.e. the
wall shear stress is ``τ_w = cf · q_edge`` acting along the local flow direction (the
projection of V̂ on the panel plane) — this is what the aero-loads model consumes.

Hot path
--------
The edge state depends only on the flight condition, not on the wall temperature, so
:meth:`SurfaceFlow.prepare` evaluates it once per flight condition and returns a
:class:`PreparedHeating` whose :meth:`PreparedHeating.net_flux` evaluates only the
T_w-dependent part of Eckert's method (``T*``, ``ρ*``, ``μ*``, ``Re*``, ``cf*``) — the same
formulas as :func:`hsv_gym.flow.eckert_heating` (checked to 1e-12 in the tests), without
argument validation, for the 0.1 s flux refresh of the thermal FOM/ROM.

References
----------
Anderson, "Hypersonic and High-Temperature Gas Dynamics", 2nd ed., AIAA 2006, §6.9
(reference temperature) and §14 (shock-expansion method).
Eckert, J. Aero. Sci. 22(8), 1955.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hsv_gym.atmosphere import FreeStream, freestream, sutherland_viscosity
from hsv_gym.flow import (
    SIGMA_SB,
    EdgeState,
    HeatingResult,
    eckert_heating,
    expansion,
    local_edge_state,
    oblique_shock,
)
from hsv_gym.structure.mesh import SurfaceMesh

__all__ = [
    "SurfaceFlow",
    "PreparedHeating",
    "SurfaceHeating",
    "build_surface_flow",
    "deformed_surface_flow",
    "panel_normals",
    "panel_edge_states",
    "surface_heating",
    "flow_direction",
]

Array = NDArray[np.float64]


def flow_direction(alpha_net: float) -> Array:
    """Unit free-stream velocity direction in body axes, ``(cos α, 0, sin α)``."""
    return np.array([np.cos(alpha_net), 0.0, np.sin(alpha_net)])


@dataclass(frozen=True, eq=False)
class SurfaceFlow:
    """Precomputed geometry of the outer skin panels (one per top/bottom skin quad).

    Attributes
    ----------
    elements : (n_panels,) indices into ``mesh.quads`` of the skin quads, in the order of
        ``mesh.skin_elements``.
    nodes : (n_panels, 4) structural node ids of each panel.
    normal : (n_panels, 3) outward unit normals.
    area : (n_panels,) panel areas [m²].
    centroid : (n_panels, 3) [m].
    x_run : (n_panels,) running length of the centroid from the leading edge [m].
    surface : (n_panels,) PART_TOP or PART_BOTTOM.
    front : (n_panels,) bool, panel on the leading-edge facet of its surface and strip.
    partner : (n_panels,) the last panel of the upstream facet of the same surface and
        spanwise strip, from whose state an aft panel turns (itself for front panels).
    chord_fraction : (n_panels,) chord fraction ξ of the panel centroid.
    emissivity : heat-shield emissivity [-].
    transition_reynolds : edge Re_x at the onset of transition.
    transition_ratio : Re_x at the end of transition / onset (≥ 1; 1 = abrupt).
    """

    elements: NDArray[np.int64]
    nodes: NDArray[np.int64]
    normal: Array
    area: Array
    centroid: Array
    x_run: Array
    surface: NDArray[np.int64]
    front: NDArray[np.bool_]
    partner: NDArray[np.int64]
    chord_fraction: Array
    emissivity: float = 0.85
    transition_reynolds: float = 1.0e6
    transition_ratio: float = 2.0

    def intermittency(self, Re_x: Array) -> Array:
        """Turbulent intermittency γ(Re_x) in [0, 1] (see module docstring)."""
        Re_x = np.asarray(Re_x, dtype=float)
        if self.transition_ratio <= 1.0:
            return (Re_x >= self.transition_reynolds).astype(float)
        u = np.log(np.maximum(Re_x, 1e-300) / self.transition_reynolds)
        u = np.clip(u / np.log(self.transition_ratio), 0.0, 1.0)
        return u * u * (3.0 - 2.0 * u)

    @property
    def n_panels(self) -> int:
        return int(self.elements.size)

    @functools.cached_property
    def facets(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_],
                              NDArray[np.int64]]:
        """Planar facets: panels with the same normal (to 1e-12) reached through the same
        chain of upstream facets. Returns (rep (G,) a panel of each facet, inv (n_panels,)
        facet of each panel, front (G,), partner (G,) the upstream facet an aft facet turns
        from). Facets are numbered in chord order, so every facet's partner precedes it
        (the order :func:`hsv_gym.flow_kernels.facet_states` marches in)."""
        nkey = np.unique(np.round(self.normal, 12), axis=0, return_inverse=True)[1].ravel()
        # a facet is a normal reached through one chain of upstream facets: ids are given
        # in chord order, keyed on (normal, the partner's facet id), so two strips that
        # reach the same normal through different upstream histories stay apart
        ids: dict[tuple[int, int], int] = {}
        inv = np.empty(self.n_panels, dtype=np.int64)
        first: list[int] = []
        for p in np.lexsort((np.arange(self.n_panels), self.chord_fraction)):
            up = -1 if self.front[p] else int(inv[self.partner[p]])
            k = (int(nkey[p]), up)
            if k not in ids:
                ids[k] = len(first)
                first.append(int(p))
            inv[p] = ids[k]
        rep = np.asarray(first, dtype=np.int64)
        front = self.front[rep].copy()
        partner = inv[self.partner[rep]]
        if np.any(partner[~front] >= np.flatnonzero(~front)):
            raise RuntimeError("facet partners not upstream of their facets (internal error)")
        return rep.astype(np.int64), inv.astype(np.int64), front, partner.astype(np.int64)

    def turning_angles(self, alpha_net: float) -> Array:
        """Flow-turning angle θ = asin(−V̂·n̂) of every panel [rad] (> 0 compression)."""
        return np.arcsin(np.clip(-(self.normal @ flow_direction(alpha_net)), -1.0, 1.0))

    def prepare(self, fs: FreeStream, alpha_net: float) -> PreparedHeating:
        """Edge states for a flight condition, ready for fast flux evaluation."""
        edge = panel_edge_states(self, fs, alpha_net)
        return PreparedHeating(self, fs, float(alpha_net), edge)


def panel_normals(X: Array) -> tuple[Array, Array]:
    """Outward unit normals (n, 3) and areas (n,) [m²] of quads with corners X (n, 4, 3) [m]
    (diagonal cross product; exact for planar quads, the mean plane otherwise)."""
    cr = np.cross(X[:, 2] - X[:, 0], X[:, 3] - X[:, 1])
    nrm = np.linalg.norm(cr, axis=1)
    return cr / nrm[:, None], 0.5 * nrm


def _strip_chain(normal: Array, surface: NDArray[np.int64], xi_c: Array, eta_c: Array
                 ) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
    """Front flags and upstream partners of the panels (see :class:`SurfaceFlow`).

    Panels are grouped in strips (same surface and spanwise station), each sorted from the
    leading edge; consecutive panels of a strip with equal normals (to 1e-12) form one facet.
    Panels of the first facet of a strip are front panels; every other panel's partner is
    the last panel of the facet just upstream (a deformed surface, where every panel has its
    own normal, gives single-panel facets and the partner is the previous panel).
    """
    n = normal.shape[0]
    strip = np.unique(np.column_stack([surface, np.round(eta_c, 9)]), axis=0,
                      return_inverse=True)[1].ravel()
    order = np.lexsort((xi_c, strip))
    same_facet = np.zeros(n, dtype=bool)  # panel continues the facet of the previous
    same_facet[1:] = (strip[order[1:]] == strip[order[:-1]]) & np.all(
        np.abs(normal[order[1:]] - normal[order[:-1]]) < 1e-12, axis=1)
    first = np.concatenate([[True], strip[order[1:]] != strip[order[:-1]]])
    front = np.zeros(n, dtype=bool)
    partner = np.arange(n)
    upstream = -1
    for pos, k in enumerate(order):  # one pass over the panels (a few thousand at most)
        if first[pos]:
            front[k], upstream, last = True, -1, k
        elif same_facet[pos]:
            front[k] = upstream < 0
        else:
            upstream = last
        if not front[k]:
            partner[k] = upstream
        last = k
    if np.any(partner[~front] == np.flatnonzero(~front)):
        raise ValueError("mesh has aft skin panels without an upstream facet on the same "
                         "surface and strip")
    return front, partner.astype(np.int64)


def build_surface_flow(
    mesh: SurfaceMesh, emissivity: float = 0.85, transition_reynolds: float = 1.0e6,
    transition_ratio: float = 2.0,
) -> SurfaceFlow:
    """Panel geometry of the top/bottom skin quads of ``mesh``."""
    el = np.asarray(mesh.skin_elements, dtype=np.int64)
    quads = mesh.quads[el]
    X = mesh.nodes[quads]  # (n, 4, 3)
    normal, area = panel_normals(X)
    cen = X.mean(axis=1)
    x_run = mesh.running_length(cen)
    surface = mesh.part[el].astype(np.int64)
    xi_c = mesh.xi[quads].mean(axis=1)
    eta_c = mesh.eta[quads].mean(axis=1)
    front, partner = _strip_chain(normal, surface, xi_c, eta_c)
    return SurfaceFlow(
        elements=el,
        nodes=quads.astype(np.int64),
        normal=normal,
        area=area,
        centroid=cen,
        x_run=np.maximum(x_run, 0.0),
        surface=surface,
        front=front,
        partner=partner,
        chord_fraction=xi_c,
        emissivity=float(emissivity),
        transition_reynolds=float(transition_reynolds),
        transition_ratio=float(transition_ratio),
    )


def deformed_surface_flow(surface: SurfaceFlow, mesh: SurfaceMesh, displacement: Array
                          ) -> SurfaceFlow:
    """``surface`` with the panel normals of the displaced mesh ``X + u``.

    ``displacement`` : (n_nodes, 3) nodal translations u [m] of ``mesh`` (the mesh
    ``surface`` was built from). The normals (hence the turning angles θ = asin(−V̂·n̂)) and
    the facet chain (front flags, upstream partners; :func:`_strip_chain`) are rebuilt from
    X + u; areas, centroids, running lengths and chord fractions stay those of the
    undeformed mesh (the thermal model's flux input matrix B uses the undeformed areas,
    the change of a panel's area or running length is of second order in u). With u = 0
    the result equals ``surface`` bit for bit.
    """
    u = np.asarray(displacement, dtype=float)
    if u.shape != (mesh.n_nodes, 3):
        raise ValueError(f"displacement has shape {u.shape}; expected ({mesh.n_nodes}, 3)")
    if not np.all(np.isfinite(u)):
        raise ValueError("displacement must be finite")
    normal, _ = panel_normals((mesh.nodes + u)[surface.nodes])
    eta_c = mesh.eta[surface.nodes].mean(axis=1)
    front, partner = _strip_chain(normal, surface.surface, surface.chord_fraction, eta_c)
    return dataclasses.replace(surface, normal=normal, front=front, partner=partner)


def panel_edge_states(surface: SurfaceFlow, fs: FreeStream, alpha_net: float) -> EdgeState:
    """Boundary-layer edge state of every panel by the shock-expansion method.

    Panels of one planar facet share one solution: the compiled scalar kernels of
    :mod:`hsv_gym.flow_kernels` solve each facet of :attr:`SurfaceFlow.facets` once (four
    on the double wedge) and the states are scattered to the panels. Any failure (a
    detached shock, expansion to vacuum) reruns :func:`panel_edge_states_reference`,
    which raises the descriptive error.
    """
    from hsv_gym.flow_kernels import facet_states

    rep, inv, front, partner = surface.facets
    theta = surface.turning_angles(alpha_net)[rep]
    red = facet_states(theta, partner, front, float(fs.mach), float(fs.gamma))
    if not np.all(np.isfinite(red)):
        return panel_edge_states_reference(surface, fs, alpha_net)
    red = red[inv]
    g = fs.gamma
    M = red[:, 0]
    T = fs.T * red[:, 2]
    return EdgeState(M_e=M, p_e=fs.p * red[:, 1], T_e=T, rho_e=fs.rho * red[:, 3],
                     U_e=M * np.sqrt(g * fs.R * T), mu_e=sutherland_viscosity(T), gamma=g,
                     R=fs.R)


def panel_edge_states_reference(surface: SurfaceFlow, fs: FreeStream, alpha_net: float
                                ) -> EdgeState:
    """Per-panel shock-expansion edge states through :mod:`hsv_gym.flow` (the reference
    implementation of :func:`panel_edge_states`, with its validation and errors)."""
    theta = surface.turning_angles(alpha_net)
    g = fs.gamma
    front_edge = local_edge_state(fs, theta)  # valid for the front panels
    M = front_edge.M_e.copy()
    p = front_edge.p_e.copy()
    T = front_edge.T_e.copy()
    rho = front_edge.rho_e.copy()
    # aft panels turn the state of their upstream panel: march the chains level by level
    done = surface.front.copy()
    while not np.all(done):
        aft = np.flatnonzero(~done & done[surface.partner])
        if not aft.size:
            raise RuntimeError("panel partner chain without a front panel (internal error)")
        src = surface.partner[aft]
        turn = theta[aft] - theta[src]
        M1 = M[src]
        M2 = M1.copy()
        pr = np.ones_like(M1)
        Tr = np.ones_like(M1)
        rr = np.ones_like(M1)
        ex, co = turn < 0.0, turn > 0.0
        if np.any(ex):
            M2[ex], pr[ex], Tr[ex], rr[ex] = expansion(M1[ex], -turn[ex], g)
        if np.any(co):
            _, M2[co], pr[co], Tr[co], rr[co] = oblique_shock(M1[co], turn[co], g)
        M[aft] = M2
        p[aft] = p[src] * pr
        T[aft] = T[src] * Tr
        rho[aft] = rho[src] * rr
        done[aft] = True
    return EdgeState(
        M_e=M,
        p_e=p,
        T_e=T,
        rho_e=rho,
        U_e=M * np.sqrt(g * fs.R * T),
        mu_e=sutherland_viscosity(T),
        gamma=g,
        R=fs.R,
    )


@dataclass(frozen=True, eq=False)
class SurfaceHeating:
    """Result of :func:`surface_heating` (per panel arrays)."""

    q_net: Array
    cf: Array
    q_edge: Array
    edge: EdgeState
    heating: HeatingResult

    def __iter__(self):  # allows ``q_net, cf, q_edge, edge = surface_heating(...)``
        return iter((self.q_net, self.cf, self.q_edge, self.edge))


def surface_heating(
    surface: SurfaceFlow, fs: FreeStream, alpha_net: float, T_wall_panels: Array
) -> SurfaceHeating:
    """Net heat flux into the wall, skin friction and edge dynamic pressure per panel.

    Returns a :class:`SurfaceHeating` that unpacks as ``(q_net [W/m²], cf [-],
    q_edge [Pa], edge)``; ``q_net = q_conv − ε σ T_w⁴`` and ``τ_w = cf · q_edge``.
    Reference implementation through :func:`hsv_gym.flow.eckert_heating`.
    """
    edge = panel_edge_states(surface, fs, alpha_net)
    Tw = np.asarray(T_wall_panels, dtype=float)
    lam = eckert_heating(edge, surface.x_run, Tw, transition="laminar")
    turb = eckert_heating(edge, surface.x_run, Tw, transition="turbulent")
    gam = surface.intermittency(lam.Re_x)
    q_conv = (1.0 - gam) * lam.q_conv + gam * turb.q_conv
    cf = (1.0 - gam) * lam.cf + gam * turb.cf
    heat = HeatingResult(
        q_conv=q_conv, cf=cf, tau_w=(1.0 - gam) * lam.tau_w + gam * turb.tau_w,
        h_conv=(1.0 - gam) * lam.h_conv + gam * turb.h_conv,
        T_aw=(1.0 - gam) * lam.T_aw + gam * turb.T_aw, T_ref=lam.T_ref, Re_x=lam.Re_x,
        Re_ref=lam.Re_ref, turbulent=gam >= 0.5,
    )
    q_net = q_conv - surface.emissivity * SIGMA_SB * Tw**4
    q_edge = 0.5 * edge.rho_e * edge.U_e**2
    return SurfaceHeating(q_net=q_net, cf=cf, q_edge=q_edge, edge=edge, heating=heat)


class PreparedHeating:
    """Surface heating at a fixed flight condition; only the T_w-dependent part is evaluated.

    The flux and the friction come from the compiled panel kernels
    :func:`hsv_gym.flow_kernels.panel_constants` (once) and
    :func:`~hsv_gym.flow_kernels.flux_from_constants` (per call): Eckert reference
    temperature, ``Pr = 0.71``, laminar/turbulent Reynolds analogy blended by the
    intermittency, radiation;
    the same code the simulator's Δt_AT refresh and the thermal ROM march run; it is
    checked against :func:`hsv_gym.flow.eckert_heating` by the tests.
    """

    PR = 0.71

    def __init__(self, surface: SurfaceFlow, fs: FreeStream, alpha_net: float, edge: EdgeState):
        self.surface = surface
        self.fs = fs
        self.alpha_net = alpha_net
        self.edge = edge
        g = edge.gamma
        x = np.maximum(surface.x_run, 1.0e-3)
        Me2 = edge.M_e**2
        self.Re_x = edge.rho_e * edge.U_e * x / edge.mu_e
        self.gamma_tr = surface.intermittency(self.Re_x)
        self.turbulent = self.gamma_tr >= 0.5
        rec = 0.5 * (g - 1.0) * Me2
        self.T_aw_lam = edge.T_e * (1.0 + self.PR**0.5 * rec)
        self.T_aw_turb = edge.T_e * (1.0 + self.PR ** (1.0 / 3.0) * rec)
        gt = self.gamma_tr
        self.T_aw = (1.0 - gt) * self.T_aw_lam + gt * self.T_aw_turb
        self.q_edge = 0.5 * edge.rho_e * edge.U_e**2
        self._eps_sigma = surface.emissivity * SIGMA_SB
        n = surface.n_panels
        self.edge6 = np.ascontiguousarray(np.column_stack([
            np.broadcast_to(v, (n,)) for v in (edge.M_e, edge.p_e, edge.T_e, edge.rho_e,
                                               edge.U_e, edge.mu_e)]), dtype=float)
        from hsv_gym.flow_kernels import N_HEAT_CONST, panel_constants

        #: per-panel constants of the compiled flux (flow_kernels.panel_constants)
        self.constants = np.empty((n, N_HEAT_CONST))
        panel_constants(self.edge6, np.arange(n), np.ascontiguousarray(surface.x_run,
                                                                        dtype=float),
                        float(edge.R), float(g), float(surface.transition_reynolds),
                        float(surface.transition_ratio), self.constants)

    def flux_and_shear(self, T_wall: Array) -> tuple[Array, Array]:
        """(net wall flux q [W/m²], positive into the wall; skin-friction shear τ_w [Pa])."""
        from hsv_gym.flow_kernels import flux_from_constants

        n = self.surface.n_panels
        Tw = np.ascontiguousarray(np.broadcast_to(np.asarray(T_wall, dtype=float), (n,)))
        q, tau = np.empty(n), np.empty(n)
        flux_from_constants(self.constants, Tw, float(self._eps_sigma), q, tau)
        return q, tau

    def net_flux(self, T_wall: Array) -> Array:
        """q_conv − ε σ T_w⁴ [W/m²] (positive into the wall)."""
        return self.flux_and_shear(T_wall)[0]

    def convective_flux(self, T_wall: Array) -> Array:
        """q_conv [W/m²] (intermittency-blended laminar/turbulent)."""
        Tw = np.asarray(T_wall, dtype=float)
        Tw2 = Tw * Tw
        return self.net_flux(Tw) + self._eps_sigma * Tw2 * Tw2

    def skin_friction(self, T_wall: Array) -> tuple[Array, Array]:
        """(cf referenced to q_edge [-], τ_w [Pa])."""
        tau = self.flux_and_shear(T_wall)[1]
        return tau / self.q_edge, tau


def prepared_for(surface: SurfaceFlow, mach: float, altitude_m: float,
                 alpha_net: float) -> PreparedHeating:
    """Shorthand: ``surface.prepare(freestream(mach, altitude_m), alpha_net)``."""
    return surface.prepare(freestream(float(mach), float(altitude_m)), float(alpha_net))
