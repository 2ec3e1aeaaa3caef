"""TEST ORACLE (not product code): the original numpy transcription of the coupled step.

The interface loads F^W, F^{W/B} are recovered by force summation
(the aerodynamic resultants minus the surface's inertia, :mod:`hsv_gym.rom.structural`)
instead of the stiffness form; the rest is the original numpy code.

The methods below are the numpy step of ``hsv_gym/dynamics/simulation.py`` as it was
before the compiled kernels replaced it (verified then against the P1/P2
full-order reference), kept verbatim so the tests can check the compiled step against
an independent, line-by-line numpy implementation of Eqs. (18)-(29), (34)-(36), the
Δt_AT refresh (PreparedHeating, kriging by ``RomBundle.surrogate_batch``) and the
Table 2 secant. It starts from a copy of a (compiled) :class:`Simulation`'s state after
its reset, so only the time marching is compared.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from hsv_gym.atmosphere import freestream
from hsv_gym.dynamics.simulation import Simulation

SimState = SimpleNamespace


class SimulationError(RuntimeError):
    pass


class NumpyStep:
    """Numpy marching of a copy of ``sim``'s state (same bundle, models and settings)."""

    def __init__(self, sim) -> None:
        self.bundle = sim.bundle
        self.n = sim.n
        self.m = sim.m
        self.dt = sim.dt
        self.n_ht = sim.n_ht
        self.n_at = sim.n_at
        self.cs_model = sim.cs_model
        self.fuselage = sim.fuselage
        self.base_motion = sim.base_motion
        self.aero = sim.aero
        self.freeze_thermal = sim.freeze_thermal
        self.tol = sim.tol
        self.max_iter = sim.max_iter
        self.actuator = sim.actuator
        self.ops = sim.ops
        th = self.bundle.thermal
        self._G_th, self._H_th = th.step_operators(self.dt * self.n_ht, 1.0)
        self._HB = self._H_th @ th.B_r
        self._Hf = self._H_th @ th.f0
        self._freestreams: dict = {}
        st = sim.state
        self.state = SimpleNamespace(**{k: np.array(getattr(st, k), copy=True)
                                        for k in st.FIELD_NAMES})
        self._factor(self.state)

    @property
    def time(self) -> np.ndarray:
        return self.state.step * self.dt

    def advance(self, delta_cmd, n_steps: int) -> dict[str, np.ndarray]:
        cmd = np.broadcast_to(np.asarray(delta_cmd, dtype=float), (self.n,)).copy()
        rec = {k: np.empty((n_steps, self.n)) for k in ("M_y", "M_qs", "delta", "F_z", "z")}
        for j in range(n_steps):
            with np.errstate(all="ignore"):
                self._step(cmd)
            s = self.state
            rec["M_y"][j], rec["M_qs"][j] = s.F_wb[:, 1], s.M_qs
            rec["delta"][j], rec["F_z"][j] = s.act[:, 0], s.F_wb[:, 0]
            rec["z"][j] = s.q_n[:, 0]
        return rec

    def alpha_net(self, s: SimState | None = None, step_offset: int = 0) -> np.ndarray:
        s = self.state if s is None else s
        t = (s.step + step_offset) * self.dt
        on = (t >= s.pulse[:, 0] - 1e-12) & (t < s.pulse[:, 0] + s.pulse[:, 1] - 1e-12)
        return s.alpha + np.where(on, s.pulse[:, 2], 0.0) + s.act[:, 0]

    def _stiffness(self, s: SimState, idx: np.ndarray) -> None:
        """Update k*, Φᵀ F^H, Gᵀ F^H_r from the thermal state of batch members idx."""
        if self.cs_model == "rom_exact":
            samp, ops = self.bundle.exact_sample(s.a[0])
            s.k[0], s.fH[0], s.gH[0] = samp.k, samp.fH, samp.gH
            self.ops = ops  # E2: right-hand-side operators at the actual state too
        else:
            K, fH, gH = self.bundle.surrogate_batch(s.a[idx])
            s.k[idx], s.fH[idx], s.gH[idx] = K, fH, gH
        self._factor(s, None if self.cs_model == "rom_exact" else idx)

    def _factor(self, s: SimState, idx: np.ndarray | None = None) -> None:
        """Step matrices H1⁻¹, H3, H4 (Eqs. 22a, c, d), k*⁻¹ and the static thermal
        deformation d_T of all members, or only of the members ``idx`` (a refresh)."""
        m = self.m
        dt2 = self.dt**2
        I = np.eye(m)
        k = s.k if idx is None else s.k[idx]
        # optional modal viscous damping c = 2 ζ √k_ii (mass-normalised basis); the paper
        # uses none (ζ = 0): then H1, H3, H4 are exactly Eqs. (22a, c, d)
        zeta = self.bundle.cfg.rom.structural_damping
        kd = np.sqrt(np.clip(np.einsum("nii->ni", k), 0.0, None))
        C = (2.0 * zeta * kd)[:, :, None] * I[None] / (2.0 * self.dt)
        H1 = I / dt2 + C + k / 3.0
        try:
            H1inv = np.linalg.inv(H1)
            kinv = np.linalg.inv(k)
        except np.linalg.LinAlgError as err:
            raise SimulationError(f"singular reduced stiffness: {err}") from None
        H3 = 2 * I / dt2 - k / 3.0
        H4 = -I / dt2 + C - k / 3.0
        fH = s.fH if idx is None else s.fH[idx]
        dT = np.einsum("nij,nj->ni", kinv, fH)
        if idx is None:
            self._H1inv, self._kinv, self._H3, self._H4, self._dT = H1inv, kinv, H3, H4, dT
        else:
            if getattr(self, "_H1inv", None) is None or self._H1inv.shape[0] != self.n:
                N = self.n  # first (partial) reset: members not reset yet stay zero
                self._H1inv, self._kinv = np.zeros((N, m, m)), np.zeros((N, m, m))
                self._H3, self._H4, self._dT = np.zeros((N, m, m)), np.zeros((N, m, m)), \
                    np.zeros((N, m))
            self._H1inv[idx], self._kinv[idx], self._H3[idx] = H1inv, kinv, H3
            self._H4[idx], self._dT[idx] = H4, dT

    def _refresh_due(self, s: SimState) -> None:
        """Δt_AT refresh (heating, friction, stiffness) of the members whose step count is a
        positive multiple of n_at, at the start of their next step (t = t_n; the reset
        did the one at t = 0). Every step runs this once, before it advances."""
        if self.freeze_thermal:
            return
        due = np.flatnonzero(((s.step % self.n_at) == 0) & (s.step > 0))
        if due.size:
            self._heating(s, due)
            self._stiffness(s, due)

    def _heating(self, s: SimState, idx: np.ndarray) -> None:
        """Re-evaluate surface flux and friction (Δt_AT refresh) for members idx."""
        th = self.bundle.thermal
        an = self.alpha_net(s)
        for i in idx:
            key = (float(s.mach[i]), float(s.altitude[i]))
            fs = self._freestreams.get(key)
            if fs is None:  # the standard-atmosphere call is the slow part: memoise it
                if len(self._freestreams) > 256:
                    self._freestreams.clear()
                fs = self._freestreams[key] = freestream(*key)
            prep = th.surface.prepare(fs, float(an[i]))
            Tw = th.Tw_mean + th.P_r @ s.a[i]
            if not np.all(np.isfinite(Tw)):
                raise SimulationError(f"non-finite wall temperature (batch member {i})")
            q, s.tau[i] = prep.flux_and_shear(Tw)
            s.g_th[i] = self._HB @ q + self._Hf

    # the reference numpy piston-theory loads (BatchedPiston maps) are the simulator's own
    _aero = Simulation._aero

    def _step(self, cmd: np.ndarray) -> None:
        s = self.state
        self._refresh_due(s)
        s.cmd = cmd.copy()
        s.act = self.actuator.step(s.act, cmd)
        delta, delta_dot = s.act[:, 0], s.act[:, 1]
        s.step = s.step + 1
        an = self.alpha_net(s)
        # thermal ROM (Δt_HT) and the Δt_AT refresh of heating, friction and stiffness
        if self.freeze_thermal:
            pass
        elif self.n_ht == 1:
            s.a = _rows(s.a, self._G_th) + s.g_th
        else:
            due = (s.step % self.n_ht) == 0
            if np.any(due):
                s.a[due] = _rows(s.a[due], self._G_th) + s.g_th[due]
        # aero at the new rigid kinematics and the previous elastic state (Fig. 3)
        ddot_n = (s.d_n - s.d_nm1) / self.dt
        zdot_n = (s.q_n[:, 0] - s.q_nm1[:, 0]) / self.dt
        fA, _, res = self._aero(s, delta, delta_dot, an, s.d_n, ddot_n, zdot_n)
        f1 = s.fH + fA
        g1 = res  # the aerodynamic resultants (F_z, M_y), no thermal part (self-equilibrated)
        # coupling
        if self.fuselage in ("rigid", "prescribed"):
            z1 = (np.zeros(self.n) if self.base_motion is None
                  else np.full(self.n, float(self.base_motion(float(self.time[0])))))
            d1, q1, F_w, F_wb = self._driven(s, delta, f1, g1)(z1)
            s.secant_updates[:] = 0
        else:
            d1, q1, F_w, F_wb = self._secant(s, delta, f1, g1)
        s.M_qs = self._rbar[:, 1]
        s.d_nm1, s.d_n = s.d_n, d1
        s.q_nm1, s.q_n = s.q_n, q1
        s.f_nm1, s.f_n = s.f_n, f1
        s.r_nm1, s.r_n = s.r_n, g1
        s.F_w = F_w
        s.F_wb = F_wb
        s.aero_res = res

    def _driven(self, s: SimState, delta1: np.ndarray, f1: np.ndarray, g1: np.ndarray):
        """The driven control surface of this step as a black box ``trial(z1) -> (d1, q1,
        F_w, F_wb)`` for trial fuselage positions z1 (N,); ``g1`` the aerodynamic
        resultants of the step's loads.

        Everything that does not depend on the trial interface motion (the loads, the past
        levels, the deflection δ⁽ⁿ⁺¹⁾) is evaluated once here; a trial then costs a few
        vector operations. The secant of Table 2 only *evaluates* ``trial`` — it never
        uses that the control surface happens to be linear in z.
        """
        o = self.ops
        dt2 = self.dt**2
        n = self.n
        q0 = np.column_stack([np.zeros(n), delta1])
        if self.cs_model == "static":
            d1 = np.einsum("nij,nj->ni", self._kinv, f1)
            self._rbar = g1

            def trial(z1):
                q1 = q0.copy()
                q1[:, 0] = z1
                return d1, q1, g1.copy(), g1.copy()

            return trial
        # dynamic model, Eqs. (21)-(24), evaluated at z1 = 0 plus the response per unit z1
        qdd0 = (q0 - 2 * s.q_n + s.q_nm1) / dt2
        H2 = (f1 + s.f_n + s.f_nm1) / 3.0 + _rows(qdd0, o.C_q)
        rhs = (H2 + np.einsum("nij,nj->ni", self._H3, s.d_n)
               + np.einsum("nij,nj->ni", self._H4, s.d_nm1))
        d10 = np.einsum("nij,nj->ni", self._H1inv, rhs)
        dz = np.einsum("nij,j->ni", self._H1inv, o.C_q[:, 0]) / dt2  # ∂d1/∂z1
        ddd0 = (d10 - 2 * s.d_n + s.d_nm1) / dt2
        rbar = (g1 + s.r_n + s.r_nm1) / 3.0
        self._rbar = rbar
        # force summation: resultants minus the inertia of the whole surface (F^W) or of
        # its unrestrained part (F^{W/B})
        F0 = rbar - (_rows(qdd0, o.A_qq) + _rows(ddd0, o.A_qd))
        W0 = rbar - (_rows(qdd0, o.A_wq) + _rows(ddd0, o.A_wd))
        Fz = -(o.A_qq[None, :, 0] + _rows(dz, o.A_qd)) / dt2
        Wz = -(o.A_wq[None, :, 0] + _rows(dz, o.A_wd)) / dt2

        def trial(z1):
            q1 = q0.copy()
            q1[:, 0] = z1
            return (d10 + dz * z1[:, None], q1, F0 + Fz * z1[:, None],
                    W0 + Wz * z1[:, None])

        return trial

    def _secant(self, s: SimState, delta1: np.ndarray, f1: np.ndarray, g1: np.ndarray):
        """Table 2, vectorised: scalar secant on z⁽ⁿ⁺¹⁾ for every batch member."""
        cfg = self.bundle.cfg
        Mf, Kf = s.fus_mass, s.fus_stiffness
        dt2 = self.dt**2
        I1, I3, I4 = Mf / dt2 + Kf / 3, 2 * Mf / dt2 - Kf / 3, -Mf / dt2 - Kf / 3
        F_ext = -Mf * cfg.fuselage.gravity  # weight, constant (its 3-level average)
        z_n, z_nm1 = s.q_n[:, 0], s.q_nm1[:, 0]
        scale = np.maximum(Mf * max(cfg.fuselage.gravity, 1.0), 1.0)

        trial = self._driven(s, delta1, f1, g1)

        def R(z):
            d1, q1, F_w, F_wb = trial(z)
            return I1 * z - (F_ext + F_w[:, 0]) - I3 * z_n - I4 * z_nm1, (d1, q1, F_w, F_wb)

        x0 = 2 * z_n - z_nm1
        x1 = x0 + 1e-6 * (1.0 + np.abs(x0))
        R0, _ = R(x0)
        R1, out = R(x1)
        updates = np.zeros(self.n, dtype=np.int64)
        active = np.abs(R1) / scale > self.tol
        it = 0
        while np.any(active):
            if it >= self.max_iter:
                raise SimulationError(
                    f"secant coupling did not converge in {self.max_iter} updates "
                    f"(max |R|/scale = {float(np.max(np.abs(R1) / scale)):.3e}, "
                    f"tol {self.tol:.1e})")
            denom = np.where(R1 != R0, R1 - R0, 1.0)
            x2 = np.where(active, x1 - R1 * (x1 - x0) / denom, x1)
            R2, out2 = R(x2)
            x0, R0 = np.where(active, x1, x0), np.where(active, R1, R0)
            x1, R1 = x2, np.where(active, R2, R1)
            out = tuple(np.where(active.reshape((-1,) + (1,) * (a.ndim - 1)), a2, a)
                        for a, a2 in zip(out, out2))
            updates += active
            active = active & (np.abs(R2) / scale > self.tol)
            it += 1
        s.secant_updates = updates
        return out


def _rows(X: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Row-wise X Aᵀ for a batch X (N, k) and A (p, k) with einsum's own loops: every row's
    result is independent of N (BLAS picks different kernels for different batch sizes,
    which would make a vector env differ from single envs in the last bits)."""
    return np.einsum("nk,pk->np", X, A)
