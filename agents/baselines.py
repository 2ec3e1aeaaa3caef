r"""Classical baseline controllers with the interface of an SB3 policy.

Every controller has

* ``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)``
  (the signature of :meth:`stable_baselines3.common.base_class.BaseAlgorithm.predict`;
  ``obs`` is one raw, unnormalised env observation, shape ``(obs_dim,)`` or
  ``(1, obs_dim)``; the action has the matching shape);
* ``reset(env=None)``: clears the controller's memory at the start of an episode. With
  the (unwrapped) env passed — right after ``env.reset`` — the model-based controllers
  re-design themselves on the linear model identified at the episode's flight condition
  and thermal state (:func:`identify_linear_model`). The evaluation harness always passes
  the env.

Controllers are per-episode, single-env objects (they keep the command history).

Baselines
---------
``open_loop``  the paper's command: the action follows the reference schedule
               (Eq. 38: δ_target steps to 3.9° at 0.01 s), i.e. ``a_k = δ_ref(t_k)/δ_max``.
``zv``/``zvd`` the reference passed through a zero-vibration (ZV) / zero-vibration-and-
               derivative (ZVD) input shaper designed on the dominant M_y mode(s).
``notch``      the reference through a second-order notch at the dominant M_y mode,
               bilinear-transformed (with pre-warping) at the control rate.
``lqr``        discrete LQR on the linearised ROM whose stage cost is the env reward's
               quadratic form (moment oscillation, tracking, command rate).

Input shaping (Singer & Seering 1990)
-------------------------------------
N. C. Singer and W. P. Seering, "Preshaping command inputs to reduce system vibration",
*J. Dyn. Sys., Meas., Control* 112(1):76-82, 1990. For a mode of natural frequency ω and
damping ζ, with :math:`K = e^{-\zeta\pi/\sqrt{1-\zeta^2}}` and damped period
:math:`T_d = 2\pi/(\omega\sqrt{1-\zeta^2})`:

.. math::
    \text{ZV:}\; A = \tfrac{[1,\,K]}{1+K},\; t = [0,\, T_d/2];\qquad
    \text{ZVD:}\; A = \tfrac{[1,\,2K,\,K^2]}{(1+K)^2},\; t = [0,\, T_d/2,\, T_d].

The residual vibration of an impulse sequence (their Eq. 3, normalised by one impulse)

.. math::
    V = e^{-\zeta\omega t_N}\sqrt{\Big(\sum_i A_i e^{\zeta\omega t_i}\cos\omega_d t_i\Big)^2
        + \Big(\sum_i A_i e^{\zeta\omega t_i}\sin\omega_d t_i\Big)^2}

is :func:`residual_vibration`. Multi-mode shapers are convolutions of single-mode ones.

*Sampled implementation.* The env holds each action for one control period T_s (10 ms),
so impulses can only sit at multiples of T_s, while T_d/2 of the ~35-45 Hz torsion mode is
11-14 ms. We therefore impose the same conditions in the z-domain: a mode with discrete
pole :math:`\lambda = e^{s T_s}` of the identified control-period model is cancelled by an
FIR shaper :math:`S(z) = \sum_k A_k z^{-k}` with :math:`S(\lambda) = 0` (ZV) and
additionally :math:`S'(\lambda) = 0` (ZVD), :math:`\sum A_k = 1` (unit DC gain) and
:math:`A_k \ge 0` (Singer & Seering's positivity), of minimum length and, among those, of
minimum mean delay (a linear programme). For impulse times that happen to be multiples
of T_s this is exactly the continuous ZV/ZVD; it is the zero-placement view of digital
shapers (Murphy & Watanabe, "Digital shaping filters for reducing machine vibration",
*IEEE Trans. Robot. Autom.* 8(2):285-289, 1992; Tuttle & Seering, "A zero-placement
technique for designing shaped inputs to suppress multiple-mode vibration", ACC 1994).
Because the identified pole is used directly, aliasing of modes above the control
Nyquist frequency (50 Hz) does not matter.

Notch (bilinear transform with pre-warping)
-------------------------------------------
:math:`H(s) = \frac{s^2+\omega_0^2}{s^2+(\omega_0/Q)s+\omega_0^2}` mapped by Tustin's rule
:math:`s = \frac{2}{T}\frac{z-1}{z+1}` with pre-warping so that the notch lands exactly on
ω_0 (Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, 3rd ed., §6.3.2;
the closed form is the "notch" biquad of R. Bristow-Johnson's Audio EQ Cookbook):
:math:`b = [1, -2\cos w_0, 1]`, :math:`a = [1+\alpha, -2\cos w_0, 1-\alpha]`,
:math:`w_0 = \omega_0 T`, :math:`\alpha = \sin w_0/(2Q)`. When the dominant mode lies above
the control Nyquist frequency the notch is placed at its alias (the discrete pole angle).

LQR (discrete algebraic Riccati equation)
------------------------------------------
:func:`identify_linear_model` builds :math:`x_{k+1} = A x_k + B u_k` over one control
period by central finite differences of the :class:`~hsv_gym.dynamics.simulation.Simulation`
step map around the episode's start equilibrium (``get_state``/``set_state`` copies of
the state; all perturbations are stepped as one batch), with
:math:`x = [d, \dot d, \delta, \dot\delta\,(, z, \dot z)]` — the modal coordinates of the
ROM and the actuator (and fuselage) states, all available from the observation
(unscaled via ``observation_structure``). The sub-step outputs
:math:`y_j = [M_y - M_y^{qs},\ \delta]_j = C_j x_k + D_j u_k`, j = 1..k, are identified
too, so the LQR stage cost equals the linearised env reward

.. math::
    \ell = \frac{w_m}{k}\sum_j \Big(\frac{M_{y,j}-M^{qs}_{y,j}}{M_{ref}}\Big)^2
         + \frac{w_t}{k}\sum_j\Big(\frac{\delta_j-\delta_{ref}}{\delta_{max}}\Big)^2
         + w_e (u_k-u_{k-1})^2 ,

written on the deviation from the steady state of the current reference
(:math:`u_{ss} = \delta_{ref}/\delta_{max}`, :math:`x_{ss} = (I-A)^{-1}B u_{ss}`) and the
state augmented with :math:`u_{k-1}` for the rate term; the gain comes from
``scipy.linalg.solve_discrete_are`` with the cross term :math:`S`:
:math:`K = (R + B^\top P B)^{-1}(B^\top P A + S^\top)` (e.g. Franklin, Powell & Workman
§9.3; Anderson & Moore, *Optimal Control: Linear Quadratic Methods*, §2.4).

Identification detail: the three-level scheme (Eqs. 18-24) also carries the loads of the
two previous levels; they are held at their equilibrium values for the first of the k
sub-steps of a perturbed run (they are not part of x), after which the loads are
consistent. The open-loop step response of the identified model is checked against the
simulator in ``tests/test_baselines.py``.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

__all__ = ["Controller", "BaselineUnsupported", "ModeEstimate", "pole_kind", "POLE_KINDS",
           "FLEXIBLE_KINDS", "MIN_POLE_ANGLE", "check_baseline", "zv_impulses", "zvd_impulses",
           "convolve_impulses",
           "residual_vibration", "discrete_shaper", "notch_biquad", "LinearModel",
           "identify_linear_model", "OpenLoopStep", "InputShaperController",
           "NotchCommand", "LQRController", "BASELINES", "make_baseline"]


class Controller(Protocol):
    """What the evaluation harness needs from a controller (SB3 policies and baselines)."""

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]: ...


# ---------------------------------------------------------------------------- shapers
def _zv_k(zeta: float) -> float:
    if not 0.0 <= zeta < 1.0:
        raise ValueError(f"zeta = {zeta} must be in [0, 1) for an oscillatory mode")
    return math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta * zeta))


def _damped_period(freq_hz: float, zeta: float) -> float:
    if not freq_hz > 0:
        raise ValueError(f"freq_hz = {freq_hz} must be > 0")
    return 1.0 / (freq_hz * math.sqrt(1.0 - zeta * zeta))


def zv_impulses(freq_hz: float, zeta: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Singer & Seering ZV shaper: amplitudes [1, K]/(1+K) at [0, T_d/2]."""
    K = _zv_k(zeta)
    Td = _damped_period(freq_hz, zeta)
    return np.array([1.0, K]) / (1.0 + K), np.array([0.0, Td / 2])


def zvd_impulses(freq_hz: float, zeta: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Singer & Seering ZVD shaper: [1, 2K, K²]/(1+K)² at [0, T_d/2, T_d]."""
    K = _zv_k(zeta)
    Td = _damped_period(freq_hz, zeta)
    return (np.array([1.0, 2 * K, K * K]) / (1.0 + K) ** 2, np.array([0.0, Td / 2, Td]))


def convolve_impulses(s1: tuple[np.ndarray, np.ndarray], s2: tuple[np.ndarray, np.ndarray]
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Convolution of two impulse sequences (multi-mode shaper); equal times merged."""
    a = np.multiply.outer(s1[0], s2[0]).ravel()
    t = np.add.outer(s1[1], s2[1]).ravel()
    order = np.argsort(t, kind="stable")
    a, t = a[order], t[order]
    keep_t, keep_a = [t[0]], [a[0]]
    for ti, ai in zip(t[1:], a[1:]):
        if abs(ti - keep_t[-1]) < 1e-12:
            keep_a[-1] += ai
        else:
            keep_t.append(ti)
            keep_a.append(ai)
    return np.array(keep_a), np.array(keep_t)


def residual_vibration(amplitudes: Sequence[float], times: Sequence[float], freq_hz: float,
                       zeta: float = 0.0) -> float:
    """Residual vibration V of an impulse sequence relative to a single unit impulse
    (Singer & Seering 1990, Eq. 3); 0 = no vibration after the last impulse."""
    A = np.asarray(amplitudes, dtype=float)
    t = np.asarray(times, dtype=float)
    w = 2 * math.pi * freq_hz
    wd = w * math.sqrt(1 - zeta * zeta)
    e = np.exp(zeta * w * t)
    c, s = np.sum(A * e * np.cos(wd * t)), np.sum(A * e * np.sin(wd * t))
    return float(math.exp(-zeta * w * t[-1]) * math.hypot(c, s))


def discrete_shaper(poles: Sequence[complex], order: int = 1, max_taps: int = 64
                    ) -> np.ndarray:
    """Sampled ZV (order 1) / ZVD (order 2) shaper taps for discrete poles (convolved
    over the poles). See the module doc: S(λ) = 0 (and S'(λ) = 0), ΣA = 1, A ≥ 0, minimum
    length, then minimum mean delay (``scipy.optimize.linprog``)."""
    from scipy.optimize import linprog

    taps = np.array([1.0])
    for lam in poles:
        lam = complex(lam)
        if abs(math.atan2(lam.imag, lam.real)) < MIN_POLE_ANGLE:
            raise ValueError(f"pole {lam} is not oscillatory (|arg λ| < {MIN_POLE_ANGLE:g} "
                             "rad); nothing to shape")
        best = None
        for n in range(2, max_taps + 1):
            k = np.arange(n)
            zk = lam ** (-k.astype(float))
            rows = []
            for p in range(order):
                v = zk * k.astype(float) ** p
                rows += [v.real, v.imag]
            scale = np.maximum(np.max(np.abs(rows), axis=1, keepdims=True), 1e-300)
            A_eq = np.vstack([np.array(rows) / scale, np.ones(n)])
            b_eq = np.zeros(A_eq.shape[0])
            b_eq[-1] = 1.0
            res = linprog(c=k.astype(float), A_eq=A_eq, b_eq=b_eq, bounds=[(0, None)] * n,
                          method="highs")
            if res.status == 0:
                best = np.clip(res.x, 0.0, None)
                best /= best.sum()
                break
        if best is None:
            raise ValueError(f"no non-negative shaper with <= {max_taps} taps for pole {lam}")
        taps = np.convolve(taps, best)
    return taps


def notch_biquad(f0_hz: float, fs_hz: float, q: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Second-order notch at f0 bilinear-transformed (pre-warped) at sample rate fs:
    ``(b, a)`` with a[0] = 1 and unit DC gain. f0 must be below fs/2 (pass the alias)."""
    if not 0 < f0_hz < fs_hz / 2:
        raise ValueError(f"f0 = {f0_hz} Hz must lie in (0, fs/2 = {fs_hz / 2} Hz)")
    if not q > 0:
        raise ValueError(f"q = {q} must be > 0")
    w0 = 2 * math.pi * f0_hz / fs_hz
    alpha = math.sin(w0) / (2 * q)
    b = np.array([1.0, -2 * math.cos(w0), 1.0])
    a = np.array([1.0 + alpha, -2 * math.cos(w0), 1.0 - alpha])
    return b / a[0], a / a[0]


# ---------------------------------------------------------------------------- model
#: kinds of a pole of the identified model (by the state block its eigenvector lives in)
POLE_KINDS = ("structural", "fuselage", "actuator")
#: kinds an input shaper / notch may be designed on: the flexible (oscillatory) dynamics
FLEXIBLE_KINDS = ("structural", "fuselage")
#: |arg λ| below which a pole counts as real [rad]: a real (e.g. the critically damped
#: actuator's double) pole of the finite-difference model splits into a complex pair of
#: O(√ε) ≈ 1e-8 rad; 1e-4 rad is an oscillation period of > 600 control periods (6 s)
MIN_POLE_ANGLE = 1e-4


@dataclass
class ModeEstimate:
    """One oscillatory mode of the identified control-period model."""

    pole: complex  # discrete pole λ (Im > 0)
    freq_hz: float  # un-aliased damped frequency (matched to the ROM's modal frequencies)
    zeta: float
    alias_hz: float  # apparent frequency at the control rate (angle(λ)/(2π T_s))
    weight: float  # share of the M_y − M_qs step-response oscillation amplitude
    kind: str = "structural"  # "structural" (surface modes) or "fuselage" (spring mode)

    def as_dict(self) -> dict[str, Any]:
        return {"freq_hz": self.freq_hz, "zeta": self.zeta, "alias_hz": self.alias_hz,
                "weight": self.weight, "pole_re": self.pole.real, "pole_im": self.pole.imag,
                "kind": self.kind}


class BaselineUnsupported(ValueError):
    """A baseline cannot be designed for an env (raised before any episode is played,
    or at an episode's design step); the message names the baseline and the reason."""


@dataclass
class LinearModel:
    """Control-period linear model around the start equilibrium (see the module doc).

    x (deviation from ``x0``) = [d (m), ḋ (m), δ, δ̇ (, z, ż)]; u = normalised action.
    ``Cm``, ``Dm`` (k, nx)/(k,): M_y − M_qs at the k sub-steps [N·m]; ``Cd``, ``Dd``: δ.
    """

    A: np.ndarray
    B: np.ndarray
    Cm: np.ndarray
    Dm: np.ndarray
    Cd: np.ndarray
    Dd: np.ndarray
    x0: np.ndarray
    dt: float  # control period [s]
    n_modes: int
    has_fuselage: bool
    modes: list[ModeEstimate]
    rom_freqs_hz: np.ndarray  # undamped modal frequencies of k*(T) at the start state
    #: physical scale of each state coordinate (pole classification); None → all 1
    scales: np.ndarray | None = None
    #: uncoupled fuselage spring frequency √(K_f/M_f)/2π [Hz] (None: rigid mount)
    fuselage_freq_hz: float | None = None

    def steady_state(self, u: float) -> np.ndarray:
        """x_ss for a constant action u (deviation from x0)."""
        n = self.A.shape[0]
        return np.linalg.solve(np.eye(n) - self.A, self.B * u)

    def simulate(self, u: np.ndarray, x: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Sub-step M_y − M_qs and δ for an action sequence u (K,) → arrays (K·k,)."""
        x = np.zeros(self.A.shape[0]) if x is None else x.copy()
        m_out, d_out = [], []
        for uk in u:
            m_out.append(self.Cm @ x + self.Dm * uk)
            d_out.append(self.Cd @ x + self.Dd * uk)
            x = self.A @ x + self.B * uk
        return np.concatenate(m_out), np.concatenate(d_out)

    def dominant_modes(self, n: int = 1, min_weight: float = 0.0) -> list[ModeEstimate]:
        """The ``n`` flexible modes of largest weight (those of weight >= ``min_weight``;
        at least the largest one). Raises :class:`BaselineUnsupported` when the model has
        no oscillatory structural or fuselage mode (nothing to shape)."""
        ms = sorted((m for m in self.modes if m.kind in FLEXIBLE_KINDS),
                    key=lambda m: -m.weight)
        if not ms:
            raise BaselineUnsupported(
                "the identified model has no oscillatory structural or fuselage mode "
                f"(poles with |arg λ| >= {MIN_POLE_ANGLE:g} rad whose eigenvector lives in "
                "the modal or fuselage states): nothing to shape")
        return [m for m in ms[:n] if m.weight >= min_weight] or ms[:1]


def _state_vector(st, i: int, m: int, dt: float, fus: bool) -> np.ndarray:
    parts = [st.d_n[i], (st.d_n[i] - st.d_nm1[i]) / dt, st.act[i]]
    if fus:
        parts.append([st.q_n[i, 0], (st.q_n[i, 0] - st.q_nm1[i, 0]) / dt])
    return np.concatenate([np.atleast_1d(np.asarray(p, dtype=float)) for p in parts])


def identify_linear_model(env, *, rel_eps: float = 1e-4) -> LinearModel:
    """Finite-difference linear model of one control period at the env's current state.

    ``env``: a (wrapped or unwrapped) hsv_gym pitch env right after ``reset``. The env
    itself is not stepped: a separate batched :class:`Simulation` over the same ROM is
    set to copies of the state (``get_state``) with one ± perturbation per member.
    """
    u_env = env.unwrapped
    sim = u_env.simulation
    settings = u_env.settings
    st0 = sim.get_state()
    dt = settings.dt
    k = settings.control_period
    m = sim.m
    fus = settings.fuselage == "spring"
    nx = 2 * m + 2 + (2 if fus else 0)
    x0 = _state_vector(st0, 0, m, dt, fus)
    # perturbation sizes: relative to the physical scales of each coordinate
    from hsv_gym.envs.pitch_base import D_REF, DDOT_REF, Z_REF, ZDOT_REF

    dmax, omega = settings.delta_max, settings.cfg.actuator.omega
    scales = np.concatenate([np.full(m, D_REF), np.full(m, DDOT_REF),
                             [dmax, omega * dmax], [Z_REF, ZDOT_REF] if fus else []])
    eps = rel_eps * scales
    eps_u = rel_eps
    M = 2 * (nx + 1)
    tiled = st0.select(np.zeros(M, dtype=np.int64))
    tiled.pulse[:] = 0.0  # no disturbance during identification
    cmd_gain = omega * dmax  # Eq. (36) input per unit action
    u = np.zeros(M)
    for j in range(nx + 1):
        for sgn, row in ((1.0, 2 * j), (-1.0, 2 * j + 1)):
            if j == nx:
                u[row] = sgn * eps_u
                continue
            e = sgn * eps[j]
            if j < m:  # d: shift both levels
                tiled.d_n[row, j] += e
                tiled.d_nm1[row, j] += e
            elif j < 2 * m:  # ḋ
                tiled.d_nm1[row, j - m] -= dt * e
            elif j == 2 * m:  # δ (actuator and rigid-body level)
                tiled.act[row, 0] += e
                tiled.q_n[row, 1] += e
                tiled.q_nm1[row, 1] += e
            elif j == 2 * m + 1:  # δ̇
                tiled.act[row, 1] += e
                tiled.q_nm1[row, 1] -= dt * e
            elif j == 2 * m + 2:  # z
                tiled.q_n[row, 0] += e
                tiled.q_nm1[row, 0] += e
            else:  # ż
                tiled.q_nm1[row, 0] -= dt * e
    big = sim.with_batch(M)
    big.set_state(tiled)
    mom = np.zeros((k, M))
    dl = np.zeros((k, M))
    for j in range(k):
        big.step(cmd_gain * u)
        s = big.state
        mom[j] = s.moment_y - s.moment_qs
        dl[j] = s.delta
    X1 = np.array([_state_vector(big.state, i, m, dt, fus) for i in range(M)])
    den = np.concatenate([2 * eps, [2 * eps_u]])
    J = (X1[0::2] - X1[1::2]) / den[:, None]  # (nx+1, nx)
    Jm = (mom[:, 0::2] - mom[:, 1::2]) / den[None, :]  # (k, nx+1)
    Jd = (dl[:, 0::2] - dl[:, 1::2]) / den[None, :]
    A, B = J[:nx].T, J[nx]
    Cm, Dm, Cd, Dd = Jm[:, :nx], Jm[:, nx], Jd[:, :nx], Jd[:, nx]
    rom_w2 = np.linalg.eigvalsh(0.5 * (st0.k[0] + st0.k[0].T))
    rom_f = np.sqrt(np.maximum(rom_w2, 0.0)) / (2 * math.pi)
    f_fus = (math.sqrt(float(st0.fus_stiffness[0]) / float(st0.fus_mass[0])) / (2 * math.pi)
             if fus else None)
    model = LinearModel(A, B, Cm, Dm, Cd, Dd, x0, k * dt, m, fus, [], rom_f,
                        scales=scales, fuselage_freq_hz=f_fus)
    model.modes = _modes(model)
    return model


def pole_kind(model: LinearModel, v: np.ndarray) -> str:
    """Which state block an eigenvector ``v`` of ``model.A`` lives in: ``"structural"``
    (modal d, ḋ), ``"fuselage"`` (z, ż) or ``"actuator"`` (δ, δ̇) — the block holding
    the largest share of |v|² with every coordinate divided by its physical scale."""
    m = model.n_modes
    sc = np.ones(v.shape[0]) if model.scales is None else np.asarray(model.scales, float)
    e = np.abs(np.asarray(v) / sc) ** 2
    shares = {"structural": float(e[:2 * m].sum()), "actuator": float(e[2 * m:2 * m + 2].sum()),
              "fuselage": float(e[2 * m + 2:].sum())}
    return max(shares, key=lambda k: shares[k])


def _modes(model: LinearModel) -> list[ModeEstimate]:
    """Oscillatory flexible modes of A, weighted by their share of the M_y − M_qs step
    response (modal residues |C v_i||w_iᴴ B|/|1 − λ_i| with C the mean sub-step moment
    map).

    A pole is kept if it is oscillatory (Im λ > 0 and |arg λ| >= :data:`MIN_POLE_ANGLE`),
    stable, and its eigenvector lives in the modal (``"structural"``) or fuselage
    (``"fuselage"``) states (:func:`pole_kind`). The actuator's poles are never kept: its
    critically damped double pole e^{-ω_δ T_s} is real, but the finite-difference model
    splits it into a pair with Im λ ~ 1e-8 whose near-parallel eigenvectors give it a huge
    residue, so it would otherwise dominate the weights (and no shaper can cancel it).
    """
    lam, V = np.linalg.eig(model.A)
    W = np.linalg.inv(V)
    C = model.Cm.mean(axis=0)
    Ts = model.dt
    fs = 1.0 / Ts
    out = []
    for i, li in enumerate(lam):
        if li.imag <= 0 or abs(float(np.angle(li))) < MIN_POLE_ANGLE \
                or abs(li) >= 1.0 + 1e-9 or abs(li) < 1e-12:
            continue
        kind = pole_kind(model, V[:, i])
        if kind not in FLEXIBLE_KINDS:
            continue
        resid = abs(C @ V[:, i]) * abs(W[i] @ model.B) / abs(1 - li)
        f_alias = float(np.angle(li)) / (2 * math.pi * Ts)
        sigma = -math.log(abs(li)) / Ts
        # un-alias: f = n fs ± f_alias closest to a ROM modal frequency (structural) or to
        # the fuselage spring frequency (relative distance; folds up to 2 fs: the
        # M_y-dominant modes are the low ones)
        ref = (model.rom_freqs_hz if kind == "structural" or model.fuselage_freq_hz is None
               else np.array([model.fuselage_freq_hz]))
        cands = [n * fs + sg * f_alias for n in range(0, 3) for sg in (1, -1)
                 if n * fs + sg * f_alias > 0]
        f_true = min(cands, key=lambda f: np.min(np.abs(ref - f)) / f)
        wd = 2 * math.pi * f_true
        zeta = sigma / math.hypot(sigma, wd)
        out.append(ModeEstimate(complex(li), float(f_true), float(zeta), f_alias,
                                float(2 * resid), kind))
    tot = sum(m.weight for m in out) or 1.0
    for m in out:
        m.weight /= tot
    return sorted(out, key=lambda m: -m.weight)


# ---------------------------------------------------------------------------- controllers
class _BaseController(abc.ABC):
    """Shared plumbing: observation slices, action shape, env binding."""

    name = "base"
    needs_model = False

    def __init__(self) -> None:
        self.env = None
        self.model: LinearModel | None = None
        self.structure: dict[str, slice] | None = None
        self._first = True

    def unsupported_reason(self, env) -> str | None:
        """Why this controller cannot run on ``env`` (``None``: it can). Checked up
        front by :func:`check_baseline` / the evaluation harness, before any episode."""
        return None

    def check_env(self, env) -> None:
        """Raise :class:`BaselineUnsupported` naming this controller and the reason if it
        cannot run on ``env`` (a wrapped or unwrapped hsv_gym pitch env)."""
        reason = self.unsupported_reason(env.unwrapped)
        if reason is not None:
            env_id = getattr(getattr(env.unwrapped, "spec", None), "id", None) \
                or type(env.unwrapped).__name__
            raise BaselineUnsupported(f"baseline {self.name!r} is not available on {env_id}: "
                                      f"{reason}")

    def reset(self, env=None) -> None:
        if env is not None:
            self.check_env(env)
            self.env = env.unwrapped
            self.structure = dict(self.env.observation_structure)
            if self.needs_model:
                self.model = identify_linear_model(self.env)
                try:
                    self._design()
                except ValueError as err:  # a design that has no solution at this state
                    st = self.env.simulation.state
                    raise BaselineUnsupported(
                        f"baseline {self.name!r}: design failed at M {float(st.mach[0]):g}, "
                        f"h {float(st.altitude[0]) / 1e3:g} km: {err}") from err
        self._first = True
        self._reset_memory()

    def _design(self) -> None:  # noqa: B027 - optional hook, default: nothing to design
        """Per-episode design step (identify modes, build filters); default none."""

    def _reset_memory(self) -> None:  # noqa: B027 - optional hook, default: no memory
        """Clear filter states at an episode start; default none."""

    def _ref(self, obs: np.ndarray) -> float:
        if self.structure is None:
            raise RuntimeError(f"{type(self).__name__}: call reset(env) after env.reset() so "
                               "the controller knows the observation layout")
        return float(obs[self.structure["reference"]][0])

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=float)
        batched = obs.ndim == 2
        if batched and obs.shape[0] != 1:
            raise ValueError("baseline controllers are single-env: observation must have "
                             f"shape (obs_dim,) or (1, obs_dim), got {obs.shape}")
        if episode_start is not None and bool(np.asarray(episode_start).ravel()[0]):
            self._first = True
            self._reset_memory()
        a = float(np.clip(self._act(obs.reshape(-1)), -1.0, 1.0))
        self._first = False
        act = np.array([[a]] if batched else [a], dtype=np.float32)
        return act, state

    @abc.abstractmethod
    def _act(self, obs: np.ndarray) -> float:
        """Action in [-1, 1] for one (unbatched) observation."""

    def describe(self) -> dict[str, Any]:
        return {"name": self.name}


class OpenLoopStep(_BaseController):
    """The paper's open-loop command: the target follows the reference schedule."""

    name = "open_loop"

    def _act(self, obs):
        return self._ref(obs)


class _FilteredReference(_BaseController):
    """Reference r_k → FIR/IIR filter → action (history starts at the initial δ)."""

    needs_model = True

    def unsupported_reason(self, env) -> str | None:
        s = env.settings
        if s.cs_model == "static" and s.fuselage == "rigid":
            return ("it shapes the command against the flexible modes, and cs_model='static' "
                    "on a rigid mount has none (no structural or fuselage dynamics)")
        return None

    def _reset_memory(self) -> None:
        self._hist: list[float] = []

    def _init_value(self, obs: np.ndarray) -> float:
        return float(obs[self.structure["actuator"]][0])


class InputShaperController(_FilteredReference):
    """ZV (``order=1``) or ZVD (``order=2``) sampled input shaper on the ``n_modes``
    dominant M_y modes of the identified model (see the module doc)."""

    def __init__(self, order: int = 1, n_modes: int = 1, min_weight: float = 0.1) -> None:
        super().__init__()
        if order not in (1, 2):
            raise ValueError(f"order = {order}; 1 (ZV) or 2 (ZVD)")
        self.order, self.n_modes, self.min_weight = order, int(n_modes), float(min_weight)
        self.name = ("zv" if order == 1 else "zvd") + (f"{n_modes}" if n_modes > 1 else "")
        self.taps = np.array([1.0])
        self.design_modes: list[ModeEstimate] = []

    def _design(self) -> None:
        self.design_modes = self.model.dominant_modes(self.n_modes, self.min_weight)
        self.taps = discrete_shaper([m.pole for m in self.design_modes], self.order)

    def _act(self, obs):
        if self._first:
            self._hist = [self._init_value(obs)] * (len(self.taps) - 1)
        self._hist.insert(0, self._ref(obs))
        del self._hist[len(self.taps):]
        return float(np.dot(self.taps, self._hist))

    def describe(self):
        return {"name": self.name, "taps": self.taps.tolist(),
                "modes": [m.as_dict() for m in self.design_modes]}


class NotchCommand(_FilteredReference):
    """Reference through the pre-warped bilinear notch at the dominant M_y mode."""

    name = "notch"

    def __init__(self, q: float = 1.0) -> None:
        super().__init__()
        self.q = float(q)
        self.b = np.array([1.0, 0.0, 0.0])
        self.a = np.array([1.0, 0.0, 0.0])
        self.mode: ModeEstimate | None = None

    def _design(self) -> None:
        self.mode = self.model.dominant_modes(1)[0]
        fs = 1.0 / self.model.dt
        f0 = min(max(self.mode.alias_hz, 1e-3 * fs), 0.499 * fs)
        self.b, self.a = notch_biquad(f0, fs, self.q)

    def _act(self, obs):
        r = self._ref(obs)
        if self._first:  # start at rest at the initial value (DC gain 1)
            v = self._init_value(obs)
            self._x = [v, v]
            self._y = [v, v]
        b, a = self.b, self.a
        y = b[0] * r + b[1] * self._x[0] + b[2] * self._x[1] - a[1] * self._y[0] \
            - a[2] * self._y[1]
        self._x = [r, self._x[0]]
        self._y = [y, self._y[0]]
        return float(y)

    def describe(self):
        return {"name": self.name, "q": self.q, "b": self.b.tolist(), "a": self.a.tolist(),
                "mode": None if self.mode is None else self.mode.as_dict()}


class LQRController(_BaseController):
    """Discrete LQR on the identified control-period model; stage cost = the env's
    reward weights by default (``moment_weight``, ``tracking_weight``, ``effort_weight``
    read from the env at ``reset(env)``), optionally scaled."""

    name = "lqr"
    needs_model = True

    def __init__(self, moment_scale: float = 1.0, tracking_scale: float = 1.0,
                 effort_scale: float = 1.0, control_reg: float = 1e-6) -> None:
        super().__init__()
        self.scales = (float(moment_scale), float(tracking_scale), float(effort_scale))
        self.control_reg = float(control_reg)
        self.K: np.ndarray | None = None

    def _design(self) -> None:
        from scipy.linalg import solve_discrete_are

        from hsv_gym.envs.pitch_base import D_REF, DDOT_REF, Z_REF, ZDOT_REF

        mdl, s = self.model, self.env.settings
        nx = mdl.A.shape[0]
        k = mdl.Cm.shape[0]
        wm = s.weights.moment * self.scales[0] / (k * s.moment_ref_nm ** 2)
        wt = s.weights.tracking * self.scales[1] / (k * s.delta_max ** 2)
        we = s.weights.effort * self.scales[2]
        # augmented state ξ = [e; u_prev - u_ss], input v = u - u_ss
        Aa = np.zeros((nx + 1, nx + 1))
        Aa[:nx, :nx] = mdl.A
        Ba = np.zeros((nx + 1, 1))
        Ba[:nx, 0] = mdl.B
        Ba[nx, 0] = 1.0
        Q = np.zeros((nx + 1, nx + 1))
        S = np.zeros((nx + 1, 1))
        R = np.array([[we + self.control_reg]])
        for Cj, Dj, w in ((mdl.Cm, mdl.Dm, wm), (mdl.Cd, mdl.Dd, wt)):
            Ca = np.hstack([Cj, np.zeros((k, 1))])
            Q += w * Ca.T @ Ca
            S[:, 0] += w * Ca.T @ Dj
            R[0, 0] += w * float(Dj @ Dj)
        Q[nx, nx] += we
        S[nx, 0] -= we
        Q = 0.5 * (Q + Q.T) + 1e-12 * np.eye(nx + 1) * max(np.trace(Q), 1e-30) / (nx + 1)
        P = solve_discrete_are(Aa, Ba, Q, R, s=S)
        self.K = np.linalg.solve(R + Ba.T @ P @ Ba, Ba.T @ P @ Aa + S.T)[0]
        self._ss_gain = mdl.steady_state(1.0)
        self._dmax = s.delta_max
        self._omega = s.cfg.actuator.omega
        self._scales = (D_REF, DDOT_REF, Z_REF, ZDOT_REF)

    def _state(self, obs: np.ndarray) -> np.ndarray:
        S, (dref, ddref, zref, zdref) = self.structure, self._scales
        act = obs[S["actuator"]]
        parts = [obs[S["modal_d"]] * dref, obs[S["modal_ddot"]] * ddref,
                 [act[0] * self._dmax, act[1] * self._omega * self._dmax]]
        if self.model.has_fuselage:
            fz = obs[S["fuselage"]]
            # observation holds z − z_eq(start) → add the start value back
            parts.append([fz[0] * zref + self.model.x0[-2], fz[1] * zdref])
        return np.concatenate([np.asarray(p, dtype=float) for p in parts]) - self.model.x0

    def _act(self, obs):
        u_ss = self._ref(obs)
        e = self._state(obs) - self._ss_gain * u_ss
        u_prev = float(obs[self.structure["last_action"]][0])
        xi = np.concatenate([e, [u_prev - u_ss]])
        return float(u_ss - self.K @ xi)

    def describe(self):
        return {"name": self.name, "scales": list(self.scales),
                "gain_norm": None if self.K is None else float(np.linalg.norm(self.K))}


#: name → factory of a fresh controller
BASELINES = {
    "open_loop": OpenLoopStep,
    "zv": lambda: InputShaperController(order=1),
    "zvd": lambda: InputShaperController(order=2),
    "zvd2": lambda: InputShaperController(order=2, n_modes=2),
    "notch": NotchCommand,
    "lqr": LQRController,
}


def check_baseline(name: str, env) -> None:
    """Raise :class:`BaselineUnsupported` (naming the baseline and why) if baseline
    ``name`` cannot run on ``env``; ``ValueError`` if the name is unknown."""
    make_baseline(name).check_env(env)


def make_baseline(name: str) -> _BaseController:
    """A fresh baseline controller by name (see :data:`BASELINES`)."""
    try:
        return BASELINES[name]()
    except KeyError:
        raise ValueError(f"baseline {name!r} is unknown; available: {sorted(BASELINES)}") \
            from None
