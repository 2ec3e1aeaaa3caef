"""Batched reduced-order piston-theory loads on the Ritz basis (the per-step aero path).

Same physics as :class:`hsv_gym.aero.piston.ReducedPiston` (classic third-order piston
theory, Ashley & Zartarian 1956, exact cubic, linear DOF→panel kinematics in the
co-rotating surface frame), evaluated for N simulations at once. In the surface frame
(rotated by δ about the hinge) the wind is ``V = U (cos α_net, 0, sin α_net)``,
α_net = α + δ (Eq. 37), and the piston velocity of panel j is

    v_n = −V·n₀ + (V·t) Ψ_rot d + (V·b) Ψ_b d + Ψ_d ḋ + δ̇ arm_j + ż (−sin δ n₀ₓ + cos δ n₀_z),

with Ψ = W Φ the panel maps of the elastic basis, arm_j = n₀·(e_y × (c_j − r_h)).
Loads: generalised elastic force f = −Ψ_dᵀ (Δp A), load on the driver coordinates
q = (z, δ) through the restrained DOFs g = −Γᵀ(Δp A) with Γ = W_disp[:, r] G, and the
rigid resultants (lift along the surface normal axis z, hinge moment M_y > 0 LE-up)
from the rigid field R: (F_z, M_y) = −(W_disp R)ᵀ(Δp A).

Skin friction enters as tangential tractions τ = c_f q_e along each panel's streamwise
tangent: f_τ = P_τᵀ τ, g_τ = Γ_τᵀ τ with P_τ = (C Φ)·(t A) precomputed.

Cost per call (N = 1, 480 panels, 15 modes, this machine): ~0.1 ms; dominated by the
(N, P)×(P, m) products, done with einsum row loops so each batch member's result is
bitwise independent of the batch size. Nothing here touches full-order vectors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hsv_gym.aero.panels import PanelSet, panel_set, panel_slopes_operator
from hsv_gym.aero.piston import piston_coefficients

__all__ = ["BatchedPiston", "build_batched_piston"]


@dataclass(frozen=True, eq=False)
class BatchedPiston:
    """Precomputed panel maps (all dense, n_panels × m or × 2). Build with
    :func:`build_batched_piston`."""

    n0: np.ndarray  # (P, 3) outward normals
    t: np.ndarray  # (P, 3) streamwise in-plane tangents
    b: np.ndarray  # (P, 3) cross tangents
    area: np.ndarray  # (P,)
    arm: np.ndarray  # (P,)
    Psi_rot: np.ndarray  # (P, m)
    Psi_b: np.ndarray  # (P, m)
    Psi_d: np.ndarray  # (P, m)
    Gam: np.ndarray  # (P, 2)
    Rig: np.ndarray  # (P, 2) normal displacement per unit rigid (z, δ)
    P_tau: np.ndarray  # (P, m) modal force per unit shear stress
    G_tau: np.ndarray  # (P, 2)
    R_tau: np.ndarray  # (P, 2) rigid resultants per unit shear stress
    gamma: float = 1.4

    @property
    def n_panels(self) -> int:
        return int(self.n0.shape[0])

    def normal_velocity(self, U, alpha_net, delta, delta_dot, zdot, d, ddot) -> np.ndarray:
        """Piston velocity (N, P) [m/s]; all rigid inputs (N,), d and ḋ (N, m)."""
        U = np.asarray(U, float)[:, None]
        ca = np.cos(alpha_net)[:, None]
        sa = np.sin(alpha_net)[:, None]
        n0, t, b = self.n0, self.t, self.b
        Vn = U * (ca * n0[:, 0] + sa * n0[:, 2])
        Vt = U * (ca * t[:, 0] + sa * t[:, 2])
        Vb = U * (ca * b[:, 0] + sa * b[:, 2])
        v = (-Vn + Vt * _rows(d, self.Psi_rot) + Vb * _rows(d, self.Psi_b)
             + _rows(ddot, self.Psi_d))
        sd = np.sin(delta)[:, None]
        cd = np.cos(delta)[:, None]
        v += np.asarray(delta_dot)[:, None] * self.arm
        v += np.asarray(zdot)[:, None] * (-sd * n0[:, 0] + cd * n0[:, 2])
        return v

    def pressure_jump(self, v_n: np.ndarray, p_inf, a_inf) -> np.ndarray:
        """Δp = p − p∞ (N, P) [Pa] from the exact third-order polynomial, vacuum-clipped."""
        c1, c2, c3 = piston_coefficients(self.gamma)
        p_inf = np.asarray(p_inf, float)[:, None]
        s = v_n / np.asarray(a_inf, float)[:, None]
        poly = s * (c1 + s * (c2 + s * c3))
        return p_inf * np.maximum(poly, -1.0)

    def elastic_jacobians(self, U, p_inf, a_inf, alpha_net, delta, d
                          ) -> tuple[np.ndarray, np.ndarray]:
        """(∂f/∂d, ∂f/∂ḋ) (N, m, m) of the generalised elastic force at rest (δ̇ = ż =
        ḋ = 0) at the elastic states d (N, m): exact derivatives of the cubic piston
        polynomial, −Ψ_dᵀ diag(A p∞ P′(v/a∞)/a∞) ∂v/∂(d, ḋ); vacuum-clipped panels give 0.
        Rigid inputs (N,) [m/s, Pa, m/s, rad, rad]."""
        N, m = np.shape(d)
        z = np.zeros(N)
        v = self.normal_velocity(U, alpha_net, delta, z, z, d, np.zeros((N, m)))
        c1, c2, c3 = piston_coefficients(self.gamma)
        s = v / np.asarray(a_inf, float)[:, None]
        poly = s * (c1 + s * (c2 + s * c3))
        dP = c1 + s * (2.0 * c2 + s * 3.0 * c3)
        w = np.where(poly > -1.0, self.area * (np.asarray(p_inf, float)
                                               / np.asarray(a_inf, float))[:, None] * dP, 0.0)
        ca = np.cos(alpha_net)[:, None]
        sa = np.sin(alpha_net)[:, None]
        Vt = np.asarray(U, float)[:, None] * (ca * self.t[:, 0] + sa * self.t[:, 2])
        Vb = np.asarray(U, float)[:, None] * (ca * self.b[:, 0] + sa * self.b[:, 2])
        # row loops of einsum: each member independent of the batch size
        Jd = -(np.einsum("pk,np,pl->nkl", self.Psi_d, w * Vt, self.Psi_rot)
               + np.einsum("pk,np,pl->nkl", self.Psi_d, w * Vb, self.Psi_b))
        Jv = -np.einsum("pk,np,pl->nkl", self.Psi_d, w, self.Psi_d)
        return Jd, Jv

    def loads(self, dp: np.ndarray, tau: np.ndarray | None = None):
        """(f (N, m), g (N, 2), resultants (N, 2) = (F_z, M_y)) from Δp and shear τ."""
        w = -dp * self.area
        f = _cols(w, self.Psi_d)
        g = _cols(w, self.Gam)
        res = _cols(w, self.Rig)
        if tau is not None:
            f = f + _cols(tau, self.P_tau)
            g = g + _cols(tau, self.G_tau)
            res = res + _cols(tau, self.R_tau)
        return f, g, res


def _rows(X: np.ndarray, A: np.ndarray) -> np.ndarray:
    """X Aᵀ row by row (einsum loops: each row independent of the batch size)."""
    return np.einsum("nk,pk->np", X, A)


def _cols(X: np.ndarray, A: np.ndarray) -> np.ndarray:
    """X A row by row (einsum loops: each row independent of the batch size)."""
    return np.einsum("np,pk->nk", X, A)


def build_batched_piston(nodes: np.ndarray, skin_quads: np.ndarray, u_dofs: np.ndarray,
                         r_dofs: np.ndarray, G: np.ndarray, Phi: np.ndarray,
                         rigid_field: np.ndarray, hinge_point: np.ndarray,
                         gamma: float = 1.4) -> BatchedPiston:
    """Build the maps from the skin panels, the partition and the Ritz basis."""
    ps: PanelSet = panel_set(nodes, skin_quads)
    W_rot, W_b, t, b = panel_slopes_operator(ps, (1.0, 0.0, 0.0), cross=True)
    W_d = ps.N_to_panel
    Psi_rot = np.asarray(W_rot[:, u_dofs] @ Phi)
    Psi_b = np.asarray(W_b[:, u_dofs] @ Phi)
    Psi_d = np.asarray(W_d[:, u_dofs] @ Phi)
    Gam = np.asarray(W_d[:, r_dofs] @ G)
    Rig = np.asarray(W_d @ rigid_field)
    e_y = np.array([0.0, 1.0, 0.0])
    arm = np.sum(ps.normals * np.cross(e_y[None, :], ps.centroids - hinge_point[None, :]), 1)
    # tangential unit traction → nodal loads through C (centre translation, ¼ per node)
    C = ps.C  # (3P, n_dof)
    tA = (t * ps.areas[:, None]).reshape(-1)
    # column j of Ct = Cᵀ (traction of panel j): build as sparse product with a block map
    import scipy.sparse as sp

    P = ps.n_panels
    rows = np.repeat(np.arange(P), 3)
    cols = np.arange(3 * P)
    T = sp.csr_matrix((tA, (rows, cols)), shape=(P, 3 * P))
    TC = (T @ C).tocsr()  # (P, n_dof): nodal load of a unit shear on panel j
    P_tau = np.asarray(TC[:, u_dofs] @ Phi)
    G_tau = np.asarray(TC[:, r_dofs] @ G)
    R_tau = np.asarray(TC @ rigid_field)
    return BatchedPiston(n0=ps.normals, t=t, b=b, area=ps.areas, arm=arm, Psi_rot=Psi_rot,
                         Psi_b=Psi_b, Psi_d=Psi_d, Gam=Gam, Rig=Rig, P_tau=P_tau, G_tau=G_tau,
                         R_tau=R_tau, gamma=gamma)
