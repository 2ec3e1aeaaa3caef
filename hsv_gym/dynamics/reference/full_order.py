"""The full-order partitioned march (E1/P2) in one place.

:func:`full_order_setup` puts the full-order model of a ROM bundle at a thermal state
(partitioned M and K*(T), constraint modes U G, thermal loads, thermal deformation
x_T = K*_uu⁻¹ F^H_u) into a :class:`FullOrderSetup`; :func:`march_full_order` marches
the point-mass fuselage and the full-order control surface from it with the Table 2
secant coupling, thermal loads held, no aerodynamic loads, released at rest with the
spring unstretched (z = 0) and the surface at its thermal deformation. The coupling
validation (P2, :func:`hsv_gym.validation.validate_coupling`), the Sec. VI.B free
oscillation (:func:`hsv_gym.validation.free_oscillation_hz`) and
``benchmarks/bench_sim_step.py`` (E1 step cost) all march through it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse.linalg as spla

from hsv_gym.dynamics.reference.control_surface import FullOrderCS
from hsv_gym.dynamics.reference.coupling import secant_couple
from hsv_gym.dynamics.reference.fuselage import PointMassFuselage

if TYPE_CHECKING:
    from hsv_gym.rom.bundle import RomBundle

__all__ = ["FullOrderSetup", "FullOrderMarch", "full_order_setup", "march_full_order"]


@dataclass(frozen=True, eq=False)
class FullOrderSetup:
    """Full-order control-surface model at one thermal state.

    ``structure``: the bundle's full-order structural model; ``thermal``: its thermal
    state (K*(T), F^H(T)); ``Mb`` / ``Kb``: partitioned M and K*(T) (blocks rr, ru, ur,
    uu); ``UG``: constraint modes times the rigid map (n_u, 2); ``FHu`` / ``FHr``: thermal
    loads on the unrestrained / restrained DOFs [N]; ``xT``: thermal deformation
    K*_uu⁻¹ F^H_u [m]."""

    structure: Any
    thermal: Any
    Mb: dict
    Kb: dict
    UG: np.ndarray
    FHu: np.ndarray
    FHr: np.ndarray
    xT: np.ndarray


def full_order_setup(bundle: RomBundle, a: np.ndarray) -> FullOrderSetup:
    """The full-order model of ``bundle`` at the thermal state of POD coordinates ``a``."""
    sm = bundle.structure
    st = sm.thermal_state(bundle.thermal.layer_temperatures(a))
    Mb = sm.partition(sm.M)
    Kb = sm.partition(st.Kstar)
    lu = spla.splu(Kb["uu"].tocsc())
    UG = sm.constraint_modes(st.Kstar, lu)
    FHu, FHr = st.FH[sm.u_dofs], st.FH[sm.r_dofs]
    xT = lu.solve(FHu)
    return FullOrderSetup(sm, st, Mb, Kb, UG, FHu, FHr, xT)


@dataclass(frozen=True, eq=False)
class FullOrderMarch:
    """Result of :func:`march_full_order`: interface coordinates ``x_r`` (n+1,
    n_interface) [m] at t = 0, Δt, ..., nΔt; ``probes`` (n+1, n_probes): the total
    unrestrained motion at the requested positions of ``u_dofs`` [m] (``None`` when
    none were asked for); the most secant updates of any step; the wall time of the step
    loop alone (construction and factorisation excluded) [s]."""

    x_r: np.ndarray
    probes: np.ndarray | None
    max_secant_updates: int
    loop_s: float


def march_full_order(setup: FullOrderSetup, n_steps: int, dt: float, *,
                     fuselage_mass: float, fuselage_stiffness: float, gravity: float,
                     tol: float, max_iter: int,
                     probes: np.ndarray | None = None) -> FullOrderMarch:
    """March ``n_steps`` of Δt = ``dt`` of the partitioned full-order system (P2 of
    Table 6): the :class:`~hsv_gym.dynamics.reference.fuselage.PointMassFuselage`
    (M_f, K_f, g) drives the
    :class:`~hsv_gym.dynamics.reference.control_surface.FullOrderCS` through
    :func:`~hsv_gym.dynamics.reference.coupling.secant_couple` (``tol``, ``max_iter``),
    thermal loads held at ``setup``'s, δ = 0, no aerodynamic loads. ``probes``: positions
    in ``u_dofs`` whose total motion U G q + x^E is recorded."""
    sm = setup.structure
    cs = FullOrderCS(setup.Mb, setup.Kb, sm.G, setup.UG, dt)
    g0 = sm.G.T @ setup.FHr
    cs.initialise(setup.xT.copy(), np.zeros(2), g0)
    fus = PointMassFuselage(fuselage_mass, fuselage_stiffness, gravity, dt)
    x_rows = [fus.state.x_n.copy()]
    p_rows = [setup.xT[probes]] if probes is not None else []
    max_upd = 0
    t0 = time.perf_counter()
    for k in range(n_steps):
        cs.set_next_loads(setup.FHu, g0, 0.0)
        res = secant_couple(fus, cs, (k + 1) * dt, tol=tol, max_iter=max_iter)
        cs.accept()
        fus.accept(res.x_r, fus.applied_load((k + 1) * dt))
        max_upd = max(max_upd, res.n_updates)
        x_rows.append(res.x_r)
        if probes is not None:
            p_rows.append(setup.UG[probes] @ cs.state.q_n + cs.state.d_n[probes])
    loop_s = time.perf_counter() - t0
    return FullOrderMarch(np.array(x_rows), np.array(p_rows) if probes is not None else None,
                          max_upd, loop_s)
