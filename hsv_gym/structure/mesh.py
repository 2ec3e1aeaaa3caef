"""Geometry and structured shell mesh of the all-movable control surface (Sec. III.B).

Axes (body): x aft along the root chord, y spanwise (outboard), z up. The root chord
lies on y = 0 with its leading edge at the origin.

Planform (Fig. 5)::

    x_LE(y) = y tan Λ_LE,      c(y) = c_r − y (tan Λ_LE − tan Λ_TE)

Section (the paper gives only "4 % chord between skins"; ``geometry.section``): the
skin mid-surfaces sit at ``z = ±h(ξ) τ c(y) / 2`` with ξ the chord fraction, τ the
thickness ratio and the depth profile h (max 1)

* ``double_wedge``: ``h = 1 − |2ξ − 1|`` (ridge at mid-chord);
* ``hexagonal``: ``h = min(ξ/a, 1, (1 − ξ)/a)`` with ramps of chord fraction
  ``a = section_ramp_fraction`` and a flat middle part;
* ``biconvex``: ``h = 4 ξ (1 − ξ)`` (parabolic arcs).

On a straight-tapered planform every line of constant ξ passes through the planform
apex, so each chordwise column of skin quads (and each facet of the wedge and hexagon)
is exactly planar: flat shell quads represent the section exactly at its grid lines.
Leading- and trailing-edge nodes are shared by the top and bottom skins.

Grid: the chordwise grid lines are the section kinks (and mid-chord), the spar stations
and, between them, uniform subdivisions of about ``1/n_chord``; the spanwise lines the rib
stations with subdivisions of about ``1/n_span`` (:func:`grid_lines`). Stations on the
uniform grid ``k/n`` give exactly the uniform grid.

Stiffeners (Fig. 8): spanwise spars at ``spar_chord_fractions`` and chordwise ribs at
``rib_span_fractions``, modelled as shell webs joining the skins; rib webs stop one
element short of the leading and trailing edges where the depth goes to zero.

Hinge line: the torque tube leaves the fuselage at the root mid-chord; the rotation δ
is about the axis parallel to y through ``(x_h, 0, 0)``, ``x_h = hinge_fraction · c_r``.
δ > 0 is leading edge up (Fig. 21), i.e. a positive rotation about +y.

Attachment region (the gray circle of Fig. 8): every node inside the planform ellipse
centred on the root hinge point with chordwise semi-axis ``attachment_radius`` and
spanwise semi-axis ``attachment_span`` (a torque tube running out along the hinge line;
a circle when both are equal). Root nodes (y = 0) are also restrained in y.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from hsv_gym.config import GeometryConfig, MeshConfig

__all__ = ["SurfaceMesh", "build_mesh", "grid_lines", "depth_profile", "section_kinks",
           "PART_TOP", "PART_BOTTOM", "PART_SPAR", "PART_RIB"]

PART_TOP, PART_BOTTOM, PART_SPAR, PART_RIB = 0, 1, 2, 3
PART_NAMES = {PART_TOP: "top_skin", PART_BOTTOM: "bottom_skin", PART_SPAR: "spar", PART_RIB: "rib"}


@dataclass(frozen=True, eq=False)
class SurfaceMesh:
    """Shell mesh of the control surface.

    Attributes
    ----------
    nodes : (n_nodes, 3) float, m
    quads : (n_elem, 4) int, node ids; skin quads are ordered so that the diagonal cross
        product points out of the body (into the flow).
    part : (n_elem,) int, one of PART_TOP, PART_BOTTOM, PART_SPAR, PART_RIB.
    xi, eta : (n_nodes,) chord and span fractions of each node (webs: of their foot).
    node_sets : name -> sorted node ids ("top", "bottom", "skin", "web", "le", "te",
        "tip", "root", "attachment").
    probes : paper node name -> node id ("node37" bottom/tip/LE, "node247" bottom/tip/
        mid-chord, "node475" bottom/tip/TE).
    hinge_point : (3,) point on the hinge axis (axis direction +y), m.
    geometry : the GeometryConfig it was built from.
    """

    nodes: np.ndarray
    quads: np.ndarray
    part: np.ndarray
    xi: np.ndarray
    eta: np.ndarray
    node_sets: dict[str, np.ndarray]
    probes: dict[str, int]
    hinge_point: np.ndarray
    geometry: GeometryConfig
    grid_shape: tuple[int, int] = field(default=(0, 0))

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_elem(self) -> int:
        return int(self.quads.shape[0])

    @cached_property
    def skin_elements(self) -> np.ndarray:
        """Indices of top and bottom skin quads (the outer surface panels)."""
        return np.flatnonzero((self.part == PART_TOP) | (self.part == PART_BOTTOM))

    @cached_property
    def web_elements(self) -> np.ndarray:
        return np.flatnonzero((self.part == PART_SPAR) | (self.part == PART_RIB))

    def chord_at(self, y: np.ndarray | float) -> np.ndarray:
        """Local chord c(y) [m]."""
        g = self.geometry
        return g.root_chord - np.asarray(y) * (np.tan(g.le_sweep) - np.tan(g.te_sweep))

    def leading_edge_x(self, y: np.ndarray | float) -> np.ndarray:
        return np.asarray(y) * np.tan(self.geometry.le_sweep)

    def running_length(self, points: np.ndarray) -> np.ndarray:
        """Streamwise distance from the leading edge of points (n, 3) [m]."""
        return points[:, 0] - self.leading_edge_x(points[:, 1])

    @cached_property
    def element_centroids(self) -> np.ndarray:
        return self.nodes[self.quads].mean(axis=1)


def section_kinks(geom: GeometryConfig) -> tuple[float, ...]:
    """Chord fractions where the section's depth profile has a kink (plus mid-chord)."""
    if geom.section == "hexagonal":
        a = geom.section_ramp_fraction
        return (a, 0.5, 1.0 - a)
    return (0.5,)


def depth_profile(geom: GeometryConfig, xi: np.ndarray) -> np.ndarray:
    """Depth profile h(ξ) of the section, max 1 (skin-to-skin depth = h τ c)."""
    xi = np.asarray(xi, dtype=float)
    if geom.section == "double_wedge":
        return 1.0 - np.abs(2.0 * xi - 1.0)
    if geom.section == "hexagonal":
        a = geom.section_ramp_fraction
        return np.minimum(np.minimum(xi / a, 1.0), (1.0 - xi) / a)
    if geom.section == "biconvex":
        return 4.0 * xi * (1.0 - xi)
    raise ValueError(f"geometry.section = {geom.section!r} is not one of "
                     "'double_wedge', 'hexagonal', 'biconvex'")


#: smallest distance between two distinct grid stations (chord or span fraction)
MIN_STATION_GAP = 1e-3


def grid_lines(stations: tuple[float, ...] | list[float], n: int) -> np.ndarray:
    """Grid lines on [0, 1] through all ``stations``, each interval between consecutive
    stations split uniformly into ``max(1, round(length · n))`` elements.

    Stations closer than 1e-9 are one line; stations 1e-9 to 1e-3 apart would make a
    sliver element and are refused (ValueError naming them)."""
    b = np.unique(np.concatenate([[0.0, 1.0], np.asarray(stations, dtype=float)]))
    b = b[np.concatenate([[True], np.diff(b) > 1e-9])]  # stations closer than 1e-9 merge
    b[0], b[-1] = 0.0, 1.0  # a station within 1e-9 of an edge merges into the edge
    gap = np.diff(b)
    if np.any(gap < MIN_STATION_GAP):
        k = int(np.argmin(gap))
        raise ValueError(f"grid stations {b[k]:.6g} and {b[k + 1]:.6g} are {gap[k]:.2g} "
                         f"apart (< {MIN_STATION_GAP:g}): stiffener stations, section kinks "
                         "(ramp ends, mid-chord) and the edges must coincide or be at least "
                         f"{MIN_STATION_GAP:g} apart")
    lines = [np.zeros(1)]
    for lo, hi in zip(b[:-1], b[1:]):
        k = max(1, int(np.rint((hi - lo) * n)))
        lines.append(np.linspace(lo, hi, k + 1)[1:])
    return np.concatenate(lines)


def build_mesh(geom: GeometryConfig, mesh: MeshConfig) -> SurfaceMesh:
    """Build the structured shell mesh (vectorised; no loops over nodes or elements)."""
    nw = mesh.n_web
    xi = grid_lines(tuple(geom.spar_chord_fractions) + section_kinks(geom), mesh.n_chord)
    eta = grid_lines(geom.rib_span_fractions, mesh.n_span)
    nc, ns = xi.size - 1, eta.size - 1
    spar_i = _grid_index(geom.spar_chord_fractions, xi)
    rib_j = _grid_index(geom.rib_span_fractions, eta)

    XI, ETA = np.meshgrid(xi, eta, indexing="ij")  # (nc+1, ns+1)
    y = ETA * geom.span
    c = geom.root_chord - y * (np.tan(geom.le_sweep) - np.tan(geom.te_sweep))
    x = y * np.tan(geom.le_sweep) + XI * c
    half_depth = 0.5 * geom.thickness_ratio * c * depth_profile(geom, XI)

    # --- node numbering -------------------------------------------------------------
    n_grid = (nc + 1) * (ns + 1)
    top_id = np.arange(n_grid).reshape(nc + 1, ns + 1)
    bot_id = np.full((nc + 1, ns + 1), -1)
    n_bot_interior = (nc - 1) * (ns + 1)
    bot_id[1:nc] = n_grid + np.arange(n_bot_interior).reshape(nc - 1, ns + 1)
    bot_id[0] = top_id[0]
    bot_id[nc] = top_id[nc]
    coords = [np.stack([x, y, half_depth], -1).reshape(-1, 3),
              np.stack([x[1:nc], y[1:nc], -half_depth[1:nc]], -1).reshape(-1, 3)]
    n_next = n_grid + n_bot_interior

    # interior web nodes on every (i, j) that carries a web: spars (all j) or ribs (inner i)
    web_mask = np.zeros((nc + 1, ns + 1), dtype=bool)
    web_mask[spar_i, :] = True
    web_mask[1:nc, rib_j] = True
    wi, wj = np.nonzero(web_mask)
    web_id = np.full((nc + 1, ns + 1, nw + 1), -1)
    web_id[:, :, 0] = bot_id
    web_id[:, :, nw] = top_id
    if nw > 1:
        n_w = wi.size * (nw - 1)
        ids = n_next + np.arange(n_w).reshape(wi.size, nw - 1)
        web_id[wi, wj, 1:nw] = ids
        frac = np.arange(1, nw) / nw  # from bottom to top
        zw = -half_depth[wi, wj][:, None] + 2.0 * half_depth[wi, wj][:, None] * frac[None, :]
        coords.append(np.stack([np.repeat(x[wi, wj], nw - 1), np.repeat(y[wi, wj], nw - 1),
                                zw.ravel()], -1))
        n_next += n_w
    nodes = np.concatenate(coords, axis=0)

    # node chord/span fractions
    node_xi = np.empty(n_next)
    node_eta = np.empty(n_next)
    for ids3 in (top_id, bot_id):
        node_xi[ids3] = XI
        node_eta[ids3] = ETA
    if nw > 1:
        inner = web_id[wi, wj, 1:nw]
        node_xi[inner] = XI[wi, wj][:, None]
        node_eta[inner] = ETA[wi, wj][:, None]

    # --- elements ---------------------------------------------------------------------
    I, J = np.meshgrid(np.arange(nc), np.arange(ns), indexing="ij")
    I, J = I.ravel(), J.ravel()
    top_q = np.stack([top_id[I, J], top_id[I + 1, J], top_id[I + 1, J + 1], top_id[I, J + 1]], 1)
    bot_q = np.stack([bot_id[I, J], bot_id[I, J + 1], bot_id[I + 1, J + 1], bot_id[I + 1, J]], 1)

    K = np.arange(nw)
    # spar webs: at i = spar_i, quads over (j, k) in the y-z plane
    si, sj, sk = np.meshgrid(spar_i, np.arange(ns), K, indexing="ij")
    si, sj, sk = si.ravel(), sj.ravel(), sk.ravel()
    spar_q = np.stack([web_id[si, sj, sk], web_id[si, sj + 1, sk],
                       web_id[si, sj + 1, sk + 1], web_id[si, sj, sk + 1]], 1)
    # rib webs: at j = rib_j, quads over (i, k) with 1 <= i < nc-1 in the x-z plane
    ri, rj, rk = np.meshgrid(np.arange(1, nc - 1), rib_j, K, indexing="ij")
    ri, rj, rk = ri.ravel(), rj.ravel(), rk.ravel()
    rib_q = np.stack([web_id[ri, rj, rk], web_id[ri + 1, rj, rk],
                      web_id[ri + 1, rj, rk + 1], web_id[ri, rj, rk + 1]], 1)

    quads = np.concatenate([top_q, bot_q, spar_q, rib_q]).astype(np.int64)
    part = np.concatenate([np.full(len(top_q), PART_TOP), np.full(len(bot_q), PART_BOTTOM),
                           np.full(len(spar_q), PART_SPAR), np.full(len(rib_q), PART_RIB)])
    if np.any(quads < 0):
        raise RuntimeError("mesh construction left unnumbered nodes (internal error)")

    # --- node sets and probes ---------------------------------------------------------
    hinge = np.array([geom.hinge_chord_fraction * geom.root_chord, 0.0, 0.0])
    ell = np.hypot((nodes[:, 0] - hinge[0]) / geom.attachment_radius,
                   (nodes[:, 1] - hinge[1]) / geom.attachment_span)
    attach = np.flatnonzero(ell <= 1.0 + 1e-9)
    if attach.size < 3:
        raise ValueError(
            f"geometry.attachment_radius = {geom.attachment_radius} m captures only "
            f"{attach.size} nodes on this mesh; increase it or refine mesh.n_chord/n_span")
    top_nodes = np.unique(top_id)
    bot_nodes = np.unique(bot_id)
    skin = np.union1d(top_nodes, bot_nodes)
    sets = {
        "top": top_nodes,
        "bottom": bot_nodes,
        "skin": skin,
        "web": np.setdiff1d(np.arange(n_next), skin),
        "le": np.unique(top_id[0]),
        "te": np.unique(top_id[nc]),
        "tip": np.flatnonzero(np.isclose(node_eta, 1.0)),
        "root": np.flatnonzero(np.isclose(node_eta, 0.0)),
        "attachment": attach,
    }
    mid = int(np.argmin(np.abs(xi - 0.5)))
    probes = {"node37": int(bot_id[0, ns]), "node247": int(bot_id[mid, ns]),
              "node475": int(bot_id[nc, ns])}
    return SurfaceMesh(nodes=nodes, quads=quads, part=part, xi=node_xi, eta=node_eta,
                       node_sets=sets, probes=probes, hinge_point=hinge, geometry=geom,
                       grid_shape=(nc, ns))


def _grid_index(fractions: tuple[float, ...], lines: np.ndarray) -> np.ndarray:
    """Indices of ``fractions`` in the grid ``lines`` (they are grid lines by
    construction, :func:`grid_lines`)."""
    idx = np.argmin(np.abs(lines[:, None] - np.asarray(fractions, dtype=float)[None, :]), axis=0)
    if not np.allclose(lines[idx], fractions, atol=1e-9):
        raise RuntimeError("stiffener station not on a grid line (internal error)")
    return idx.astype(int)
