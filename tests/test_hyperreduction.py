"""ECSW hyper-reduction of the piston loads (hsv_gym.hyperreduction), test config."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsv_gym import hyperreduction as H
from hsv_gym.dynamics.operators import PanelSample
from hsv_gym.dynamics.simulation import FlightCondition, Simulation


def test_ecsw_recovers_exact_sparse_solution():
    rng = np.random.default_rng(3)
    n_rows, P, k = 300, 60, 7
    C = rng.normal(size=(n_rows, P))
    support = np.sort(rng.choice(P, k, replace=False))
    w_true = np.zeros(P)
    w_true[support] = rng.uniform(0.5, 2.0, k)
    b = C @ w_true
    s = H.ecsw_select(C, b, tol=1e-10)
    assert np.array_equal(s.index, support)
    np.testing.assert_allclose(s.weight, w_true[support], rtol=1e-9)
    # the same through the QR compression (many rows → P + 1 rows, same residuals)
    R, r = H.compress(C, b)
    assert R.shape == (P + 1, P)
    x = rng.uniform(size=P)
    assert np.linalg.norm(R @ x - r) == pytest.approx(np.linalg.norm(C @ x - b), rel=1e-10)
    # a panel budget stops the path early
    assert H.ecsw_select(C, b, tol=1e-10, max_panels=3).index.size == 3


def test_ecsw_exactness_rows_are_enforced():
    rng = np.random.default_rng(4)
    C = rng.uniform(size=(200, 40))
    E = np.vstack([rng.uniform(0.5, 1.5, 40), rng.normal(size=40)])
    e = E.sum(axis=1)
    s = H.ecsw_select(C, tol=0.05, exact_rows=(E, e))
    w = np.zeros(40)
    w[s.index] = s.weight
    assert np.all(s.weight > 0)
    np.testing.assert_allclose(E @ w, e, rtol=1e-10, atol=1e-10 * np.abs(E).sum())
    assert np.linalg.norm(C @ w - C.sum(1)) <= 0.05 * np.linalg.norm(C.sum(1))


@pytest.fixture(scope="module")
def training(test_bundle):
    snaps = H.collect_snapshots(test_bundle, seed=0, n_lhs=2, duration=0.3)
    R, scales = H.snapshot_matrix(test_bundle, snaps)
    return snaps, R, scales


def test_sample_reproduces_held_out_loads(test_bundle, training):
    snaps, R, scales = training
    A = test_bundle.aero
    P = A.n_panels
    assert snaps.n > 1000 and len(snaps.runs) >= 30
    assert np.all(np.isfinite(snaps.v))
    tol = 1e-3
    E, e = H.exactness_rows(test_bundle, "facet")
    s = H.ecsw_select(R, tol=tol, exact_rows=(E, e))
    assert 12 <= s.index.size < P and np.all(s.weight > 0)
    assert np.all(np.diff(s.index) > 0)
    w = np.zeros(P)
    w[s.index] = s.weight
    # exactness: total area (and per-facet area and moments) to round-off
    assert abs(A.area @ w - A.area.sum()) <= 1e-8 * A.area.sum()
    np.testing.assert_allclose(E @ w, e, atol=1e-10 * np.abs(E).sum(axis=1).max())
    # training residual met
    assert np.linalg.norm(R @ (w - 1)) <= tol * np.linalg.norm(R.sum(1))
    # held-out snapshots (other flight conditions, commands, seeds): the same weighted
    # residual within a few times the training tolerance (measured 0.88e-3) ...
    held = H.collect_snapshots(test_bundle, seed=1, n_lhs=3, duration=0.3)
    inner = [i for i, r in enumerate(held.runs) if r.altitude not in (25000.0, 45000.0)]
    held = held.subset(np.isin(held.run, inner))
    Rh, _ = H.snapshot_matrix(test_bundle, held, scales=scales)
    assert np.linalg.norm(Rh @ (w - 1)) <= 3 * tol * np.linalg.norm(Rh.sum(1))
    # ... and the unscaled generalised forces [f, g, res] (measured 0.66e-3)
    C = H.panel_contributions(A, held.v, held.p_inf, held.a_inf)
    full, approx = C.sum(axis=2), C @ w
    assert np.linalg.norm(approx - full) <= 3e-3 * np.linalg.norm(full)


def test_marched_validation(test_bundle, training):
    _, R, _ = training
    s = H.ecsw_select(R, tol=1e-3, exact_rows=H.exactness_rows(test_bundle))
    scen = [H.Scenario("VI.C.1 short", 6.5, 35000.0, math.radians(0.1), "rigid",
                       ((0.0, 0.0), (0.01, 20.0 * math.radians(3.9))), duration=0.3,
                       guard=True),
            H.Scenario("VI.B short", 6.5, 35000.0, math.radians(2.0), "spring",
                       pulse=(0.01, 0.03, math.radians(8.0)), duration=0.3, guard=True)]
    v = H.validate(test_bundle, s, scenarios=scen)
    assert v["n_panels"] == s.index.size and v["n_panels_full"] == test_bundle.aero.n_panels
    assert v["area_coverage"] == pytest.approx(1.0, abs=1e-12)
    # measured 6.6e-4 (worst of the two); NRMSE relative to the oscillation of M_y
    assert v["my_nrmse"] < 3e-3
    assert v["guard_nrmse"] == v["my_nrmse"]
    for rec in v["scenarios"].values():
        assert rec["nrmse_rms"] <= rec["nrmse_osc"] * (1 + 1e-12) or rec["mean_ref"] == 0
    # the full set scores 0
    assert H.validate(test_bundle, None, scenarios=scen)["my_nrmse"] == 0.0


@pytest.mark.parametrize("fuselage", ["rigid", "spring"])
def test_all_panels_unit_weights_is_bitwise_the_full_set(test_bundle, fuselage):
    P = test_bundle.aero.n_panels
    out = []
    for panels in (None, PanelSample(np.arange(P), np.ones(P))):
        sim = Simulation(test_bundle, n=1, fuselage=fuselage, panels=panels)
        sim.reset(FlightCondition(6.5, 35000.0, math.radians(2.0)), preheat=20.0)
        out.append(sim.advance(0.5, 150))
    for key in out[0]:
        assert np.array_equal(out[0][key], out[1][key]), key


def test_build_report_cached(test_bundle, monkeypatch):
    from hsv_gym.bench import hyperreduced_my_nrmse

    rep = H.report(test_bundle)
    for key in ("my_nrmse", "accepted", "reason", "n_panels", "n_panels_full",
                "area_coverage", "candidates", "training"):
        assert key in rep
    assert rep["n_panels_full"] == test_bundle.aero.n_panels
    if rep["accepted"]:
        assert rep["my_nrmse"] <= 0.005 and rep["n_panels"] < rep["n_panels_full"]
        assert rep["area_coverage"] == pytest.approx(1.0, abs=1e-10)
    # cached: a second load never builds (not a timing check: the builder must not run)

    def no_build(*a, **k):
        raise AssertionError("the cached hyper-reduction was rebuilt")

    monkeypatch.setattr(H, "build_hyperreduction", no_build)
    hr = H.load_or_build(test_bundle)
    assert hr.report["my_nrmse"] == rep["my_nrmse"]
    assert (hr.sample is None) == (not rep["accepted"])
    val, why = hyperreduced_my_nrmse(test_bundle)
    assert why is None and val == pytest.approx(rep["my_nrmse"])


def test_sample_builds_report_progress(test_bundle, capsys):
    """Regression: the hyper-reduced panel sample and the DEIM flux sample printed no
    progress for minutes on the paper config. With ``progress`` each build step has a
    bar (stderr) that counts its runs; without, nothing is printed."""
    from hsv_gym.thermal.deim import flux_snapshots
    from hsv_gym.thermal.pod import sample_envelope

    runs = H._training_runs(test_bundle, 0, 0, 0.02, (50.0,))[:3]
    H.collect_snapshots(test_bundle, runs=runs, progress=True)
    err = capsys.readouterr().err
    assert "panel sample: training runs" in err and "/3 [" in err, err[-500:]
    cfg = test_bundle.cfg
    cases = sample_envelope(cfg, 2, seed=11)
    dt = float(cfg.time.preheat_dt)
    flux_snapshots(test_bundle.thermal, cases, 4 * dt, dt, progress=True)
    err = capsys.readouterr().err
    assert "DEIM flux snapshots (pre-heats)" in err and "/2 [" in err, err[-500:]
    H.collect_snapshots(test_bundle, runs=runs[:1], progress=False)
    flux_snapshots(test_bundle.thermal, cases[:1], 4 * dt, dt)
    assert capsys.readouterr().err == ""
