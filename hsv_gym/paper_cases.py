"""Flight conditions and inputs of the paper's Sec. VI.B and VI.C studies.

Plain numbers, in their own module so that both the studies that reproduce those
sections (:mod:`hsv_gym.studies.vib`, :mod:`hsv_gym.studies.vic`) and the modules below
the studies that run the same cases (the hyper-reduction's training and guard scenarios,
:func:`hsv_gym.hyperreduction.validation_scenarios`; the free-oscillation check of
:func:`hsv_gym.validation.free_oscillation_hz`) read one definition without importing
the studies.
"""

from __future__ import annotations

import math

__all__ = ["VIB_MACH", "VIB_ALTITUDE", "VIB_ALPHA", "VIB_T_I", "VIB_D_ALPHA",
           "VIC_MACH", "VIC_ALTITUDE", "VIC_ALPHA", "VIC_STEP", "VIC_TAU_UP", "VIC_TAU_DOWN"]

#: Sec. VI.B: M 6.5, h 35 km, α_net 2° [-, m, rad]; the α_net pulse starts at t_i [s] and
#: rises by Δα [rad] (2° → 10°)
VIB_MACH, VIB_ALTITUDE, VIB_ALPHA = 6.5, 35000.0, math.radians(2.0)
VIB_T_I, VIB_D_ALPHA = 0.01, math.radians(8.0)

#: Sec. VI.C: M 6.5, h 35 km, α 0.1° [-, m, rad]; the commanded deflection step δ_cmd/20
#: [rad] (Eqs. 38-39), applied at τ_up and (VI.C.2) removed at τ_down [s]
VIC_MACH, VIC_ALTITUDE, VIC_ALPHA = 6.5, 35000.0, math.radians(0.1)
VIC_STEP = math.radians(3.9)
VIC_TAU_UP, VIC_TAU_DOWN = 0.01, 0.4
