"""Interface loads of the reduced models: force summation.

* at static equilibrium the interface load F^{W/B} balances the aerodynamic resultant
  (E3 and E2) — the required tolerance is 1 %, force summation gives round-off;
* the fuselage's free oscillation with the reduced control surface matches the one with
  the full-order surface (the P2 black box of Table 6, not produced by the ROM) — the
  ROM passes the surface's inertia to the fuselage correctly;
* ``hsv-gym validate loads --json`` reports the figures.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from hsv_gym.materials import MaterialRangeWarning
from hsv_gym.validation import heated_state, validate_loads

FLIGHTS = ((6.5, 35000.0, math.radians(2.0)), (5.0, 25000.0, math.radians(4.0)),
           (8.0, 45000.0, 0.0))


@pytest.fixture(scope="module")
def loads(test_bundle):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MaterialRangeWarning)
        return validate_loads(test_bundle, FLIGHTS, exact=True, free_oscillation=False,
                              full_order=True)


def test_static_interface_load_balances_the_aerodynamic_resultant(loads):
    assert not loads["skipped"]
    assert len(loads["flights"]) == len(FLIGHTS)
    for row in loads["flights"]:
        for case in ("E3", "E2"):
            r = row[case]
            assert r["fz_rel_err"] <= 1e-9, (row["mach"], case, r)
            assert r["my_rel_err"] <= 1e-9, (row["mach"], case, r)
            assert abs(r["resultant_F_z_N"]) > 0 and abs(r["resultant_M_y_Nm"]) > 0
    assert loads["fz_rel_err"] <= 1e-2 and loads["my_rel_err"] <= 1e-2


def test_full_order_eq25_balances_its_resultant_and_matches_the_rom_lift(loads):
    """Independent of the ROM: the full-order model's own Eq. (25) interface load at its
    static equilibrium equals its aerodynamic resultant (Rᵀ K* = 0 up to the geometric
    stiffness' rotation term), and the reduced models' lift matches it (the hinge moment
    of the coarse test basis does not: its static deformation is too far off)."""
    fo = loads["full_order"]
    assert fo["F_z_N"] == pytest.approx(fo["resultant_F_z_N"], rel=1e-6)
    assert fo["M_y_Nm"] == pytest.approx(fo["resultant_M_y_Nm"], rel=1e-2)
    assert fo["e3_fz_rel_err"] <= 1e-2 and fo["e2_fz_rel_err"] <= 1e-2


def test_rom_carries_the_rigid_mass_and_hinge_inertia(loads, test_bundle):
    assert loads["cs_mass_rigid_kg"] == pytest.approx(test_bundle.structure.mass_kg,
                                                      rel=1e-12)
    assert loads["cs_mass_rel_err"] <= 1e-8
    assert loads["hinge_inertia_rel_err"] <= 1e-2


def test_free_fuselage_oscillation_rom_matches_full_order(test_bundle):
    """A light fuselage (M_f = the surface mass, K_f for 10 Hz uncoupled): the coupled
    frequency is set by the inertia the surface passes through the interface. The E3
    ROM must give the full-order frequency within 0.5 %; a rigid surface would
    give 10/√2 = 7.07 Hz, the flexible one a little less."""
    from hsv_gym.validation import free_oscillation_hz

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MaterialRangeWarning)
        a = heated_state(test_bundle, duration=50.0)
        f = free_oscillation_hz(test_bundle, a, test_bundle.structure.mass_kg,
                                n_steps=1024)
    assert f["full_order"] == pytest.approx(10.0 / math.sqrt(2.0), rel=0.05)
    assert f["rom"] == pytest.approx(f["full_order"], rel=5e-3)


def test_cli_validate_loads_json(test_bundle, capsys):
    from hsv_gym.cli import main

    assert main(["validate", "loads", "--config", "test", "--no-exact",
                 "--no-vib", "--no-full-order", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("fz_rel_err", "my_rel_err", "cs_mass_seen_kg", "cs_mass_rigid_kg",
                "hinge_inertia_rel_err"):
        assert np.isfinite(out[key]), key
    assert out["cases"] == ["E3"]
