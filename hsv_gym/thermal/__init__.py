"""hsv_gym.thermal subpackage: aerothermal BC, full-order conduction model, POD ROM."""

from hsv_gym.thermal.heating import (
    PreparedHeating,
    SurfaceFlow,
    SurfaceHeating,
    build_surface_flow,
    panel_edge_states,
    surface_heating,
)
from hsv_gym.thermal.model import (
    ThermalDivergenceError,
    ThermalHistory,
    ThermalLayer,
    ThermalModel,
    build_slab,
    build_thermal_model,
)
from hsv_gym.thermal.pod import (
    PODBasis,
    ThermalROM,
    build_pod,
    build_thermal_rom,
    collect_snapshots,
    rom_check,
    sample_envelope,
)

__all__ = [
    "PreparedHeating", "SurfaceFlow", "SurfaceHeating", "build_surface_flow",
    "panel_edge_states", "surface_heating", "ThermalLayer", "ThermalDivergenceError",
    "ThermalHistory", "ThermalModel", "build_slab", "build_thermal_model", "PODBasis",
    "ThermalROM", "build_pod", "build_thermal_rom", "collect_snapshots", "rom_check",
    "sample_envelope",
]
