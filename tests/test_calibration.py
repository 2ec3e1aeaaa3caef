"""The structural calibration helpers (hsv_gym.calibration)."""

from __future__ import annotations

import numpy as np
import pytest

from hsv_gym.calibration import TABLE7, Layout, evaluate, layout_config, objective, score
from hsv_gym.config import load_config
from hsv_gym.structure.mesh import build_mesh


def test_score_of_table7_itself_is_zero():
    tf = np.array([0.1, 0.9, 0.2] + [0.0] * 7)
    s = score(TABLE7, tf)
    assert s["rms_log"] == 0.0 and s["max_rel_1_4"] == 0.0 and s["mode2_torsion"]
    assert s["f2_over_f1"] == pytest.approx(35.6 / 25.1)
    assert objective(s) == 0.0


def test_objective_penalises_modes_1_4_and_torsion_order():
    f = TABLE7.copy()
    f[3] *= 1.2  # mode 4 20 % high: 10 % over the band
    s = score(f, np.array([0.9, 0.1, 0.2] + [0.0] * 7))  # mode 1 the torsional one
    assert s["max_rel_1_4"] == pytest.approx(0.2)
    assert not s["mode2_torsion"]
    expect = s["rms_log"] + 2.0 * 0.1 + 0.5 * 0.8
    assert objective(s) == pytest.approx(expect)
    with pytest.raises(ValueError, match="10 modes"):
        score(TABLE7[:5], np.zeros(5))


def test_layout_config_puts_stiffeners_on_grid_lines():
    lay = Layout(span=2.5, n_spars=3, front_spar=0.1, rear_spar=0.8, n_ribs=4,
                 attach_chord=0.8, attach_span=0.6, hinge=0.55, section="hexagonal",
                 ramp=0.3)
    cfg = layout_config(load_config("test"), lay, n_chord=10, n_span=6, n_web=1)
    g = cfg.geometry
    assert g.spar_chord_fractions == (0.1, 0.45, 0.8)
    assert g.rib_span_fractions == pytest.approx((0.0, 1 / 3, 2 / 3, 1.0), abs=1e-6)
    assert (g.section, g.hinge_chord_fraction, g.span) == ("hexagonal", 0.55, 2.5)
    m = build_mesh(g, cfg.mesh)
    xi = np.unique(np.round(m.xi, 9))
    for v in (0.1, 0.3, 0.45, 0.7, 0.8):  # spars and the hexagon's kinks
        assert np.min(np.abs(xi - v)) < 1e-9


def test_evaluate_cold_and_rejected_layouts():
    cfg = load_config("test")
    ok = Layout(span=2.3, n_spars=3, front_spar=0.25, rear_spar=0.75, n_ribs=2,
                attach_chord=0.8, attach_span=1.0)
    r = evaluate(cfg, ok, heated=False, mesh=(8, 4, 1))
    assert np.isfinite(r["objective"]) and len(r["frequencies_hz"]) == 10
    assert np.all(np.diff(r["frequencies_hz"]) >= 0)
    # an attachment that captures no nodes is refused with the reason, not a crash
    bad = Layout(span=2.3, n_spars=3, front_spar=0.25, rear_spar=0.75, n_ribs=2,
                 attach_chord=0.01, attach_span=0.01)
    r = evaluate(cfg, bad, heated=False, mesh=(8, 4, 1))
    assert r["objective"] == float("inf") and "attachment_radius" in r["error"]
