"""Configuration: the paper preset carries the paper's numbers; bad values fail clearly."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from pydantic import ValidationError

from hsv_gym.config import CONFIG_DIR, ConfigError, HsvConfig, config_hash, load_config

PAPER = CONFIG_DIR / "paper.yaml"


@pytest.fixture(scope="module")
def paper() -> HsvConfig:
    return load_config(PAPER)


def _write(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / "cfg.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def _paper_raw() -> dict:
    return yaml.safe_load(PAPER.read_text(encoding="utf-8"))


def test_paper_yaml_loads_by_path_name_and_default():
    a = load_config("envs_config/paper.yaml") if Path("envs_config/paper.yaml").exists() \
        else load_config(PAPER)
    assert a == load_config("paper") == load_config(None)
    assert a.name == "paper"


def test_table1_thicknesses(paper):
    lay = paper.layup
    assert lay.shield_thickness == pytest.approx(0.0038)       # René 41 heat shield
    assert lay.insulation_thickness == pytest.approx(0.0038)   # Min-K
    assert lay.skin_thickness == pytest.approx(0.00635)        # TIMETAL 834 skin
    assert lay.stiffener_thickness == pytest.approx(0.0254)    # 1 in stiffeners
    assert lay.emissivity == pytest.approx(0.85)


def test_geometry_from_the_paper(paper):
    g = paper.geometry
    assert g.root_chord == pytest.approx(5.2)
    assert g.le_sweep == pytest.approx(math.radians(34.0))
    assert g.te_sweep == pytest.approx(math.radians(18.0))
    assert g.thickness_ratio == pytest.approx(0.04)
    assert g.tip_chord == pytest.approx(5.2 - g.span * (math.tan(g.le_sweep)
                                                        - math.tan(g.te_sweep)))


def test_table3_envelope(paper):
    env = paper.envelope
    assert env.mach == pytest.approx((5.0, 8.0))
    assert env.alpha_net == pytest.approx((0.0, math.radians(4.0)))
    assert env.altitude == pytest.approx((25000.0, 45000.0))
    assert env.initial_temperature == pytest.approx((293.0, 1500.0))


def test_fuselage_actuator_and_time_schedule(paper):
    assert paper.fuselage.mass == pytest.approx(222222.0)
    assert paper.fuselage.stiffness == pytest.approx(8.77e8)
    f_hz = math.sqrt(paper.fuselage.stiffness / paper.fuselage.mass) / (2 * math.pi)
    assert f_hz == pytest.approx(10.0, abs=0.01)               # "10 Hz" fuselage
    assert paper.actuator.zeta == pytest.approx(1.0)
    assert paper.actuator.omega == pytest.approx(20.0)
    assert paper.time.dt_ae == pytest.approx(0.001)
    assert paper.time.dt_ht == pytest.approx(0.001)
    assert paper.time.dt_at == pytest.approx(0.1)
    assert paper.time.preheat == pytest.approx(400.0)


def test_flight_condition_sec_vi(paper):
    assert paper.flight.mach == pytest.approx(6.5)
    assert paper.flight.altitude == pytest.approx(35000.0)
    assert paper.flight.alpha == pytest.approx(math.radians(2.0))


@pytest.mark.parametrize("section, key, value, field, bound", [
    ("layup", "skin_thickness", -0.001, "layup.skin_thickness", "gt 0"),
    ("flight", "mach", 12.0, "flight.mach", "le 8"),
    ("rom", "vibration_basis", "heated", "rom.vibration_basis", "'reference' or 'pooled'"),
    ("rom", "pool_modes_per_state", 0, "rom.pool_modes_per_state", "ge 1"),
])
def test_bad_value_names_field_and_range(tmp_path, section, key, value, field, bound):
    raw = _paper_raw()
    raw[section][key] = value
    with pytest.raises(ConfigError) as exc:
        load_config(_write(tmp_path, raw))
    msg = str(exc.value)
    assert field in msg
    assert bound in msg                       # the allowed range is spelled out
    assert repr(value) in msg or str(value) in msg
    assert "cfg.yaml" in msg                  # and the file it came from


def test_unknown_key_is_rejected(tmp_path):
    raw = _paper_raw()
    raw["flight"]["mahc"] = 6.0
    with pytest.raises(ConfigError, match=r"flight\.mahc"):
        load_config(_write(tmp_path, raw))


def test_missing_file_and_preset():
    with pytest.raises(ConfigError, match="does not exist"):
        load_config("no/such/file.yaml")


def test_deg_and_km_conversion(tmp_path):
    raw = _paper_raw()
    raw["flight"].pop("alpha_deg")
    raw["flight"].pop("altitude_km")
    raw["flight"]["alpha_deg"] = 3.0
    raw["flight"]["altitude_km"] = 30.5
    raw["envelope"]["alpha_net_deg"] = [0.5, 3.5]
    cfg = load_config(_write(tmp_path, raw))
    assert cfg.flight.alpha == pytest.approx(math.radians(3.0), rel=1e-15)
    assert cfg.flight.altitude == pytest.approx(30500.0, rel=1e-15)
    assert cfg.envelope.alpha_net == pytest.approx((math.radians(0.5), math.radians(3.5)))
    # the same quantity in SI gives the same config
    raw2 = _paper_raw()
    for k in ("alpha_deg", "altitude_km"):
        raw2["flight"].pop(k)
    raw2["flight"]["alpha"] = math.radians(3.0)
    raw2["flight"]["altitude"] = 30500.0
    raw2["envelope"].pop("alpha_net_deg")
    raw2["envelope"]["alpha_net"] = [math.radians(0.5), math.radians(3.5)]
    (tmp_path / "si").mkdir()
    assert load_config(_write(tmp_path / "si", raw2)) == cfg


def test_deg_range_checked_after_conversion(tmp_path):
    raw = _paper_raw()
    raw["flight"]["alpha_deg"] = 10.0          # > 4 deg limit
    with pytest.raises(ConfigError, match=r"flight\.alpha"):
        load_config(_write(tmp_path, raw))


def test_configs_are_immutable(paper):
    with pytest.raises((ValidationError, TypeError, AttributeError)):
        paper.flight.mach = 7.0  # type: ignore[misc]
    with pytest.raises((ValidationError, TypeError, AttributeError)):
        paper.name = "other"  # type: ignore[misc]
    assert paper.flight.mach == pytest.approx(6.5)


def test_replace_returns_validated_copy(paper):
    new = paper.replace(flight={"mach": 7.0})
    assert new.flight.mach == pytest.approx(7.0)
    assert new.flight.altitude == paper.flight.altitude     # nested merge keeps the rest
    assert paper.flight.mach == pytest.approx(6.5)          # original untouched
    with pytest.raises(ConfigError, match=r"flight\.mach"):
        paper.replace(flight={"mach": 12.0})
    with pytest.raises(ConfigError, match=r"layup\.skin_thickness"):
        paper.replace(layup={"skin_thickness": -1.0})


def test_config_hash_stable_and_sensitive(paper):
    h = config_hash(paper)
    assert isinstance(h, str) and len(h) == 16
    assert config_hash(load_config(PAPER)) == h               # stable across loads
    assert config_hash(paper.replace(flight={"mach": 6.5})) == h
    assert config_hash(paper.replace(flight={"mach": 6.6})) != h
    assert config_hash(paper.replace(layup={"skin_thickness": 0.0064})) != h
    assert config_hash(load_config("test")) != h
