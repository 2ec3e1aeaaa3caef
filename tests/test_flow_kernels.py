"""Compiled facet shock-expansion kernels (hsv_gym.flow_kernels) vs hsv_gym.flow, and the
facet-grouped panel edge states vs the per-panel reference."""

from __future__ import annotations

import numpy as np
import pytest

from hsv_gym.atmosphere import freestream
from hsv_gym.flow import expansion, oblique_shock, theta_max
from hsv_gym.flow_kernels import facet_states
from hsv_gym.thermal.heating import panel_edge_states, panel_edge_states_reference


def test_front_facets_match_reference_shock_and_expansion():
    rng = np.random.default_rng(7)
    M = rng.uniform(1.5, 10.0, 400)
    frac = rng.uniform(0.0, 0.95, 400)
    th = np.where(rng.uniform(size=400) < 0.5, frac * theta_max(M), -frac * 0.5)
    for Mi, ti in zip(M, th):
        got = facet_states(np.array([ti]), np.zeros(1, np.int64), np.ones(1, bool), Mi, 1.4)[0]
        if ti > 0:
            _, M2, pr, Tr, rr = oblique_shock(Mi, ti)
        else:
            M2, pr, Tr, rr = expansion(Mi, -ti)
        np.testing.assert_allclose(got, [float(M2), float(pr), float(Tr), float(rr)],
                                   rtol=1e-12)


def test_aft_facet_turns_from_its_partner_and_failures_are_nan():
    th = np.array([0.1, -0.05, 0.02])
    out = facet_states(th, np.array([0, 0, 0]), np.array([True, False, False]), 6.5, 1.4)
    _, M1, p1, T1, r1 = oblique_shock(6.5, 0.1)
    M2, p2, T2, r2 = expansion(M1, 0.15)
    np.testing.assert_allclose(out[1], [M2, p1 * p2, T1 * T2, r1 * r2], rtol=1e-12)
    M3, p3, T3, r3 = expansion(M1, 0.08)
    np.testing.assert_allclose(out[2], [M3, p1 * p3, T1 * T3, r1 * r3], rtol=1e-12)
    bad = facet_states(np.array([1.2]), np.zeros(1, np.int64), np.ones(1, bool), 3.0, 1.4)
    assert np.all(np.isnan(bad))


@pytest.mark.parametrize("mach,alt,alpha", [(6.5, 35000.0, 0.03), (5.0, 25000.0, -0.05),
                                            (8.0, 45000.0, 0.12), (7.0, 30000.0, 0.0)])
def test_panel_edge_states_equal_per_panel_reference(test_bundle, mach, alt, alpha):
    sf = test_bundle.thermal.surface
    assert len(sf.facets[0]) == 4  # the double wedge: top/bottom × front/aft
    fs = freestream(mach, alt)
    a, b = panel_edge_states(sf, fs, alpha), panel_edge_states_reference(sf, fs, alpha)
    for f in ("M_e", "p_e", "T_e", "rho_e", "U_e", "mu_e"):
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-13)


def test_detached_shock_still_raises_the_reference_error(test_bundle):
    sf = test_bundle.thermal.surface
    with pytest.raises(ValueError, match="detach"):
        panel_edge_states(sf, freestream(5.0, 30000.0), 0.9)
