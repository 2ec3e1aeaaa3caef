"""Exact-geometry piston-theory reference for the tests (not package code).

:func:`evaluate_full` rebuilds the panels on the deformed, rotated surface and evaluates
:func:`hsv_gym.aero.piston.piston_pressure` there: the oracle the linearised-kinematics
models (:class:`~hsv_gym.aero.piston.LinearizedPiston`, ``ReducedPiston``) are checked
against. :func:`local_edge` is the local-piston reference state of a set of panels from
the package's own gas dynamics (:func:`hsv_gym.flow.local_edge_state`).
"""

from __future__ import annotations

import numpy as np

from hsv_gym.aero.panels import PanelSet
from hsv_gym.aero.piston import (
    PistonEdgeState,
    PistonFlow,
    _base_wind,
    _rot_y,
    edge_state_from_facets,
    piston_pressure,
)
from hsv_gym.atmosphere import FreeStream, sutherland_viscosity
from hsv_gym.flow import local_edge_state

E_Y = np.array([0.0, 1.0, 0.0])
R_AIR = 287.05  # PistonFlow.from_mach's gas constant


def local_edge(flow: PistonFlow, normals, alpha_net: float | None = None) -> PistonEdgeState:
    """Shock-expansion edge state of panels with outward ``normals`` (n, 3) in the wind
    ``d = (cos α_net, 0, sin α_net)`` (``α_net`` default ``flow.alpha``)."""
    a_net = flow.alpha if alpha_net is None else float(alpha_net)
    n = np.asarray(normals, dtype=float)
    d = np.array([np.cos(a_net), 0.0, np.sin(a_net)])
    T = flow.a_inf ** 2 / (flow.gamma * R_AIR)
    fs = FreeStream(mach=flow.mach, altitude_m=0.0, T=T, p=flow.p_inf, rho=flow.rho_inf,
                    a=flow.a_inf, U=flow.U, q=flow.q_inf, mu=float(sutherland_viscosity(T)),
                    gamma=flow.gamma, R=R_AIR)
    theta = np.arcsin(np.clip(-(n @ d), -1.0, 1.0))
    return edge_state_from_facets(local_edge_state(fs, theta), n, a_net)


def rigid_surface_velocity(points, *, omega_y: float = 0.0, pivot=(0.0, 0.0, 0.0),
                           zdot: float = 0.0) -> np.ndarray:
    """Velocity (n,3) of points under a rotation rate ``omega_y`` about the y-parallel axis
    through ``pivot`` (e.g. δ̇ about the hinge, LE-up positive) plus a translation ż:
    ``ẋ = ω e_y × (r − r_p) + (0, 0, ż)``."""
    r = np.asarray(points, dtype=float) - np.asarray(pivot, dtype=float)[None, :]
    v = omega_y * np.cross(E_Y[None, :], r)
    v[:, 2] += zdot
    return v


def evaluate_full(panels: PanelSet, flow: PistonFlow, x=None, xdot=None, *, delta: float = 0.0,
                  delta_dot: float = 0.0, zdot: float = 0.0, q: float = 0.0,
                  hinge_point=(0.0, 0.0, 0.0), rotation_point=None, model: str = "classic",
                  edge: PistonEdgeState | None = None, order: int | None = None,
                  clip_vacuum: bool = True):
    """Exact-geometry piston pressure on the deformed, rotated surface.

    Works in the surface frame (co-rotating with δ about the hinge): the panels are
    rebuilt on ``nodes + u`` (``x``: elastic DOFs in that frame), the wind is the base
    wind rotated by ``Δ = α + δ − α_net,0`` (classic: α_net,0 = 0, i.e. the freestream at
    α + δ; local: the edge velocities rotated), and the centre velocity is
    ``u̇_c + (δ̇ + q) e_y × (c − r_h) + ż Rᵀe_z + q e_y × Rᵀ(r_h − r_cg)`` (``R`` the
    rotation by δ about +y; ``q`` body pitch rate about ``rotation_point``).

    Returns ``(p (n,), deformed PanelSet)``; forces ``panel_forces(p, ps.normals, ps.areas,
    flow.p_inf)`` are in the surface frame (rotate by R for body axes).
    """
    ps = panels if x is None else panels.deformed(x)
    n_p = ps.n_panels
    V_b, a0, _, _ = _base_wind(flow, n_p, model, edge, 0.0)
    dA = flow.alpha + delta - a0
    V = V_b @ _rot_y(-dA).T
    r_h = np.asarray(hinge_point, dtype=float)
    Rt = _rot_y(delta).T
    vel = rigid_surface_velocity(ps.centroids, omega_y=delta_dot + q, pivot=r_h)
    vel += zdot * (Rt @ np.array([0.0, 0.0, 1.0]))[None, :]
    if q != 0.0:
        r_cg = r_h if rotation_point is None else np.asarray(rotation_point, dtype=float)
        vel += q * np.cross(E_Y, Rt @ (r_h - r_cg))[None, :]
    if xdot is not None:
        vel += (panels.C @ np.asarray(xdot, dtype=float)).reshape(n_p, 3)
    if model == "classic":
        p = piston_pressure(flow, ps.normals, vel, order=order, wind=V, clip_vacuum=clip_vacuum)
    else:
        p = piston_pressure(flow, ps.normals, vel, order=order, model="local", edge=edge,
                            wind=V, clip_vacuum=clip_vacuum)
    return p, ps
