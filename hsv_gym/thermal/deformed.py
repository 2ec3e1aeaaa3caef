"""Heating on the deformed (elastic) surface: the thermal → structure → heating loop.

The paper (Figs. 2-3) evaluates the aerothermal load on the deformed shape. The full-order
thermal march (:meth:`hsv_gym.thermal.model.ThermalModel.march`, ``deformation=``) takes
a callable ``T -> u`` and re-evaluates the panel normals on ``X + u`` every
``deform_every`` seconds; :func:`thermal_deformation` builds that callable from the
full-order structural model: the static thermoelastic solution at the current layer
temperatures with the attachment restrained (the thermal bowing,
:meth:`hsv_gym.structure.model.StructuralModel.thermal_displacement`). No aerodynamic
load is added to it (the steady pressure load of the rigid surface is not part of this
loop; the bowing is thermal only), and the rigid rotation δ0 stays in α_net.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from hsv_gym.structure.model import DOF_PER_NODE, StructuralModel
from hsv_gym.thermal.model import ThermalModel

__all__ = ["thermal_deformation", "nodal_translations"]

Array = NDArray[np.float64]


def nodal_translations(x: Array, n_nodes: int) -> Array:
    """(n_nodes, 3) translations [m] of a full-order structural DOF vector x (n_dof,)."""
    return np.asarray(x, dtype=float).reshape(n_nodes, DOF_PER_NODE)[:, :3].copy()


def thermal_deformation(structure: StructuralModel, thermal: ThermalModel
                        ) -> Callable[[Array], Array]:
    """Callable ``T -> u``: thermal DOF temperatures T (n_dof_thermal,) [K] → nodal
    displacement u (n_struct_nodes, 3) [m] of the static thermoelastic solution at the
    layer temperatures of T (``thermal.layer_temperatures``), attachment restrained.

    Both models must be built on the same mesh. One call is one sparse factorisation of
    K(T)_uu (~1-2 s on the 13k-DOF paper mesh).
    """
    if structure.mesh.n_nodes != thermal.mesh.n_nodes or not np.array_equal(
            structure.mesh.nodes, thermal.mesh.nodes):
        raise ValueError("structure and thermal model are built on different meshes")
    n = structure.mesh.n_nodes

    def deformation(T: Array) -> Array:
        x = structure.thermal_displacement(thermal.layer_temperatures(T))
        return nodal_translations(x, n)

    return deformation
