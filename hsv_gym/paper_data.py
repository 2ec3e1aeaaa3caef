"""Numbers quoted from the paper (Falkiewicz, Frendreis & Cesnik), for comparison only.

Nothing in the physics reads these: they are what results are put beside.
"""

from __future__ import annotations

__all__ = ["TABLE7_HZ", "TABLE4", "CS_FUSELAGE_MASS_RATIO"]

#: Table 7: first ten natural frequencies at the 400 s heated state (M 6.5, α_net 2°,
#: h 35 km) [Hz].
TABLE7_HZ = (25.1, 35.6, 53.2, 54.3, 86.1, 98.1, 130.0, 144.0, 163.0, 183.0)

#: Table 4: (ω_i rad/s, μ_i m) of the enforced attachment motion of Eq. (33).
TABLE4 = ((6.9, 0.015), (43.2, 0.015), (121.1, 0.015))

#: Sec. VI.B: the control-surface inertia lowers the coupled fuselage frequency from
#: 9.77 Hz to 8.79 Hz, i.e. (for a rigid surface on a mass-spring fuselage) a surface /
#: fuselage mass ratio m_CS / M_f = (9.77 / 8.79)² − 1 ≈ 0.235 (implied, not stated).
CS_FUSELAGE_MASS_RATIO = (9.77 / 8.79) ** 2 - 1.0
