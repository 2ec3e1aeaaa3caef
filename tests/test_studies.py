"""Reproduction studies (Sec. VI.B, VI.C.1, VI.C.2): helpers, output schema, basic physics.

Shortened runs on the coarse ``test`` config (short pre-heat, 0.5 s simulated); the
full-length paper runs are ``hsv-gym reproduce all``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hsv_gym.cli import main
from hsv_gym.config import load_config
from hsv_gym.rom.bundle import load_or_build
from hsv_gym.studies import STUDIES, run_study
from hsv_gym.studies.common import (
    amplitude_spectrum,
    first_peak,
    major_peaks,
    oscillation_ratio,
    peak_ratio,
    pointwise_ratio,
    quantity,
    refine_peak,
    write_results,
)

DURATION, PREHEAT = 0.5, 20.0


@pytest.fixture(scope="module")
def bundle():
    return load_or_build(load_config("test"))


@pytest.fixture(scope="module")
def outputs(bundle, tmp_path_factory):
    """All three studies written into one folder (results merged)."""
    out = tmp_path_factory.mktemp("repro")
    res = {name: run_study(name, bundle, out, duration=DURATION, preheat=PREHEAT,
                           **({"mass_check": False} if name == "vib" else {}))
           for name in STUDIES}
    return out, res


def _hf_energy(f, A, f_lo=15.0):
    return float(np.sum(np.asarray(A)[np.asarray(f) >= f_lo] ** 2))


# ---------------------------------------------------------------------------- helpers
def test_spectrum_amplitude_and_subbin_peak():
    dt, n = 1e-3, 1024
    t = np.arange(n) * dt
    f_bin = 10 / (n * dt)  # exactly on bin 10
    f, A = amplitude_spectrum(2.5 + 3.0 * np.sin(2 * np.pi * f_bin * t), dt)
    assert f[1] - f[0] == pytest.approx(1 / 1.024)
    assert A[10] == pytest.approx(3.0, rel=1e-9) and A[0] == pytest.approx(0.0, abs=1e-9)
    x = np.sin(2 * np.pi * 8.95 * t) + 0.05 * np.sin(2 * np.pi * 54.0 * t)
    f, A = amplitude_spectrum(x, dt)
    peaks = major_peaks(f, A)
    assert peaks[0]["f_hz"] == pytest.approx(8.79, abs=0.01)  # bin 9, as the paper
    assert refine_peak(x, dt, peaks[0]["f_hz"]) == pytest.approx(8.95, abs=0.05)
    assert any(abs(p["f_hz"] - 54.0) < 1.0 for p in peaks)
    assert first_peak(peaks)["f_hz"] == pytest.approx(8.79, abs=0.01)


def test_ratio_helpers():
    t = np.linspace(0, 1, 11)
    stat = np.full(11, 2.0)
    dyn = stat + np.where(t > 0.45, 4.0, 0.0)
    assert pointwise_ratio(t, dyn, stat) == pytest.approx(3.0)
    assert peak_ratio(t, dyn, stat, 0.0, 0.4) == pytest.approx(1.0)
    r = oscillation_ratio(t, dyn, stat, step=2.0, t0=0.5)
    assert r["rms"] == pytest.approx(2.0) and r["max"] == pytest.approx(2.0)
    assert math.isnan(peak_ratio(t, dyn, stat, 5.0, 6.0))


def test_write_results_merges(tmp_path):
    write_results(tmp_path, "a", {"x": quantity(1.0, 2.0, "Hz", "x")}, {"title": "A"})
    write_results(tmp_path, "b", {"y": quantity(float("nan"), None)}, {"title": "B"})
    data = json.loads((tmp_path / "results.json").read_text())
    assert set(data) == {"a", "b", "_meta"}
    assert data["b"]["y"]["ours"] is None
    md = (tmp_path / "results.md").read_text()
    assert "## A" in md and "## B" in md and "| x | 2 | 1 | Hz |" in md
    write_results(tmp_path, "c", {"z": quantity(1.0, 2.0, "-", "max |x|")}, {"title": "C"})
    assert r"| max \|x\| | 2 | 1 | - |" in (tmp_path / "results.md").read_text()


# ---------------------------------------------------------------------------- studies
def test_results_schema_and_figures(outputs):
    out, res = outputs
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert set(STUDIES) <= set(data)
    for name in STUDIES:
        assert data[name], name
        for key, q in data[name].items():
            assert {"ours", "paper"} <= set(q), (name, key)
        figs = data["_meta"][name]["figures"]
        assert figs and all((out / f).stat().st_size > 1000 for f in figs)
    md = (out / "results.md").read_text(encoding="utf-8")
    for token in ("VI.B", "VI.C.1", "VI.C.2", "8.79", "127", "528"):
        assert token in md


def test_vib_physics(outputs, bundle):
    _, res = outputs
    r = res["vib"]
    runs = r["series"]["runs"]
    for dta in r["series"]["dt_alphas"]:
        sd = runs[(dta, "dynamic")]["spectra"]["F_z"]
        ss = runs[(dta, "static")]["spectra"]["F_z"]
        # CS inertia puts the CS modes into the interface load; the static CS does not
        assert _hf_energy(sd["f"], sd["A"]) > 100 * _hf_energy(ss["f"], ss["A"])
        # temperatures identical between CS Dynamic and CS Static
        for k in ("T_min", "T_max"):
            assert np.max(np.abs(runs[(dta, "dynamic")][k] - runs[(dta, "static")][k])) < 1.0
    # CS Static: the fuselage oscillates at its uncoupled 10 Hz; CS inertia lowers it
    q = r["quantities"]
    assert q["fus_f1_stat_fine_hz_dt0.03"]["ours"] == pytest.approx(10.0, abs=0.8)
    assert q["fus_f1_dyn_fine_hz_dt0.03"]["ours"] < q["fus_f1_stat_fine_hz_dt0.03"]["ours"]
    # weight = lift at the start: the fuselage starts in equilibrium
    run = runs[(0.03, "static")]
    assert abs(run["z"][5]) < 1e-6
    assert q["M_f_kg"]["ours"] * bundle.cfg.fuselage.gravity == pytest.approx(
        q["lift_N"]["ours"], rel=1e-6)


def test_vic_physics(outputs):
    _, res = outputs
    for name in ("vic1", "vic2"):
        r = res[name]
        rd, rs = r["series"]["runs"]["dynamic"], r["series"]["runs"]["static"]
        assert r["quantities"]["T_diff_max_K"]["ours"] < 1.0
        sp = r["series"]["spectrum"]
        assert _hf_energy(sp["f"], sp["dynamic"]) > 100 * _hf_energy(sp["f"], sp["static"])
        # the rigid mount: identical rotation history in both models
        np.testing.assert_allclose(rd["delta"], rs["delta"], rtol=0, atol=1e-15)
        assert math.degrees(rd["delta"][int(0.01 / 1e-3)]) == pytest.approx(0.0, abs=1e-12)
    d1 = res["vic1"]["series"]["runs"]["dynamic"]["delta"]
    assert np.all(np.diff(d1) >= -1e-15)  # critically damped step: monotonic rise
    d2 = res["vic2"]["series"]["runs"]["dynamic"]["delta"]
    assert d2[-1] < d2[int(0.4 / 1e-3)]  # command reversed at 0.4 s


def test_cli_reproduce(tmp_path, capsys):
    rc = main(["reproduce", "vic2", "--out", str(tmp_path), "--config", "test",
               "--duration", "0.1", "--preheat", "5", "--no-figures"])
    assert rc == 0
    data = json.loads((tmp_path / "results.json").read_text())
    assert "vic2" in data and (tmp_path / "results.md").exists()
    assert main(["reproduce", "vic1", "--out", str(tmp_path), "--config", "test",
                 "--duration", "-1"]) == 2
    assert "duration" in capsys.readouterr().err
