"""Heating on the deformed surface: ``ThermalModel.march(deformation=...)``,
:func:`hsv_gym.thermal.heating.deformed_surface_flow` and
:func:`hsv_gym.thermal.deformed.thermal_deformation`, on the coarse ``test`` config."""

from __future__ import annotations

import numpy as np
import pytest

from hsv_gym.atmosphere import freestream
from hsv_gym.config import load_config
from hsv_gym.modes import compute_modes, heated_layers
from hsv_gym.structure.model import DOF_PER_NODE, build_structure
from hsv_gym.thermal.deformed import nodal_translations, thermal_deformation
from hsv_gym.thermal.heating import deformed_surface_flow
from hsv_gym.thermal.model import build_thermal_model

DT = 1.0
DURATION = 20.0


@pytest.fixture(scope="module")
def cfg():
    return load_config("test")


@pytest.fixture(scope="module")
def thermal(cfg):
    return build_thermal_model(cfg)


@pytest.fixture(scope="module")
def structure(cfg, thermal):
    return build_structure(cfg, mesh=thermal.mesh)


@pytest.fixture(scope="module")
def flight(cfg):
    fl = cfg.flight
    return (fl.mach, fl.altitude, fl.alpha + fl.delta0)


def _rotation_y(mesh, angle: float) -> np.ndarray:
    """(n_nodes, 3) displacement of the exact rigid rotation by ``angle`` [rad] about the
    hinge axis (+y; > 0 leading edge up, the sense of δ)."""
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    d = mesh.nodes - mesh.hinge_point
    return d @ R.T - d


def _march(thermal, cfg, flight, **kw):
    return thermal.march(thermal.uniform(cfg.flight.initial_temperature), DURATION, DT,
                         flight=flight, refresh_dt=DT, **kw)


def test_zero_deformation_is_bitwise_rigid(thermal, cfg, flight):
    zero = np.zeros((thermal.mesh.n_nodes, 3))
    surf = deformed_surface_flow(thermal.surface, thermal.mesh, zero)
    assert np.array_equal(surf.normal, thermal.surface.normal)
    assert np.array_equal(surf.partner, thermal.surface.partner)
    assert np.array_equal(surf.front, thermal.surface.front)
    rigid = _march(thermal, cfg, flight)
    deformed = _march(thermal, cfg, flight, deformation=lambda T: zero, deform_every=5.0)
    assert deformed.n_deformation_updates == 4
    assert np.array_equal(rigid.T, deformed.T)
    assert rigid.heat_input == deformed.heat_input


def test_rigid_rotation_equals_rigid_march_at_rotated_alpha(thermal, cfg, flight):
    """Independent check of the normal rebuild: the whole surface turned nose-up by Δ
    about y sees the flow of the undeformed surface at α_net + Δ."""
    delta = np.radians(0.7)
    u = _rotation_y(thermal.mesh, delta)
    surf = deformed_surface_flow(thermal.surface, thermal.mesh, u)
    a = flight[2]
    np.testing.assert_allclose(surf.turning_angles(a),
                               thermal.surface.turning_angles(a + delta), atol=1e-13)
    fs = freestream(flight[0], flight[1])
    Tw = np.linspace(300.0, 900.0, thermal.n_panels)
    np.testing.assert_allclose(surf.prepare(fs, a).net_flux(Tw),
                               thermal.surface.prepare(fs, a + delta).net_flux(Tw),
                               rtol=1e-10)
    rot = _march(thermal, cfg, flight, deformation=lambda T: u, deform_every=10.0)
    ref = _march(thermal, cfg, (flight[0], flight[1], a + delta))
    np.testing.assert_allclose(rot.T, ref.T, rtol=1e-11)
    # and it is a real change: Δ = 0.7° moves the temperatures by far more than that
    base = _march(thermal, cfg, flight)
    assert np.max(np.abs(base.T[-1] - ref.T[-1])) > 1.0


def test_deformed_facets_are_single_panels_chained_upstream(thermal, structure, cfg):
    layers, _ = heated_layers(cfg, thermal.mesh)
    u = nodal_translations(structure.thermal_displacement(layers), thermal.mesh.n_nodes)
    surf = deformed_surface_flow(thermal.surface, thermal.mesh, u)
    rep, inv, front, partner = surf.facets
    assert rep.size == surf.n_panels  # every panel has its own normal
    # the partner of an aft panel is its immediate upstream neighbour on the same strip
    eta = thermal.mesh.eta[surf.nodes].mean(axis=1)
    aft = np.flatnonzero(~surf.front)
    p = surf.partner[aft]
    assert np.all(surf.surface[p] == surf.surface[aft])
    assert np.allclose(eta[p], eta[aft])
    assert np.all(surf.chord_fraction[p] < surf.chord_fraction[aft])
    for k, j in zip(aft, p):
        same = np.flatnonzero((surf.surface == surf.surface[k])
                              & np.isclose(eta, eta[k]) & (surf.chord_fraction
                                                           < surf.chord_fraction[k]))
        assert j == same[np.argmax(surf.chord_fraction[same])]
    # one front panel (the leading-edge panel) per strip
    n_strips = np.unique(np.column_stack([surf.surface, np.round(eta, 9)]), axis=0).shape[0]
    assert surf.front.sum() == n_strips


def test_static_thermal_bowing(thermal, structure, cfg):
    """Windward (bottom) side hotter → it lengthens → the surface bows towards the cold
    (top) side: the tip probes rise, by millimetres to centimetres after the 100 s
    test pre-heat (the paper: 15-50 mm after 400 s on its 5.2 m surface)."""
    layers, _ = heated_layers(cfg, thermal.mesh)
    x = structure.thermal_displacement(layers)
    np.testing.assert_array_equal(x, structure.thermal_state(layers).x_T)
    w = x[2::DOF_PER_NODE]
    wp = np.array([w[n] for n in thermal.mesh.probes.values()])
    assert np.all(wp > 0.0)
    assert 1e-3 < wp.max() < 0.1
    # panel slopes of order a tenth of a degree to a degree
    u = nodal_translations(x, thermal.mesh.n_nodes)
    surf = deformed_surface_flow(thermal.surface, thermal.mesh, u)
    dth = np.degrees(np.abs(surf.turning_angles(0.0) - thermal.surface.turning_angles(0.0)))
    assert 0.05 < dth.max() < 3.0


def test_structure_coupled_march_and_survey(thermal, structure, cfg, flight):
    deform = thermal_deformation(structure, thermal)
    rigid = _march(thermal, cfg, flight)
    hist = _march(thermal, cfg, flight, deformation=deform, deform_every=5.0)
    assert hist.n_deformation_updates == 4 and hist.displacement is not None
    assert hist.displacement.shape == (thermal.mesh.n_nodes, 3)
    d = np.abs(hist.T[-1] - rigid.T[-1])
    assert 0.0 < d.max() < 0.02 * rigid.T[-1].max()
    rep = compute_modes(cfg, thermal_state="heated", deformed_heating=True, deform_every=20.0)
    dh = rep["temperature_state"]["deformed_heating"]
    assert dh["deform_every_s"] == 20.0 and dh["n_updates"] == cfg.time.preheat / 20.0
    assert set(dh["probe_w_m"]) == {"node37", "node247", "node475"}
    assert "deformed_heating" not in compute_modes(
        cfg, thermal_state="heated")["temperature_state"]


def test_argument_checks(thermal, cfg, flight):
    with pytest.raises(ValueError, match="deform_every only applies"):
        _march(thermal, cfg, flight, deform_every=5.0)
    with pytest.raises(ValueError, match="multiple of the flux refresh"):
        thermal.march(300.0, 4.0, 1.0, flight, refresh_dt=2.0,
                      deformation=lambda T: np.zeros((thermal.mesh.n_nodes, 3)),
                      deform_every=3.0)
    with pytest.raises(ValueError, match="shape"):
        deformed_surface_flow(thermal.surface, thermal.mesh, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="deformed_heating only applies"):
        compute_modes(cfg, deformed_heating=True)
