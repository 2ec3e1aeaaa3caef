"""POD thermal ROM (hsv_gym.thermal.pod) on the coarse ``test`` configuration.

References: Sirovich, Q. Appl. Math. 45, 1987 (method of snapshots); Falkiewicz &
Cesnik, AIAA J. 49(5), 2011 (POD thermal ROM of the control surface)."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from hsv_gym.config import load_config
from hsv_gym.thermal.model import build_thermal_model
from hsv_gym.thermal.pod import (
    ThermalROM,
    build_pod,
    build_thermal_rom,
    cold_start_cases,
    collect_snapshots,
    rom_check,
    sample_envelope,
    snapshot_cases,
)

FLIGHT = (6.5, 35000.0, math.radians(2.0))


@pytest.fixture(scope="module")
def cfg():
    return load_config("test")


@pytest.fixture(scope="module")
def model(cfg):
    return build_thermal_model(cfg)


@pytest.fixture(scope="module")
def snapshots(cfg, model):
    cases = sample_envelope(cfg, 12, seed=1)
    return collect_snapshots(model, cases, 100.0, 1.0, 2.0, n_workers=2, progress=False)


def test_cold_start_cases(cfg):
    env = cfg.envelope
    corners = cold_start_cases(cfg, "corners")
    assert corners.shape == (8, 4) and np.all(corners[:, 3] == 293.0)
    for j, name in enumerate(("mach", "alpha_net", "altitude")):
        assert set(np.round(corners[:, j], 9)) == set(np.round(getattr(env, name), 9))
    both = cold_start_cases(cfg, "corners_edges")
    assert both.shape == (20, 4)
    centre = [0.5 * sum(env.mach), 0.5 * sum(env.alpha_net), 0.5 * sum(env.altitude)]
    # every edge mid-point has exactly one coordinate at the centre; none is the centre
    n_mid = np.isclose(both[:, :3], centre).sum(1)
    assert sorted(n_mid.tolist()) == [0] * 8 + [1] * 12
    assert cold_start_cases(cfg, "none").shape == (0, 4)
    with pytest.raises(ValueError, match="cold_start_runs"):
        cold_start_cases(cfg, "faces")
    assert np.array_equal(snapshot_cases(cfg)[:cfg.thermal.n_snapshot_runs],
                          sample_envelope(cfg, cfg.thermal.n_snapshot_runs, 0))


def test_sample_envelope_lhs(cfg):
    n = 8
    s = sample_envelope(cfg, n, seed=3)
    env = cfg.envelope
    lo = np.array([env.mach[0], env.alpha_net[0], env.altitude[0], env.initial_temperature[0]])
    hi = np.array([env.mach[1], env.alpha_net[1], env.altitude[1], env.initial_temperature[1]])
    assert s.shape == (n, 4)
    assert np.all(s >= lo) and np.all(s <= hi)
    bins = np.floor((s - lo) / (hi - lo) * n).astype(int)
    for d in range(4):  # Latin hypercube: one sample per stratum in every dimension
        assert sorted(bins[:, d]) == list(range(n))
    assert np.array_equal(s, sample_envelope(cfg, n, seed=3))


def test_parallel_equals_serial(model, cfg):
    cases = sample_envelope(cfg, 2, seed=5)
    a = collect_snapshots(model, cases, 10.0, 1.0, 5.0, n_workers=2, progress=False)
    b = collect_snapshots(model, cases, 10.0, 1.0, 5.0, n_workers=1, progress=False)
    assert a.shape == (model.n_dof, 2 * 3)
    assert np.allclose(a, b, rtol=0, atol=1e-10)


def test_pod_basis_orthonormal_and_methods_agree(snapshots):
    b = build_pod(snapshots, 0.9999999, 10)
    assert b.n_modes <= 10
    assert np.allclose(b.modes.T @ b.modes, np.eye(b.n_modes), atol=1e-10)
    assert np.allclose(b.T_mean, snapshots.mean(axis=1))
    # thin SVD reference (the snapshot matrix here is not tall enough for the eigen route,
    # so force the method of snapshots on a subsample)
    X = snapshots[:, ::4]
    b1 = build_pod(X, 0.9999999, 4)
    U, s, _ = np.linalg.svd(X - X.mean(1, keepdims=True), full_matrices=False)
    assert np.allclose(b1.singular_values[:4], s[:4], rtol=1e-6)
    assert np.allclose(np.abs(b1.modes.T @ U[:, :4]), np.eye(4), atol=1e-6)


def test_errors_decrease_with_modes(model, snapshots):
    """Held-out case: the projection error (relative L2 over the trajectory, monotone by
    construction) decreases with the number of modes, and the Galerkin ROM's L∞ error
    follows it down."""
    full = model.march(293.0, 100.0, 1.0, FLIGHT, record_every=2.0)
    scale = np.max(np.abs(full.T - 293.0))
    modes = (2, 4, 8, 16, 24)
    proj, rom_err = [], []
    for r in modes:
        b = build_pod(snapshots, 1.0 - 1e-15, r)
        P = b.T_mean + (full.T - b.T_mean) @ b.modes @ b.modes.T
        proj.append(np.linalg.norm(P - full.T) / np.linalg.norm(full.T - 293.0))
        rom = ThermalROM(model, b)
        h = rom.march(293.0, 100.0, 1.0, FLIGHT, record_every=2.0)
        rom_err.append(np.max(np.abs(h.T - full.T)) / scale)
    print("\nmodes", modes, "\nprojection L2", np.round(proj, 5),
          "\nROM Linf", np.round(rom_err, 5))
    assert all(p2 < p1 for p1, p2 in zip(proj, proj[1:]))
    assert rom_err[-1] < 0.25 * rom_err[0]
    assert all(e2 < 1.5 * e1 for e1, e2 in zip(rom_err, rom_err[1:]))
    assert rom_err[-1] < 0.05


def test_build_rom_check_and_speed(cfg, model):
    rom, info = build_thermal_rom(cfg, progress=False, model=model)
    n_runs = cfg.thermal.n_snapshot_runs + len(cold_start_cases(cfg))
    assert len(info["cases"]) == n_runs
    assert info["n_snapshots"] == n_runs * (
        round(cfg.thermal.snapshot_duration / cfg.thermal.snapshot_dt) + 1)
    assert 1 <= info["n_modes"] <= cfg.thermal.max_pod_modes
    chk = rom_check(cfg, rom, model=model)
    print("\nrom_check (test config):", {k: v for k, v in chk.items() if k != "case"})
    assert np.isfinite(chk["linf_error"]) and chk["linf_error"] < 0.5
    # the 400 s pre-heat (refresh every preheat_dt step); its speed-up is measured by
    # `hsv-gym thermal-rom check`, not asserted here (no timed unit tests)
    h = rom.march(293.0, 400.0, cfg.time.preheat_dt, FLIGHT, reconstruct=False)
    a = h.a[-1]
    lt = rom.layer_temperatures(a)
    assert lt["skin"].shape == (model.mesh.n_nodes,)
    T = rom.reconstruct(a)
    assert np.allclose(rom.surface_temperature(a), model.wall_temperature(T))
    assert np.allclose(rom.project(T), a, atol=1e-8)
    rom2 = pickle.loads(pickle.dumps(rom))
    assert np.allclose(rom2.reconstruct(a), T)
