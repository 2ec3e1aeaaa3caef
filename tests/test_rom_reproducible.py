"""A ROM build is reproducible across BLAS/numba thread counts up to round-off: the Ritz
vectors have canonical signs, and the round-off-tolerant fingerprint that shipped
policies are checked against agrees between the builds (the bitwise identity need not)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np

from hsv_gym.envs.env_state import (
    FINGERPRINT_TOL,
    fingerprint_distance,
    operators_fingerprint,
    rom_fingerprint,
)
from hsv_gym.rom.structural import canonical_signs


def test_canonical_signs_undo_any_column_negation():
    rng = np.random.default_rng(0)
    Phi = rng.normal(size=(50, 6))
    flips = np.array([1, -1, -1, 1, -1, 1.0])
    np.testing.assert_array_equal(canonical_signs(Phi * flips), canonical_signs(Phi))
    c = canonical_signs(Phi)
    assert np.all(np.abs(c) == np.abs(Phi))


_CHILD = textwrap.dedent("""
    import json, warnings
    import gymnasium as gym
    import hsv_gym  # noqa: F401
    from hsv_gym.envs.env_state import rom_fingerprint
    from hsv_gym.rom.bundle import load_or_build
    from hsv_gym.config import load_config
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b = load_or_build(load_config("test"), progress=False)
        env = gym.make("hsv_gym/CoupledPitch-v3", config="test", preheat_s=4.0)
    print(json.dumps({"fp": rom_fingerprint(env.unwrapped._core),
                      "phi": b.basis.Phi.tolist()}))
""")


def test_a_single_thread_rebuild_matches_the_session_rom(test_bundle, tmp_path):
    """The session's test ROM (default threads) against a rebuild in a fresh cache with
    one BLAS/numba thread (before canonical signs, 6 of its 9 Ritz vectors came out
    negated)."""
    import gymnasium as gym

    env = gym.make("hsv_gym/CoupledPitch-v3", config="test", preheat_s=4.0)
    fp = rom_fingerprint(env.unwrapped._core)
    env.close()
    child_env = {**os.environ, "HSV_GYM_CACHE": str(tmp_path), "NUMBA_NUM_THREADS": "1",
                 "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", _CHILD], env=child_env, check=True,
                         capture_output=True, text=True, timeout=900)
    doc = json.loads(out.stdout.strip().splitlines()[-1])
    phi = np.asarray(doc["phi"])
    np.testing.assert_allclose(phi, test_bundle.basis.Phi, atol=1e-8 * np.abs(phi).max())
    dist = fingerprint_distance(fp, doc["fp"])
    assert dist <= FINGERPRINT_TOL, dist
    assert fingerprint_distance(fp, {**fp, "layout": "0" * 16}) == float("inf")


def test_fingerprint_sees_one_flipped_entry_but_not_round_off(test_bundle):
    """One negated operator entry of moderate size (say one mode-shape value) among
    ~23k moves the fingerprint far beyond the tolerance (measured 4e-3); a relative
    noise of 1e-9 on every entry does not (1e-10)."""
    import gymnasium as gym

    env = gym.make("hsv_gym/CoupledPitch-v3", config="test", preheat_s=4.0)
    ops = env.unwrapped._core.sim.operators
    W, WI = np.array(ops.W, copy=True), ops.WI
    f0 = rom_fingerprint(env.unwrapped._core)
    env.close()

    def fp(w):
        return operators_fingerprint(w, WI)

    assert fp(W) == f0
    rng = np.random.default_rng(1)
    mid = np.flatnonzero((np.abs(W) > 1e-3) & (np.abs(W) < 1.0))
    flipped = W.copy()
    flipped[rng.choice(mid)] *= -1.0
    assert fingerprint_distance(f0, fp(flipped)) > 100 * FINGERPRINT_TOL
    noisy = W * (1.0 + 1e-9 * rng.standard_normal(W.size))
    assert fingerprint_distance(f0, fp(noisy)) < 1e-3 * FINGERPRINT_TOL
