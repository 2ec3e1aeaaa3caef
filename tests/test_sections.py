"""Section shapes, grid lines through the stiffener stations, and the shock-expansion chain
of the surface heating on multi-facet sections."""

from __future__ import annotations

import numpy as np
import pytest

from hsv_gym.atmosphere import freestream
from hsv_gym.config import load_config
from hsv_gym.flow import prandtl_meyer_nu
from hsv_gym.structure.mesh import PART_BOTTOM, PART_TOP, build_mesh, depth_profile, grid_lines
from hsv_gym.thermal.heating import (
    build_surface_flow,
    panel_edge_states,
    panel_edge_states_reference,
)

SECTIONS = ("double_wedge", "hexagonal", "biconvex")


def _cfg(section: str, **geom):
    return load_config("test").replace(geometry={"section": section, **geom},
                                       mesh={"n_chord": 12, "n_span": 4, "n_web": 1})


def test_grid_lines_uniform_when_stations_on_grid() -> None:
    np.testing.assert_allclose(grid_lines((0.25, 0.5, 0.75), 8), np.linspace(0, 1, 9),
                               atol=1e-15)


def test_grid_lines_pass_through_off_grid_stations() -> None:
    g = grid_lines((0.13, 0.5, 0.91), 10)
    for s in (0.13, 0.5, 0.91):
        assert np.min(np.abs(g - s)) < 1e-15
    assert np.all(np.diff(g) > 0) and g[0] == 0.0 and g[-1] == 1.0
    assert np.max(np.diff(g)) < 1.6 / 10 and np.min(np.diff(g)) > 0.5 / 10


def test_grid_lines_refuse_sliver_elements():
    with pytest.raises(ValueError, match=r"grid stations 0\.5 and 0\.5004 are"):
        grid_lines((0.5, 0.5004), 10)
    assert grid_lines((0.5, 0.5 + 1e-12), 4).size == 5  # coinciding stations merge
    cfg = load_config("test")
    with pytest.raises(ValueError, match="stiffener stations, section kinks"):
        c = cfg.replace(geometry={"spar_chord_fractions": (0.25, 0.5005, 0.75)})
        build_mesh(c.geometry, c.mesh)


@pytest.mark.parametrize("section", SECTIONS)
def test_section_depth_and_planar_columns(section: str) -> None:
    cfg = _cfg(section, section_ramp_fraction=0.2)
    g = cfg.geometry
    m = build_mesh(g, cfg.mesh)
    top = m.node_sets["top"]
    xi, y, z = m.xi[top], m.nodes[top, 1], m.nodes[top, 2]
    c = g.root_chord - y * (np.tan(g.le_sweep) - np.tan(g.te_sweep))
    # skin mid-surface on the depth profile; 4 % depth at mid-chord for every section
    np.testing.assert_allclose(z, 0.5 * g.thickness_ratio * c * depth_profile(g, xi),
                               atol=1e-14)
    mid = np.isclose(xi, 0.5)
    np.testing.assert_allclose(2 * z[mid], g.thickness_ratio * c[mid], rtol=1e-12)
    # every chordwise column of skin quads lies in one plane (lines of constant xi pass
    # through the planform apex), so flat quads represent the section exactly
    for part in (PART_TOP, PART_BOTTOM):
        el = np.flatnonzero(m.part == part)
        xi_c = np.round(m.xi[m.quads[el]].mean(axis=1), 9)
        for v in np.unique(xi_c):
            pts = m.nodes[np.unique(m.quads[el[xi_c == v]])]
            sv = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
            assert sv[-1] < 1e-12 * sv[0], (section, v, sv)


def test_hexagonal_has_six_facets_biconvex_one_per_column() -> None:
    for section, expect in (("double_wedge", 4), ("hexagonal", 6), ("biconvex", 24)):
        cfg = _cfg(section)
        surf = build_surface_flow(build_mesh(cfg.geometry, cfg.mesh))
        rep, inv, front, partner = surf.facets
        assert rep.size == expect, section
        assert int(front.sum()) == 2  # the leading-edge facet of each surface
        nf = np.flatnonzero(~front)
        assert np.all(partner[nf] < nf)  # chord order: every partner upstream


@pytest.mark.parametrize("section", SECTIONS)
@pytest.mark.parametrize("alpha_deg", [0.0, 2.0, 4.0])
def test_compiled_edge_states_match_reference(section: str, alpha_deg: float) -> None:
    cfg = _cfg(section)
    surf = build_surface_flow(build_mesh(cfg.geometry, cfg.mesh))
    fs = freestream(6.5, 35e3)
    a = np.radians(alpha_deg)
    fast, ref = panel_edge_states(surf, fs, a), panel_edge_states_reference(surf, fs, a)
    for name in ("M_e", "p_e", "T_e", "rho_e"):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=1e-10)


def test_biconvex_expansion_chain_is_isentropic() -> None:
    """Behind the leading-edge shock the biconvex surface is a chain of Prandtl-Meyer
    expansions: ν(M_k) − ν(M_1) equals the total turning and p/p₀ stays on one isentrope
    (independent of how the chain was marched)."""
    cfg = _cfg("biconvex")
    surf = build_surface_flow(build_mesh(cfg.geometry, cfg.mesh))
    fs = freestream(6.5, 35e3)
    edge = panel_edge_states(surf, fs, np.radians(1.0))
    theta = surf.turning_angles(np.radians(1.0))
    g = fs.gamma
    strip = (surf.surface == PART_BOTTOM) & np.isclose(surf.centroid[:, 1],
                                                        surf.centroid[0, 1])
    k = np.flatnonzero(strip)
    k = k[np.argsort(surf.chord_fraction[k])]
    M1, th1 = edge.M_e[k[0]], theta[k[0]]
    nu = prandtl_meyer_nu(edge.M_e[k], g)
    np.testing.assert_allclose(nu - nu[0], th1 - theta[k], atol=1e-10)
    p0 = edge.p_e[k] * (1 + 0.5 * (g - 1) * edge.M_e[k] ** 2) ** (g / (g - 1))
    np.testing.assert_allclose(p0, p0[0], rtol=1e-10)
    assert M1 < fs.mach  # the front panel is a compression on the bottom surface


def test_facets_keep_strips_with_different_upstream_histories_apart():
    """Review regression: a displacement confined to one node makes one strip's chain
    differ upstream while its downstream normals equal the other strips'; the facet
    grouping must not hand that strip another strip's edge states."""
    from hsv_gym.thermal.heating import deformed_surface_flow

    cfg = _cfg("biconvex")
    mesh = build_mesh(cfg.geometry, cfg.mesh)
    surf = build_surface_flow(mesh)
    u = np.zeros((mesh.n_nodes, 3))
    top = mesh.node_sets["top"]
    tip = top[np.isclose(mesh.eta[top], 1.0) & np.isclose(mesh.xi[top], 0.25)]
    u[tip, 2] = -0.104
    bent = deformed_surface_flow(surf, mesh, u)
    fs = freestream(6.5, 35e3)
    a = np.radians(2.0)
    fast, ref = panel_edge_states(bent, fs, a), panel_edge_states_reference(bent, fs, a)
    for name in ("M_e", "p_e", "T_e", "rho_e"):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=1e-10)
