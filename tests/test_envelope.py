"""Envelope audit and buckling map: the classification logic on the test
config (fast) and the paper-config envelope targets (slow)."""

from __future__ import annotations

import copy
import math
import warnings

import numpy as np
import pytest

from hsv_gym.rom.envelope import (
    audit_envelope,
    classify_states,
    envelope_grid,
    full_order_lowest,
    grid_axes,
    map_buckled,
    map_lowest_eigenvalue,
    preheated_states,
    rom_validated,
    signed_frequencies,
)


# ----------------------------------------------------------------------------- pure
def test_envelope_grid_covers_table3_corners(test_cfg):
    env = test_cfg.envelope
    F = envelope_grid(env, (4, 3, 5))
    assert F.shape == (60, 3)
    assert F[0] == pytest.approx([env.mach[0], env.alpha_net[0], env.altitude[0]])
    assert F[-1] == pytest.approx([env.mach[1], env.alpha_net[1], env.altitude[1]])
    # Mach slowest, altitude fastest
    assert np.all(F[:5, 0] == F[0, 0]) and len(set(F[:5, 2])) == 5
    M, A, H = grid_axes(env, (1, 2, 3))
    assert M == pytest.approx([0.5 * sum(env.mach)]) and A.size == 2 and H.size == 3
    with pytest.raises(ValueError, match="every dimension"):
        envelope_grid(env, (0, 2, 2))


def test_signed_frequencies():
    f = signed_frequencies(np.array([-(2 * math.pi * 3.0) ** 2, (2 * math.pi * 5.0) ** 2]))
    assert f == pytest.approx([-3.0, 5.0])


def _map(lam, mach=(5.0, 8.0), alpha=(0.0, 0.07), alt=(25e3, 45e3), preheat=100.0):
    return {"mach": list(mach), "alpha_net": list(alpha), "altitude": list(alt),
            "lowest_eigenvalue": np.asarray(lam, float).tolist(), "preheat_s": preheat,
            "T0": 293.0}


def test_map_interpolation_is_trilinear_and_clamped():
    g = np.meshgrid([5.0, 8.0], [0.0, 0.07], [25e3, 45e3], indexing="ij")

    def f(M, a, h):
        return 1.0 + 2.0 * M - 30.0 * a + 1e-4 * h

    m = _map(f(*g))
    for x in [(6.1, 0.03, 31e3), (5.0, 0.0, 25e3), (7.99, 0.069, 44e3)]:
        assert map_lowest_eigenvalue(m, *x) == pytest.approx(f(*x))
    # outside the box: clamped to it
    assert map_lowest_eigenvalue(m, 9.0, 0.0, 25e3) == pytest.approx(f(8.0, 0.0, 25e3))
    # a one-point axis is constant along it
    m1 = _map(np.array(f(*g))[:, :1, :], alpha=(0.035,))
    assert map_lowest_eigenvalue(m1, 6.0, 0.06, 30e3) == pytest.approx(f(6.0, 0.0, 30e3))


class _FakeBundle:
    def __init__(self, cfg, info):
        self.cfg, self.info = cfg, info


def test_map_buckled_region_preheat_and_margin(test_cfg):
    lam = np.full((2, 2, 2), 100.0)
    lam[1, 1, 0] = -100.0  # the hot, high-q corner (M 8, alpha_net 4 deg, 25 km) buckled
    pre = test_cfg.time.preheat
    b = _FakeBundle(test_cfg, {"envelope_map": _map(lam, preheat=pre)})
    assert map_buckled(b, 8.0, 0.07, 25e3) is True
    assert map_buckled(b, 5.0, 0.0, 45e3) is False
    # the interpolated boundary: halfway along the Mach edge at 4 deg / 25 km the value
    # is 0 (buckled), a little towards M 5 positive
    assert map_buckled(b, 6.5, 0.07, 25e3) is True
    assert map_buckled(b, 6.4, 0.07, 25e3) is False
    # the map holds for its own pre-heat only; none without a map
    assert map_buckled(b, 8.0, 0.07, 25e3, preheat=pre + 50.0) is None
    assert map_buckled(_FakeBundle(test_cfg, {}), 8.0, 0.07, 25e3) is None
    # a margin (fraction of the median positive value) widens the excluded region
    # (read from the config at run time; not part of the config hash)
    cfg_m = test_cfg.replace(rom={"buckling_margin": 0.5})
    from hsv_gym.config import config_hash

    assert config_hash(cfg_m) == config_hash(test_cfg)
    bm = _FakeBundle(cfg_m, {"envelope_map": _map(lam, preheat=pre)})
    assert map_buckled(bm, 6.4, 0.07, 25e3) is True
    assert map_buckled(bm, 5.0, 0.0, 45e3) is False


# --------------------------------------------------------------------- test bundle
#: the paper config's envelope design on the test preset: cold-start corners in the
#: snapshots, a 2 x 2 x 2 design grid, T_ref at its mean, flexibility-weighted pool,
#: thermal LDRVs from the exact bowing of the nominal and the design states
DESIGN = {"thermal": {"cold_start_runs": "corners"},
          "rom": {"design_grid": (2, 2, 2), "reference_state": "envelope_mean",
                  "pool_weighting": "flexibility", "ldrv_responses": "design", "n_ldrv": 4}}


@pytest.fixture(scope="module")
def design_cfg(test_cfg):
    return test_cfg.replace(**DESIGN)


@pytest.fixture(scope="module")
def design_bundle(design_cfg):
    from hsv_gym.rom.bundle import load_or_build

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_or_build(design_cfg, progress=False)


def test_lhs_only_design_misses_the_cold_start_envelope(test_bundle, test_cfg):
    """The test preset's ROM (4 LHS snapshot runs over T0 up to 1,500 K, as the paper
    preset had before its envelope design) leaves cold-start flights of its envelope
    outside the kriging box; it carries no buckling map."""
    F = envelope_grid(test_cfg.envelope, (2, 2, 2))
    c = classify_states(test_bundle, preheated_states(test_bundle, F), flights=F)
    assert not c["inside_box"].all()
    assert "envelope_map" not in test_bundle.info


def test_design_bundle_carries_its_buckling_map(design_bundle, design_cfg):
    test_bundle, test_cfg = design_bundle, design_cfg
    m = test_bundle.info["envelope_map"]
    shape = tuple(test_cfg.rom.design_grid)
    assert np.asarray(m["lowest_eigenvalue"]).shape == shape
    assert m["preheat_s"] == test_cfg.time.preheat
    # the design states' full-order eigenvalues: the coarse test surface is not buckled
    assert np.all(np.asarray(m["lowest_eigenvalue"]) > 0)
    assert test_bundle.info["kriging"]["design_max_rel_error_k"] < 0.05


def test_classification_of_preheated_states(design_bundle, design_cfg):
    test_bundle, test_cfg = design_bundle, design_cfg
    F = envelope_grid(test_cfg.envelope, (2, 2, 2))
    A = preheated_states(test_bundle, F)
    # the same states an env starts from (Simulation.preheated_state, all panels)
    from hsv_gym.dynamics.simulation import FlightCondition, Simulation

    sim = Simulation(test_bundle, n=1, cs_model="rom", fuselage="rigid")
    a0 = sim.preheated_state(FlightCondition(F[3, 0], F[3, 2], F[3, 1]))
    assert A[3] == pytest.approx(a0, rel=1e-12, abs=1e-9)
    c = classify_states(test_bundle, A, flights=F)
    # the design grid's corners are the kriging box's own bounds: all inside, validated
    assert c["inside_box"].all() and c["kriged_pd"].all() and c["validated"].all()
    assert not c["map_buckled"].any()
    assert np.all(c["box_coordinates"] > -0.05) and np.all(c["box_coordinates"] < 1.05)
    assert np.array_equal(rom_validated(test_bundle, A), c["validated"])
    # a state far outside the box along the first coordinate
    gp = test_bundle.surrogate.gp
    far = A[:1].copy()
    far[0, 0] = gp.x_hi[0] + 0.5 * (gp.x_hi[0] - gp.x_lo[0])
    cf = classify_states(test_bundle, far)
    assert not cf["inside_box"][0] and not cf["validated"][0]
    # an indefinite k* is not validated even inside the box
    k = test_bundle.surrogate_batch(A[:1])[0].copy()
    k[0, 0, 0] = -abs(k[0, 0, 0])
    assert not rom_validated(test_bundle, A[:1], k)[0]


def test_audit_on_the_test_config(design_bundle):
    test_bundle = design_bundle
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = audit_envelope(test_bundle, grid=(2, 1, 2))
    assert res["n_flights"] == 4 and res["grid"] == [2, 1, 2]
    assert res["n_validated"] + len(res["not_buckled_not_validated"]) \
        == res["n_flights"] - res["n_fo_buckled"]
    assert 0.0 <= res["envelope_validated_fraction"] <= 1.0
    for r in res["flights"]:
        assert len(r["fo_hz"]) == 3 and len(r["rom_kriging_hz"]) == 3
        if not r["fo_buckled"]:
            assert np.all(np.diff(r["fo_hz"]) >= 0) and r["fo_hz"][0] > 0
        if r["validated"] and not r["fo_buckled"]:
            # Rayleigh-Ritz: the exact projection is never below full order
            assert np.all(np.array(r["rom_exact_hz"]) >= np.array(r["fo_hz"]) * (1 - 1e-9))
            assert r["err_kriging"] < 0.10
    assert res["fo_buckled_but_rom_validated"] == []
    assert res["envelope_validated_fraction"] == 1.0


def test_design_pipeline_pieces(design_bundle, design_cfg):
    """T_ref is the mean of the design states (the kriging trend is centred there: at
    T_ref the surrogate is the exact k* plus the GP residual), the pooled basis holds the
    design states, the cold-start runs are snapshot cases."""
    b, cfg = design_bundle, design_cfg
    F = envelope_grid(cfg.envelope, cfg.rom.design_grid)
    a_ref = preheated_states(b, F).mean(0)
    assert b.info["reference_state"]["a_ref_norm"] == pytest.approx(
        float(np.linalg.norm(a_ref)), rel=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exact = b.exact_sample(a_ref)[0].k
    kr = b.surrogate_sample(a_ref).k
    assert np.abs(kr - exact).max() < 0.01 * np.abs(exact).max()
    assert b.info["basis"]["n_design_states"] == 8
    assert b.info["basis"]["pool_weighting"] == "flexibility"
    assert len(b.info["thermal"]["cases"]) == cfg.thermal.n_snapshot_runs + 8


def _bowing(b, a):
    import scipy.sparse.linalg as spla

    sm = b.structure
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        st = sm.thermal_state(b.thermal.layer_temperatures(a))
    return spla.spsolve(sm.partition(st.Kstar)["uu"].tocsc(), st.FH[sm.u_dofs])


def test_design_ldrvs_carry_the_nominal_bowing(design_bundle, design_cfg):
    """rom.ldrv_responses = 'design': the exact full-order thermal bowing K*⁻¹F^H of the
    configured flight's pre-heated state lies in span Φ (to round-off), so E2's static
    thermal deflection there is the full order's; the design states' bowing is
    represented far better than by the paper's K*(T_ref)⁻¹ responses alone."""
    b, cfg = design_bundle, design_cfg
    sm, Phi = b.structure, b.basis.Phi
    Muu = sm.partition(sm.M)["uu"]
    f = cfg.flight
    a_nom = preheated_states(b, np.array([[f.mach, f.alpha + f.delta0, f.altitude]]))[0]
    x = _bowing(b, a_nom)
    proj = Phi @ (Phi.T @ (Muu @ x))
    assert np.abs(proj - x).max() < 1e-8 * np.abs(x).max()
    # E2 static there (Galerkin on the exact K*, F^H) = full order
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        samp, _ = b.exact_sample(a_nom)
    xr = Phi @ np.linalg.solve(samp.k, samp.fH)
    assert np.abs(xr - x).max() < 1e-6 * np.abs(x).max()
    # the design states' bowing: closer to span Φ than to the vibration modes' span
    # (M-norm relative residual of the M-orthogonal projection)
    A = preheated_states(b, envelope_grid(cfg.envelope, cfg.rom.design_grid))

    def residual(V, xd):
        r = xd - V @ (V.T @ (Muu @ xd))
        return float(np.sqrt(r @ (Muu @ r) / (xd @ (Muu @ xd))))

    n_vib = b.basis.n_modes
    for a in A:
        xd = _bowing(b, a)
        # (measured 0.06-0.15 against 0.29-1.0 for the vibration modes alone)
        assert residual(Phi, xd) < min(0.2, 0.5 * residual(Phi[:, :n_vib], xd))


def test_ldrv_responses_needs_a_design_grid(test_cfg):
    with pytest.raises(ValueError, match="ldrv_responses"):
        test_cfg.replace(rom={"ldrv_responses": "design"})


def test_full_order_lowest_sees_a_buckled_state(test_bundle):  # (any structure)
    """A shifted operator K* − σM with σ between the first two eigenvalues has exactly
    one negative eigenvalue λ1 − σ (the others shift by −σ too): full_order_lowest
    returns the shifted spectrum, StructuralModel.modes refuses the buckled state."""
    sm = test_bundle.structure
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        th = test_bundle.thermal
        st = sm.thermal_state(th.layer_temperatures(np.zeros(th.n_modes)))  # T_ref
    lam = full_order_lowest(sm, st.Kstar, 3)
    assert np.all(lam > 0) and np.all(np.diff(lam) >= 0)
    sigma = 0.5 * (lam[0] + lam[1])
    shifted = full_order_lowest(sm, st.Kstar - sigma * sm.M, 3)
    assert shifted[0] < 0 < shifted[1]
    assert shifted == pytest.approx(lam - sigma, rel=1e-6)
    with pytest.raises(FloatingPointError):
        sm.modes(st.Kstar - sigma * sm.M, 3)


# --------------------------------------------------------------------------- envs
@pytest.fixture
def mapped_bundle(test_bundle):  # (the preset's bundle: the env loads it by name)
    """The test bundle with a synthetic buckling map (restored afterwards): the hot half
    of the Mach range buckled."""
    saved = copy.deepcopy(test_bundle.info.get("envelope_map"))
    cfg = test_bundle.cfg
    lam = np.ones((2, 2, 2))
    lam[1] = -1.0
    test_bundle.info["envelope_map"] = _map(lam, mach=cfg.envelope.mach,
                                            alpha=cfg.envelope.alpha_net,
                                            alt=cfg.envelope.altitude,
                                            preheat=cfg.time.preheat)
    yield test_bundle
    if saved is None:
        test_bundle.info.pop("envelope_map", None)
    else:
        test_bundle.info["envelope_map"] = saved


def test_env_refuses_and_redraws_map_buckled_flights(mapped_bundle):
    from hsv_gym.envs.surface_pitch import SurfacePitchEnv

    env = SurfacePitchEnv(config="test", mach=7.9, altitude_km=30.0)
    with pytest.raises(ValueError, match="buckl"):
        env.reset(seed=0)
    env.close()
    env = SurfacePitchEnv(config="test", flight_sampling="uniform")
    for seed in range(4):
        _, info = env.reset(seed=seed)
        # the map's zero level lies at M 6.5: every sampled flight is below it
        assert env.unwrapped._core.flight[0].mach < 6.5
    # the same member on another pre-heat: no map, no refusal
    env.close()
    env = SurfacePitchEnv(config="test", mach=7.9, altitude_km=30.0,
                          preheat_s=2 * mapped_bundle.cfg.time.preheat)
    env.reset(seed=0)
    env.close()


# --------------------------------------------------------------------------- slow
@pytest.mark.slow
def test_paper_envelope_targets():
    """The envelope targets on the paper config (a few minutes): every flight of the 4 × 3 × 5
    Table 3 grid whose full-order surface is not buckled is inside the validated region,
    the ROM's lowest three heated frequencies there within 3 % of full order, and no
    full-order-buckled flight is served."""
    from hsv_gym.rom.bundle import load_or_build

    b = load_or_build("paper")
    res = audit_envelope(b, grid=(4, 3, 5))
    assert res["envelope_validated_fraction"] == 1.0, res["not_buckled_not_validated"]
    assert res["worst_freq_rel_error_kriging"] < 0.03
    assert res["worst_freq_rel_error_exact"] < 0.03
    assert res["fo_buckled_but_rom_validated"] == []


def test_runtime_margin_is_the_callers(test_bundle, test_cfg):
    """rom.buckling_margin is not in the config hash: the loaded bundle carries the
    requested value (sharing the arrays of the cached artifact), not the builder's."""
    from hsv_gym.rom.bundle import load_or_build

    cfg = test_cfg.replace(rom={"buckling_margin": 0.3})
    b = load_or_build(cfg, progress=False)
    assert b.cfg.rom.buckling_margin == 0.3 and b.config_hash == test_bundle.config_hash
    assert b.basis.Phi is test_bundle.basis.Phi
    assert load_or_build(test_cfg, progress=False).cfg.rom.buckling_margin == 0.0
    assert load_or_build(cfg, progress=False) is b


def test_runtime_copies_follow_a_rebuilt_artifact(test_bundle, test_cfg, monkeypatch):
    """A rebuild replaces the in-memory artifact; the per-config copies of the old one are
    dropped with it (no stale basis behind a run-time-only config change)."""
    import hsv_gym.rom.bundle as B

    monkeypatch.setattr(B, "_MEMORY", dict(B._MEMORY))  # restored after the test
    cfg = test_cfg.replace(rom={"buckling_margin": 0.3})
    old = B.load_or_build(cfg, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        new = B.load_or_build(test_cfg, progress=False, force=True, cache=False)  # rebuilt
    assert new is not test_bundle
    again = B.load_or_build(cfg, progress=False)
    assert again is not old and again.basis.Phi is new.basis.Phi
