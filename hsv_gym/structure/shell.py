"""Four-node flat shell quadrilateral (Q4 membrane + MITC4 plate), vectorised.

Element formulation
-------------------
* 4 nodes, 6 DOF per node in GLOBAL axes ``(u, v, w, tx, ty, tz)``, element
  vectors node-major (length 24).  Natural coordinates of nodes 1..4:
  (-1,-1), (1,-1), (1,1), (-1,1) (counter-clockwise about the normal).
* Local frame per element (:func:`element_frames`): ``e3`` = unit normal from
  the cross product of the diagonals, ``e1`` = mean of the two xi-edge unit
  vectors projected onto the plane, ``e2 = e3 x e1``; origin at the node mean.
  Warped elements are projected onto this mean plane (no warping correction;
  accurate only for nearly planar elements).
* Membrane: bilinear isoparametric Q4, 2x2 Gauss.
* Bending: Reissner-Mindlin with displacement ``u(z) = u0 + z*ty``,
  ``v(z) = v0 - z*tx`` so that ``kxx = ty,x``, ``kyy = -tx,y``,
  ``kxy = ty,y - tx,x``, ``gxz = w,x + ty``, ``gyz = w,y - tx``.  Transverse
  shear uses the MITC4 assumed covariant strains tied at the edge midpoints
  (Bathe & Dvorkin, IJNME 21, 367-383, 1985) -> free of shear locking.
* Membrane-bending coupling through the laminate ``B`` matrix (offset layers);
  A/B/D blocks integrated with 2x2 Gauss.
* Drilling DOF ``tz`` (local): penalty
  ``k_d = drill_factor * 0.5*(A11 + A22)`` [Pa*m] on
  ``area*(tz_c - omega_c)^2`` with ``omega = (v,x - u,y)/2`` at the centroid
  (Hughes-Brezzi type) plus the same ``k_d*area/4`` on the nodal deviation of
  ``tz`` from its element mean (suppresses drilling hourglass modes).  Both
  terms vanish for rigid-body motions and for constant-strain states with
  ``tz = omega``, so patch and rigid-body tests are unaffected.  Default
  ``drill_factor = 1e-3``.
* Mass: consistent ``N^T N`` with translational ``m0``, first moment ``m1``
  coupling ``u-ty`` (+) and ``v-tx`` (-), rotary inertia ``m2`` on tx, ty.  The
  drilling DOF gets the same rotary inertia ``m2`` (isotropic rotational
  inertia; physically negligible, it only keeps M nonsingular).
"""

from __future__ import annotations

import numpy as np

from .laminate import SectionProps

_XI = np.array([-1.0, 1.0, 1.0, -1.0])
_ETA = np.array([-1.0, -1.0, 1.0, 1.0])
_G = 1.0 / np.sqrt(3.0)
GAUSS_2x2 = np.array([[-_G, -_G], [_G, -_G], [_G, _G], [-_G, _G]])  # unit weights


def _shape(xi: float, eta: float):
    """Bilinear shape functions N (4,) and natural derivatives dN (2,4)."""
    N = 0.25 * (1 + _XI * xi) * (1 + _ETA * eta)
    dN = np.vstack([0.25 * _XI * (1 + _ETA * eta), 0.25 * _ETA * (1 + _XI * xi)])
    return N, dN


def element_frames(xyz: np.ndarray):
    """Local frames of quads ``xyz`` (ne,4,3).

    Returns ``T3`` (ne,3,3) with rows e1, e2, e3 (so ``x_loc = T3 @ x``),
    ``local_xy`` (ne,4,2) node coordinates in the frame (origin = node mean),
    and ``area`` (ne,) (half the norm of the diagonals' cross product).
    """
    xyz = np.asarray(xyz, dtype=float)
    d = np.cross(xyz[:, 2] - xyz[:, 0], xyz[:, 3] - xyz[:, 1])
    dn = np.linalg.norm(d, axis=1)
    e3 = d / dn[:, None]
    a = xyz[:, 1] - xyz[:, 0]
    b = xyz[:, 2] - xyz[:, 3]
    g = a / np.linalg.norm(a, axis=1)[:, None] + b / np.linalg.norm(b, axis=1)[:, None]
    g -= np.einsum("ei,ei->e", g, e3)[:, None] * e3
    e1 = g / np.linalg.norm(g, axis=1)[:, None]
    e2 = np.cross(e3, e1)
    T3 = np.stack([e1, e2, e3], axis=1)
    rel = xyz - xyz.mean(axis=1, keepdims=True)
    local_xy = np.einsum("eij,enj->eni", T3[:, :2], rel)
    return T3, local_xy, 0.5 * dn


def _jac(xy: np.ndarray, dN: np.ndarray):
    """Jacobian J (ne,2,2) = dN @ xy, det, inverse, Cartesian derivatives (ne,2,4)."""
    J = np.einsum("an,enb->eab", dN, xy)
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    inv = np.empty_like(J)
    inv[:, 0, 0] = J[:, 1, 1] / det
    inv[:, 1, 1] = J[:, 0, 0] / det
    inv[:, 0, 1] = -J[:, 0, 1] / det
    inv[:, 1, 0] = -J[:, 1, 0] / det
    dNdx = np.einsum("eab,bn->ean", inv, dN)
    return J, det, inv, dNdx


def _B_mb(dNdx: np.ndarray):
    """Membrane (ne,3,24) and bending (ne,3,24) strain-displacement matrices."""
    ne = dNdx.shape[0]
    Bm = np.zeros((ne, 3, 4, 6))
    Bb = np.zeros((ne, 3, 4, 6))
    dx, dy = dNdx[:, 0], dNdx[:, 1]
    Bm[:, 0, :, 0] = dx
    Bm[:, 1, :, 1] = dy
    Bm[:, 2, :, 0] = dy
    Bm[:, 2, :, 1] = dx
    Bb[:, 0, :, 4] = dx
    Bb[:, 1, :, 3] = -dy
    Bb[:, 2, :, 4] = dy
    Bb[:, 2, :, 3] = -dx
    return Bm.reshape(ne, 3, 24), Bb.reshape(ne, 3, 24)


def _covariant_shear(xy: np.ndarray, xi: float, eta: float, direction: int):
    """Row (ne,24) of the covariant shear strain e_xi (direction 0) or e_eta (1) at a point."""
    N, dN = _shape(xi, eta)
    ne = xy.shape[0]
    g = np.einsum("n,enb->eb", dN[direction], xy)  # (x_a, y_a) tangent
    row = np.zeros((ne, 4, 6))
    row[:, :, 2] = dN[direction]
    row[:, :, 4] = N[None, :] * g[:, 0:1]  # beta_x = ty
    row[:, :, 3] = -N[None, :] * g[:, 1:2]  # beta_y = -tx
    return row.reshape(ne, 24)


def _B_shear_mitc4(xy: np.ndarray, xi: float, eta: float, inv: np.ndarray):
    """MITC4 Cartesian transverse shear B (ne,2,24) at (xi, eta)."""
    eB = _covariant_shear(xy, 0.0, -1.0, 0)
    eT = _covariant_shear(xy, 0.0, 1.0, 0)
    eL = _covariant_shear(xy, -1.0, 0.0, 1)
    eR = _covariant_shear(xy, 1.0, 0.0, 1)
    e_xi = 0.5 * (1 - eta) * eB + 0.5 * (1 + eta) * eT
    e_eta = 0.5 * (1 - xi) * eL + 0.5 * (1 + xi) * eR
    return np.einsum("eab,ebk->eak", inv, np.stack([e_xi, e_eta], axis=1))


def _to_global_matrix(K: np.ndarray, T3: np.ndarray) -> np.ndarray:
    ne = K.shape[0]
    T5 = np.zeros((ne, 8, 3, 8, 3))
    for a in range(8):
        T5[:, a, :, a, :] = T3
    T = T5.reshape(ne, 24, 24)
    return np.swapaxes(T, 1, 2) @ K @ T


def _to_global_vector(F: np.ndarray, T3: np.ndarray) -> np.ndarray:
    ne = F.shape[0]
    return np.einsum("epi,eap->eai", T3, F.reshape(ne, 8, 3)).reshape(ne, 24)


def _to_local_vector(u: np.ndarray, T3: np.ndarray) -> np.ndarray:
    ne = u.shape[0]
    return np.einsum("eij,eaj->eai", T3, u.reshape(ne, 8, 3)).reshape(ne, 24)


def shell_stiffness_local(xyz, sec: SectionProps, drill_factor: float = 1e-3) -> np.ndarray:
    """Element stiffness (ne,24,24) in local element axes."""
    T3, xy, area = element_frames(xyz)
    ne = xy.shape[0]
    C = np.zeros((ne, 6, 6))
    C[:, :3, :3] = sec.A
    C[:, :3, 3:] = sec.B
    C[:, 3:, :3] = sec.B
    C[:, 3:, 3:] = sec.D
    K = np.zeros((ne, 24, 24))
    for xi, eta in GAUSS_2x2:
        _, dN = _shape(xi, eta)
        _, det, inv, dNdx = _jac(xy, dN)
        Bm, Bb = _B_mb(dNdx)
        Bg = np.concatenate([Bm, Bb], axis=1)
        Bs = _B_shear_mitc4(xy, xi, eta, inv)
        K += np.swapaxes(Bg, 1, 2) @ ((C * det[:, None, None]) @ Bg)
        K += np.swapaxes(Bs, 1, 2) @ ((sec.As * det[:, None, None]) @ Bs)
    # drilling penalty
    if drill_factor:
        kd = drill_factor * 0.5 * (sec.A[:, 0, 0] + sec.A[:, 1, 1]) * area
        _, dN0 = _shape(0.0, 0.0)
        _, _, _, dNdx0 = _jac(xy, dN0)
        r = np.zeros((ne, 4, 6))
        r[:, :, 5] = 0.25
        r[:, :, 1] = -0.5 * dNdx0[:, 0]
        r[:, :, 0] = 0.5 * dNdx0[:, 1]
        r = r.reshape(ne, 24)
        K += kd[:, None, None] * np.einsum("ei,ej->eij", r, r)
        P = np.eye(4) - 0.25
        idx = np.arange(4) * 6 + 5
        K[:, idx[:, None], idx[None, :]] += (0.25 * kd)[:, None, None] * P
    return K


def shell_stiffness(xyz, sec: SectionProps, drill_factor: float = 1e-3) -> np.ndarray:
    """Global element stiffness (ne,24,24) of flat shell quads ``xyz`` (ne,4,3)."""
    T3, _, _ = element_frames(xyz)
    return _to_global_matrix(shell_stiffness_local(xyz, sec, drill_factor), T3)


def shell_mass(xyz, sec: SectionProps) -> np.ndarray:
    """Global consistent element mass (ne,24,24) (2x2 Gauss; see module doc)."""
    T3, xy, _ = element_frames(xyz)
    ne = xy.shape[0]
    NN = np.zeros((ne, 4, 4))
    for xi, eta in GAUSS_2x2:
        N, dN = _shape(xi, eta)
        _, det, _, _ = _jac(xy, dN)
        NN += det[:, None, None] * np.outer(N, N)[None]
    m0, m1, m2 = sec.mass_per_area, sec.first_moment, sec.rot_inertia
    M = np.zeros((ne, 4, 6, 4, 6))
    for k in range(3):
        M[:, :, k, :, k] = m0[:, None, None] * NN
    for k in range(3, 6):
        M[:, :, k, :, k] = m2[:, None, None] * NN
    M[:, :, 0, :, 4] = m1[:, None, None] * NN
    M[:, :, 4, :, 0] = m1[:, None, None] * NN
    M[:, :, 1, :, 3] = -m1[:, None, None] * NN
    M[:, :, 3, :, 1] = -m1[:, None, None] * NN
    return _to_global_matrix(M.reshape(ne, 24, 24), T3)


def shell_thermal_load(xyz, sec: SectionProps) -> np.ndarray:
    """Global equivalent nodal loads (ne,24) = int Bm^T N_T + Bb^T M_T dA."""
    T3, xy, _ = element_frames(xyz)
    ne = xy.shape[0]
    F = np.zeros((ne, 24))
    for xi, eta in GAUSS_2x2:
        _, dN = _shape(xi, eta)
        _, det, _, dNdx = _jac(xy, dN)
        Bm, Bb = _B_mb(dNdx)
        F += det[:, None] * (
            np.einsum("eai,ea->ei", Bm, sec.N_T) + np.einsum("eai,ea->ei", Bb, sec.M_T)
        )
    return _to_global_vector(F, T3)


def shell_strains(xyz, ue: np.ndarray):
    """Local membrane strains and curvatures (ne,3) each at the element centroid."""
    T3, xy, _ = element_frames(xyz)
    ul = _to_local_vector(np.asarray(ue, dtype=float), T3)
    _, dN = _shape(0.0, 0.0)
    _, _, _, dNdx = _jac(xy, dN)
    Bm, Bb = _B_mb(dNdx)
    return np.einsum("eai,ei->ea", Bm, ul), np.einsum("eai,ei->ea", Bb, ul)


def shell_stress_resultants(xyz, sec: SectionProps, ue: np.ndarray):
    """Centroidal local resultants ``N = A eps + B kappa - N_T``, ``M = B eps + D kappa - M_T``.

    ``ue`` (ne,24) global element displacements.  Returns N (ne,3) [Nxx,Nyy,Nxy]
    and M (ne,3) [Mxx,Myy,Mxy] in the element frame of :func:`element_frames`.
    """
    eps, kap = shell_strains(xyz, ue)
    N = np.einsum("eab,eb->ea", sec.A, eps) + np.einsum("eab,eb->ea", sec.B, kap) - sec.N_T
    M = np.einsum("eab,eb->ea", sec.B, eps) + np.einsum("eab,eb->ea", sec.D, kap) - sec.M_T
    return N, M


def shell_geometric_stiffness(xyz, N: np.ndarray) -> np.ndarray:
    """Global initial-stress stiffness (ne,24,24) from local membrane resultants N (ne,3).

    ``K_G = int grad(N_i)^T S grad(N_j) dA`` with ``S = [[Nxx, Nxy], [Nxy, Nyy]]``
    applied to each local translation u, v, w (2x2 Gauss).  Buckling:
    ``(K + lam K_G) phi = 0``.
    """
    T3, xy, _ = element_frames(xyz)
    ne = xy.shape[0]
    N = np.asarray(N, dtype=float)
    S = np.empty((ne, 2, 2))
    S[:, 0, 0], S[:, 1, 1] = N[:, 0], N[:, 1]
    S[:, 0, 1] = S[:, 1, 0] = N[:, 2]
    G = np.zeros((ne, 4, 4))
    for xi, eta in GAUSS_2x2:
        _, dN = _shape(xi, eta)
        _, det, _, dNdx = _jac(xy, dN)
        G += det[:, None, None] * np.einsum("eai,eab,ebj->eij", dNdx, S, dNdx)
    KG = np.zeros((ne, 4, 6, 4, 6))
    for k in range(3):
        KG[:, :, k, :, k] = G
    return _to_global_matrix(KG.reshape(ne, 24, 24), T3)
