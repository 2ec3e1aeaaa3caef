"""Fuselage drive modes of the compiled step: one enum shared by the operator builder
(:mod:`hsv_gym.dynamics.operators`, which stores the mode in ``dims["fus_mode"]``) and the
kernels (:mod:`hsv_gym.dynamics.kernels`, which dispatch on it in one place,
``substep_nq``, to one drive kernel per member: ``drive_spring``, ``drive_rigid``,
``drive_prescribed``). numba folds the members to integer constants at compile time.

Adding a mode: one member here, one ``drive_<name>`` kernel and one dispatch branch in
:mod:`hsv_gym.dynamics.kernels`, and whatever operator or state fields it reads
(:mod:`hsv_gym.dynamics.layout`); ``tests/test_interface_coupling.py`` builds and steps a
simulation for every member (and wants an expectation per member), so a member without
a drive branch fails there.
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["FuselageMode", "FUSELAGE_MODES"]


class FuselageMode(IntEnum):
    """How the interface coordinates q⁽ⁿ⁺¹⁾ driven by the fuselage are found."""

    #: mass-spring fuselage (Eqs. 26-29) driven by the surface's interface load: Table 2
    #: secant / quasi-Newton iterations
    SPRING = 0
    #: fixed mount (Sec. VI.C): q⁽ⁿ⁺¹⁾ = 0
    RIGID = 1
    #: enforced attachment motion z(t) (the Eq. 33 ROM study)
    PRESCRIBED = 2


#: the user-facing names (``Simulation(fuselage=...)``, ``build_operators(fuselage=...)``)
FUSELAGE_MODES: dict[str, FuselageMode] = {m.name.lower(): m for m in FuselageMode}
