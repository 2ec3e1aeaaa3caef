"""Full-order partitioned reference dynamics (E1, P1/P2 of the paper's Tables 5-6).

The verification path beside the production step (the compiled kernels of
:mod:`hsv_gym.dynamics.kernels` behind :mod:`hsv_gym.dynamics.simulation`): plain
numpy/scipy black boxes, sparse and full order, for the validation studies
(:mod:`hsv_gym.validation`, ``hsv-gym validate``), the Sec. VI.B study and the E1
benchmark. Nothing in the simulator or the envs imports it.

* :mod:`~hsv_gym.dynamics.reference.integrator` — the three-level scheme (Eqs. 18-22);
* :mod:`~hsv_gym.dynamics.reference.fuselage` — the driving systems (point mass, rigid
  mount) behind the :class:`~hsv_gym.dynamics.reference.fuselage.Fuselage` protocol;
* :mod:`~hsv_gym.dynamics.reference.control_surface` — the full-order driven surface;
* :mod:`~hsv_gym.dynamics.reference.coupling` — the Table 2 secant coupling;
* :mod:`~hsv_gym.dynamics.reference.monolithic` — the monolithic counterpart (P1);
* :mod:`~hsv_gym.dynamics.reference.full_order` — :class:`FullOrderSetup` (the model at a
  thermal state) and :func:`march_full_order`, the one partitioned full-order march.
"""

from hsv_gym.dynamics.reference.full_order import (
    FullOrderMarch,
    FullOrderSetup,
    full_order_setup,
    march_full_order,
)

__all__ = ["FullOrderSetup", "FullOrderMarch", "full_order_setup", "march_full_order"]
