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

Recipe: a new controller
------------------------
Subclass :class:`BaselineController` (implement ``_act``; set ``needs_model = True`` and
implement ``_design`` for a per-episode design on the identified model, or mix in
:class:`_GridDesignMixin` for a design on the training grid) and add one
:class:`BaselineSpec` row (name, factory, design kind) to :data:`BASELINE_SPECS`;
:data:`BASELINES`, :data:`BASELINE_KINDS`, :func:`make_baseline`, ``hsv-gym evaluate
--baseline`` and the benchmark presets read that table.
``tests/test_baselines.py::test_every_baseline_spec_acts_and_resets_on_both_families``
fails when a row's controller does not reset, act and re-reset on both env families
(add the name to ``hsv_gym.cli.evaluate.DEFAULT_BASELINES`` too:
``tests/test_preview.py`` checks it lists the table in order).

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
``lqr_preview`` the LQR acting on the observation's one-step reference preview as well
               (δ_ref(t_{n+1}) is in the ``reference`` block): the certainty-equivalent
               optimum of the coming period (:func:`lqr_design`); it is ``lqr`` whenever
               the reference does not change over the coming period.
``*_fixed``, ``lqr_sched``, ``lqr_sched_preview``: designed once on the training grid
               (:class:`FixedShaper`, :class:`ScheduledLQR`).
``lqr_clairvoyant`` not a baseline but a headroom reference: the optimal plan of the
               episode's linear model knowing its whole reference schedule and
               disturbance pulse in advance (:func:`preview_plan`), flown with the LQR
               gain about the planned trajectory (:class:`ClairvoyantLQR`).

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

One-step preview and clairvoyant plan
-------------------------------------
The observation's ``reference`` block holds δ_ref(t_n) and δ_ref(t_{n+1}); the env's
tracking term of period n samples δ_ref at its sub-steps t_n + jΔt, j = 1..k, so its last
sub-step already tracks δ_ref(t_{n+1}). ``lqr`` acts on δ_ref(t_n) only and so answers a
reference change one period late. ``lqr_preview`` minimises that period's stage cost
(first k − 1 sub-steps on δ_ref(t_n), the last on δ_ref(t_{n+1})) plus the LQR cost-to-go
about the new steady state — the certainty-equivalent one-step preview law of preview
control (M. Tomizuka, "Optimal continuous finite preview problem", *IEEE Trans. Autom.
Control* 20(3):362-365, 1975; here with a one-period preview): a closed form, exact for
the linear model when nothing more is to come (a step announced by the first
observation, ``tests/test_preview.py``). :func:`preview_plan` minimises the same
linearised cost over the whole episode for a *known* sub-step reference and α_net pulse
(``identify_linear_model(disturbance=True)`` adds the pulse's response): a bounded linear
least-squares problem in the N actions (``scipy.optimize.lsq_linear``), since the states
are affine in them.

Identification detail: the three-level scheme (Eqs. 18-24) also carries the loads of the
two previous levels; they are held at their equilibrium values for the first of the k
sub-steps of a perturbed run (they are not part of x), after which the loads are
consistent. The open-loop step response of the identified model is checked against the
simulator in ``tests/test_baselines.py``.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from .scenarios import TRAINING_DISTRIBUTIONS, TrainingDistribution

if TYPE_CHECKING:
    from hsv_gym.envs.pitch_base import PitchEnv

__all__ = ["Controller", "BaselineUnsupported", "ModeEstimate", "pole_kind", "POLE_KINDS",
           "FLEXIBLE_KINDS", "MIN_POLE_ANGLE", "check_baseline", "zv_impulses", "zvd_impulses",
           "convolve_impulses",
           "residual_vibration", "discrete_shaper", "notch_biquad", "LinearModel",
           "identify_linear_model", "OpenLoopStep", "InputShaperController",
           "NotchCommand", "LQRController", "BaselineController", "BaselineSpec",
           "BASELINE_SPECS", "BASELINE_BY_NAME", "BASELINE_DESIGN_KINDS", "BASELINES",
           "make_baseline", "BASELINE_KINDS",
           "lqr_gain", "lqr_design", "stage_weights", "observed_state", "lqr_action",
           "GridDesign", "design_on_grid",
           "design_flights", "DESIGN_GRIDS", "FixedShaper", "ScheduledLQR", "ClairvoyantLQR",
           "PreviewPlan", "preview_plan", "episode_inputs"]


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
    #: response to the α_net disturbance (``identify_linear_model(disturbance=True)``;
    #: None otherwise): ``E`` (nx, k) — column j the state change per rad of pulse active
    #: at sub-step j + 1 only; ``Fm``/``Fd`` (k, k) — row i the sub-step-i output change
    #: (M_y − M_qs [N·m], δ [rad]) per rad of pulse at sub-step j + 1 (zero for j > i)
    E: np.ndarray | None = None
    Fm: np.ndarray | None = None
    Fd: np.ndarray | None = None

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


def identify_linear_model(env, *, rel_eps: float = 1e-4,
                          disturbance: bool = False) -> LinearModel:
    """Finite-difference linear model of one control period at the env's current state.

    ``env``: a (wrapped or unwrapped) hsv_gym pitch env right after ``reset``. The env
    itself is not stepped: a separate batched :class:`Simulation` over the same ROM is
    set to copies of the state (``get_state``) with one ± perturbation per member.
    With ``disturbance`` the response to the α_net pulse (Sec. VI.B; it enters α_net
    beside δ, Eq. 37) is identified too, one sub-step at a time (``E``, ``Fm``, ``Fd``;
    2k more members): member pairs whose pulse of ± ``rel_eps`` rad is active at exactly
    one sub-step (the kernel's pulse window [t_start, t_start + duration) at t = step·Δt).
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
    M0 = 2 * (nx + 1)
    M = M0 + (2 * k if disturbance else 0)
    tiled = st0.select(np.zeros(M, dtype=np.int64))
    tiled.pulse[:] = 0.0  # no disturbance during identification, but for the E members
    s0 = int(st0.step[0])
    for j in range(k if disturbance else 0):  # pulse at sub-step j + 1 only (t = step·Δt)
        for sgn, row in ((1.0, M0 + 2 * j), (-1.0, M0 + 2 * j + 1)):
            tiled.pulse[row] = ((s0 + j + 1) * dt, dt, sgn * rel_eps)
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
    J = (X1[0:M0:2] - X1[1:M0:2]) / den[:, None]  # (nx+1, nx)
    Jm = (mom[:, 0:M0:2] - mom[:, 1:M0:2]) / den[None, :]  # (k, nx+1)
    Jd = (dl[:, 0:M0:2] - dl[:, 1:M0:2]) / den[None, :]
    A, B = J[:nx].T, J[nx]
    Cm, Dm, Cd, Dd = Jm[:, :nx], Jm[:, nx], Jd[:, :nx], Jd[:, nx]
    rom_w2 = np.linalg.eigvalsh(0.5 * (st0.k[0] + st0.k[0].T))
    rom_f = np.sqrt(np.maximum(rom_w2, 0.0)) / (2 * math.pi)
    f_fus = (math.sqrt(float(st0.fus_stiffness[0]) / float(st0.fus_mass[0])) / (2 * math.pi)
             if fus else None)
    model = LinearModel(A, B, Cm, Dm, Cd, Dd, x0, k * dt, m, fus, [], rom_f,
                        scales=scales, fuselage_freq_hz=f_fus)
    if disturbance:
        dw = 2 * rel_eps
        model.E = (X1[M0::2] - X1[M0 + 1::2]).T / dw  # (nx, k)
        model.Fm = (mom[:, M0::2] - mom[:, M0 + 1::2]) / dw  # (k, k)
        model.Fd = (dl[:, M0::2] - dl[:, M0 + 1::2]) / dw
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


# ---------------------------------------------------------------------------- LQR design
def stage_weights(s, k: int, scales: Sequence[float] = (1.0, 1.0, 1.0)
                  ) -> tuple[float, float, float]:
    """(w_m, w_t, w_e) of the linearised stage cost per control period: the env reward's
    moment and tracking weights per sub-step of ``k`` (divided by k M_ref² and k δ_max²)
    and its effort weight, from the env settings ``s``, times ``scales``."""
    return (s.weights.moment * scales[0] / (k * s.moment_ref_nm ** 2),
            s.weights.tracking * scales[1] / (k * s.delta_max ** 2),
            s.weights.effort * scales[2])


def lqr_gain(mdl: LinearModel, s, scales: Sequence[float] = (1.0, 1.0, 1.0),
             control_reg: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """LQR gain ``K`` (nx + 1,) on the augmented state ξ = [x − x_ss(u_ss); u_prev − u_ss]
    and the steady-state map x_ss(1) (nx,) of ``mdl`` (module doc, "LQR"); stage-cost
    weights from the env settings ``s`` times ``scales`` (moment, tracking, effort)."""
    K, ss, _ = lqr_design(mdl, s, scales, control_reg)
    return K, ss


def lqr_design(mdl: LinearModel, s, scales: Sequence[float] = (1.0, 1.0, 1.0),
               control_reg: float = 1e-6) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`lqr_gain`'s ``K`` and x_ss(1), and the one-step preview gain ``g`` of
    :func:`lqr_action` (``preview``): with the reference seen to change from δ_ref(t_n)
    to δ_ref(t_{n+1}) over the coming period (the observation's ``reference`` block
    shows both), the minimiser of the stage cost of that period — whose first k − 1
    sub-steps still track δ_ref(t_n) and whose last one tracks δ_ref(t_{n+1}) — plus the
    LQR cost-to-go ξ'Pξ about the new steady state is

        u = u_{n+1} − K ξ(u_{n+1}) − g (δ_ref(t_{n+1}) − δ_ref(t_n)),
        g = w_t Σ_{j<k} D_{δ,j} / (R + B_aᵀ P B_a)   [1/rad],

    the certainty-equivalent optimum when the new level is expected to hold (it is
    the LQR whenever the reference does not change over the coming period)."""
    from scipy.linalg import solve_discrete_are

    nx = mdl.A.shape[0]
    k = mdl.Cm.shape[0]
    wm, wt, we = stage_weights(s, k, scales)
    # augmented state ξ = [e; u_prev - u_ss], input v = u - u_ss
    Aa = np.zeros((nx + 1, nx + 1))
    Aa[:nx, :nx] = mdl.A
    Ba = np.zeros((nx + 1, 1))
    Ba[:nx, 0] = mdl.B
    Ba[nx, 0] = 1.0
    Q = np.zeros((nx + 1, nx + 1))
    S = np.zeros((nx + 1, 1))
    R = np.array([[we + control_reg]])
    for Cj, Dj, w in ((mdl.Cm, mdl.Dm, wm), (mdl.Cd, mdl.Dd, wt)):
        Ca = np.hstack([Cj, np.zeros((k, 1))])
        Q += w * Ca.T @ Ca
        S[:, 0] += w * Ca.T @ Dj
        R[0, 0] += w * float(Dj @ Dj)
    Q[nx, nx] += we
    S[nx, 0] -= we
    Q = 0.5 * (Q + Q.T) + 1e-12 * np.eye(nx + 1) * max(np.trace(Q), 1e-30) / (nx + 1)
    P = solve_discrete_are(Aa, Ba, Q, R, s=S)
    H = R + Ba.T @ P @ Ba
    K = np.linalg.solve(H, Ba.T @ P @ Aa + S.T)[0]
    g = wt * float(np.sum(mdl.Dd[:-1])) / float(H[0, 0])
    return K, mdl.steady_state(1.0), g


def observed_state(obs: np.ndarray, structure, s, has_fuselage: bool) -> np.ndarray:
    """The LQR state x = [d, ḋ, δ, δ̇ (, z − z_eq(start), ż)] in physical units, unscaled
    from one raw observation (``structure`` = the env's ``observation_structure``)."""
    from hsv_gym.envs.pitch_base import D_REF, DDOT_REF, Z_REF, ZDOT_REF

    dmax, omega = s.delta_max, s.cfg.actuator.omega
    act = obs[structure["actuator"]]
    parts = [obs[structure["modal_d"]] * D_REF, obs[structure["modal_ddot"]] * DDOT_REF,
             [act[0] * dmax, act[1] * omega * dmax]]
    if has_fuselage:
        fz = obs[structure["fuselage"]]
        parts.append([fz[0] * Z_REF, fz[1] * ZDOT_REF])
    return np.concatenate([np.asarray(p, dtype=float) for p in parts])


def lqr_action(obs: np.ndarray, x_dev: np.ndarray, structure, K: np.ndarray,
               ss_gain: np.ndarray, preview: float | None = None, delta_max: float = 1.0
               ) -> float:
    """u = u_ss − K ξ for the deviation ``x_dev`` from the start equilibrium, u_ss the
    normalised δ_ref(t_n). With ``preview`` (the gain g of :func:`lqr_design`) the
    observed δ_ref(t_{n+1}) is used: u = u_{n+1} − K ξ(u_{n+1}) − g Δδ_ref [rad]
    (``delta_max`` [rad] un-normalises the observed reference)."""
    ref = obs[structure["reference"]]
    u_ss = float(ref[0] if preview is None else ref[1])
    e = x_dev - ss_gain * u_ss
    u_prev = float(obs[structure["last_action"]][0])
    u = float(u_ss - K @ np.concatenate([e, [u_prev - u_ss]]))
    if preview is not None:
        u -= preview * float(ref[1] - ref[0]) * delta_max
    return u


# ---------------------------------------------------------------------------- controllers
class BaselineController(abc.ABC):
    """Base of the baseline controllers: the SB3 ``predict`` interface, observation
    slices, action shape, env binding (module doc, "A new controller"). Subclasses
    implement :meth:`_act` (one unbatched observation → action in [-1, 1]) and, as
    needed, the hooks :meth:`_design` (per-episode design on :attr:`model` when
    :attr:`needs_model`), :meth:`_reset_memory` and :meth:`unsupported_reason`."""

    name = "base"
    needs_model = False
    #: identify the α_net disturbance response too (``identify_linear_model``)
    needs_disturbance = False

    def __init__(self) -> None:
        #: the (unwrapped) env of the last ``reset(env)``
        self.env: PitchEnv | None = None
        self.model: LinearModel | None = None
        self.structure: dict[str, slice] | None = None
        self._first = True

    def _unbound(self, what: str) -> RuntimeError:
        return RuntimeError(f"{type(self).__name__}: call reset(env) after env.reset() so "
                            f"the controller knows {what}")

    def _env(self) -> PitchEnv:
        """The env bound by ``reset(env)``."""
        if self.env is None:
            raise self._unbound("the env")
        return self.env

    def _model(self) -> LinearModel:
        """The linear model identified at the last ``reset(env)`` (``needs_model``)."""
        if self.model is None:
            raise self._unbound("its linear model")
        return self.model

    def _structure(self) -> dict[str, slice]:
        """The observation layout of the env bound by ``reset(env)``."""
        if self.structure is None:
            raise self._unbound("the observation layout")
        return self.structure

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
            u = self.env = env.unwrapped
            self.structure = dict(u.observation_structure)
            if self.needs_model:
                self.model = identify_linear_model(u, disturbance=self.needs_disturbance)
                try:
                    self._design()
                except ValueError as err:  # a design that has no solution at this state
                    st = u.simulation.state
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
        return float(obs[self._structure()["reference"]][0])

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


class OpenLoopStep(BaselineController):
    """The paper's open-loop command: the target follows the reference schedule."""

    name = "open_loop"

    def _act(self, obs):
        return self._ref(obs)


class _FilteredReference(BaselineController):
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
        return float(obs[self._structure()["actuator"]][0])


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
        self.design_modes = self._model().dominant_modes(self.n_modes, self.min_weight)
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
        mdl = self._model()
        self.mode = mdl.dominant_modes(1)[0]
        fs = 1.0 / mdl.dt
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


class LQRController(BaselineController):
    """Discrete LQR on the identified control-period model; stage cost = the env's
    reward weights by default (``moment_weight``, ``tracking_weight``, ``effort_weight``
    read from the env at ``reset(env)``), optionally scaled. With ``preview``
    (``lqr_preview``) it also acts on the observation's δ_ref(t_{n+1}) (module doc,
    "One-step preview and clairvoyant plan")."""

    name = "lqr"
    needs_model = True

    def __init__(self, moment_scale: float = 1.0, tracking_scale: float = 1.0,
                 effort_scale: float = 1.0, control_reg: float = 1e-6,
                 preview: bool = False) -> None:
        super().__init__()
        self.scales = (float(moment_scale), float(tracking_scale), float(effort_scale))
        self.control_reg = float(control_reg)
        self.preview = bool(preview)
        if self.preview:
            self.name = "lqr_preview"
        self.K: np.ndarray | None = None
        self._g: float | None = None

    def _design(self) -> None:
        self.K, self._ss_gain, g = lqr_design(self._model(), self._env().settings,
                                              self.scales, self.control_reg)
        self._g = g if self.preview else None

    def _gain(self) -> np.ndarray:
        if self.K is None:
            raise self._unbound("its gain")
        return self.K

    def _state(self, obs: np.ndarray) -> np.ndarray:
        mdl = self._model()
        x = observed_state(obs, self._structure(), self._env().settings, mdl.has_fuselage)
        if mdl.has_fuselage:  # observation holds z − z_eq(start): add it back
            x[-2] += mdl.x0[-2]
        return x - mdl.x0

    def _act(self, obs):
        return lqr_action(obs, self._state(obs), self._structure(), self._gain(),
                          self._ss_gain, self._g, self._env().settings.delta_max)

    def describe(self):
        return {"name": self.name, "scales": list(self.scales), "preview": self.preview,
                "gain_norm": None if self.K is None else float(np.linalg.norm(self.K))}


# ---------------------------------------------------------------------------- clairvoyant plan
@dataclass(frozen=True)
class PreviewPlan:
    """The optimal input sequence of one episode on its linear model (:func:`preview_plan`).

    ``u`` (N,) normalised actions, ``x`` (N, nx) the predicted states (deviations from
    the model's ``x0``) at the control instants k = 0..N−1, ``predicted_return`` the env
    return the linear model predicts for ``u`` (−cost; termination not modelled)."""

    u: np.ndarray
    x: np.ndarray
    predicted_return: float


def episode_inputs(model: LinearModel, reference, pulse, n_steps: int, step0: int = 0,
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The sub-step reference δ_ref [rad] and α_net pulse [rad] of an episode, (N, k) each:
    sub-step j = 1..k of control period n is the kernel's time level step0 + n·k + j,
    at t = level·Δt (the time the compiled step evaluates both at)."""
    k = model.Cm.shape[0]
    dt = model.dt / k
    t = (step0 + np.arange(n_steps * k) + 1.0) * dt
    r = np.asarray(reference.value(t), dtype=float).reshape(n_steps, k)
    on = (t >= pulse.t_start - 1e-12) & (t < pulse.t_start + pulse.duration - 1e-12)
    w = np.where(on, float(pulse.amplitude), 0.0).reshape(n_steps, k)
    return r, w


def preview_plan(model: LinearModel, s, r: np.ndarray, w: np.ndarray, *,
                 x0: np.ndarray | None = None, u_prev: float = 0.0) -> PreviewPlan:
    """Clairvoyant finite-horizon LQ plan: the action sequence u ∈ [−1, 1]^N minimising
    the linearised episode cost (the env reward's quadratic form, as :func:`lqr_gain`,
    summed over the N control periods) for a *known* sub-step reference ``r`` and α_net
    pulse ``w`` ((N, k) each, :func:`episode_inputs`), from the state deviation ``x0``
    (default 0) and previous action ``u_prev``.

    The states are affine in u: x_{n+1} = A x_n + B u_n + E w_n, so the cost is a linear
    least-squares problem in u (N unknowns, N(2k + 1) residuals) solved with the bounds by
    ``scipy.optimize.lsq_linear``; without the bounds it is the unique minimiser (the
    effort term makes the problem strictly convex). ``model`` needs the disturbance
    response (``identify_linear_model(disturbance=True)``) unless ``w`` is all zero."""
    from scipy.optimize import lsq_linear

    N, k = r.shape
    nx = model.A.shape[0]
    if w.shape != (N, k) or model.Cm.shape[0] != k:
        raise ValueError(f"preview_plan: r {r.shape} and w {w.shape} must both be "
                         f"(n_steps, {model.Cm.shape[0]})")
    has_w = bool(np.any(w != 0.0))
    if has_w and model.E is None:
        raise ValueError("preview_plan: the episode has a disturbance pulse but the model "
                         "has no disturbance response (identify it with disturbance=True)")
    E = model.E if has_w else np.zeros((nx, k))
    Fm = model.Fm if has_w else np.zeros((k, k))
    Fd = model.Fd if has_w else np.zeros((k, k))
    wm, wt, we = (math.sqrt(w) for w in stage_weights(s, k))
    G = np.zeros((nx, N))  # x_n = G u + h
    h = np.zeros(nx) if x0 is None else np.asarray(x0, dtype=float).copy()
    rows = np.zeros((N, 2 * k + 1, N))
    const = np.zeros((N, 2 * k + 1))
    Gs = np.zeros((N, nx, N))
    hs = np.zeros((N, nx))
    for n in range(N):
        Gs[n], hs[n] = G, h
        rows[n, :k] = wm * (model.Cm @ G)
        rows[n, :k, n] += wm * model.Dm
        const[n, :k] = wm * (model.Cm @ h + Fm @ w[n])
        rows[n, k:2 * k] = wt * (model.Cd @ G)
        rows[n, k:2 * k, n] += wt * model.Dd
        const[n, k:2 * k] = wt * (model.Cd @ h + Fd @ w[n] - r[n])
        rows[n, 2 * k, n] = we
        if n > 0:
            rows[n, 2 * k, n - 1] = -we
        else:
            const[n, 2 * k] = -we * u_prev
        G = model.A @ G
        G[:, n] += model.B
        h = model.A @ h + E @ w[n]
    Amat = rows.reshape(N * (2 * k + 1), N)
    b = -const.reshape(-1)
    # ||A u − b|| = ||R u − Qᵀb|| + const: the triangle of the QR of [A | b] holds R and
    # Qᵀb (Q is never formed), and the bounded solver iterates on N × N, not N(2k + 1) × N
    Rab = np.asarray(np.linalg.qr(np.column_stack([Amat, b]), mode="r"))
    Rm, bq = Rab[:N, :N], Rab[:N, N]
    u = np.linalg.lstsq(Rm, bq, rcond=None)[0]  # (least squares: effort weight 0 allowed)
    if np.all(np.isfinite(u)) and np.max(np.abs(u)) > 1.0:
        u = lsq_linear(Rm, bq, bounds=(-1.0, 1.0), method="bvls").x
    if not np.all(np.isfinite(u)):
        raise FloatingPointError("preview_plan: the plan is not finite (non-finite linear "
                                 "model or episode inputs)")
    res = Amat @ u - b
    x = np.einsum("nij,j->ni", Gs, u) + hs
    return PreviewPlan(u, x, -float(res @ res))


class ClairvoyantLQR(LQRController):
    """*Clairvoyant* reference controller: it reads the episode's whole reference schedule
    and α_net disturbance pulse at ``reset(env)`` (``episode_reference``,
    ``episode_disturbance`` — never in the observation), plans the optimal action
    sequence on the episode's identified linear model (:func:`preview_plan`) and flies it
    with the oracle LQR's gain on the deviation from the planned trajectory:
    u_n = u*_n − K [x_n − x*_n; u_{n−1} − u*_{n−1}].

    It is not a baseline to beat but a measure of headroom: on the linearised episode
    no controller, causal or not, has a lower cost than the plan, so the distance from
    the oracle LQR (which knows the model but not the future) to this row is what
    knowledge of the future reference and disturbance is worth. On the simulator it is
    an achievable return, optimal for the linear model only: where the start
    linearisation is poor (the M8/30 km step rows of ``heldout_v1``) other controllers
    beat it."""

    name = "lqr_clairvoyant"
    needs_disturbance = True

    def __init__(self) -> None:
        super().__init__()
        self.plan: PreviewPlan | None = None
        self._n = 0

    def _design(self) -> None:
        super()._design()
        env, mdl = self._env(), self._model()
        N = env.settings.episode_steps
        step0 = int(env.simulation.state.step[0])
        r, w = episode_inputs(mdl, env.episode_reference, env.episode_disturbance, N, step0)
        # every episode starts with a_{-1} = 0 (PitchCore.reset_member): preview_plan's
        # default u_prev
        self.plan = preview_plan(mdl, env.settings, r, w)

    def _reset_memory(self) -> None:
        self._n = 0

    def _act(self, obs):
        p = self.plan
        assert p is not None, "reset(env) designs the plan"
        n = min(self._n, p.u.shape[0] - 1)
        self._n += 1
        x = self._state(obs)
        u_prev = float(obs[self._structure()["last_action"]][0])
        u_prev_plan = p.u[n - 1] if n > 0 else 0.0
        dev = np.concatenate([x - p.x[n], [u_prev - u_prev_plan]])
        return float(p.u[n] - self._gain() @ dev)

    def describe(self):
        d = super().describe()
        d["predicted_return"] = None if self.plan is None else self.plan.predicted_return
        return d


# ---------------------------------------------------------------------------- fixed designs
#: version of the grid design (part of its cache key)
GRID_DESIGN_VERSION = 3  # 2: thermal_obs; 3: preview_gain
#: design grids: ``"train"`` = every flight ``train_v1`` draws; ``"coarse"`` = its
#: Mach 5.5/6.5/7.5 × 28/35/42 km sub-lattice (all α), for CI-sized runs
DESIGN_GRIDS = ("train", "coarse")


@dataclass
class GridDesign:
    """Baseline designs at every flight of a training grid, computed once
    (:func:`design_on_grid`): per flight ``i``

    * ``flight_obs[i]``: the observation's ``flight`` block at that flight (what a
      scheduled controller compares its own first observation with),
    * ``thermal_obs[i]``: the observation's ``thermal`` block there (the design's thermal
      state, as the observation shows it; what a schedule over pre-heats compares),
    * ``K[i]``, ``ss_gain[i]``: the LQR gain and steady-state map (:func:`lqr_gain`) of
      the linear model identified at the flight's episode start (training pre-heat),
    * ``mode_*[i, j]``: the model's flexible modes (frequency, damping, weight, identity:
      the index of the nearest ROM modal frequency, −1 for the fuselage mode; NaN/−2
      padding).
    """

    flights: np.ndarray  # (n, 3) mach, altitude_km, alpha_deg
    flight_obs: np.ndarray  # (n, 3)
    thermal_obs: np.ndarray  # (n, 2)
    K: np.ndarray  # (n, nx + 1)
    ss_gain: np.ndarray  # (n, nx)
    mode_freq: np.ndarray  # (n, M)
    mode_zeta: np.ndarray
    mode_weight: np.ndarray
    mode_id: np.ndarray  # int
    dt: float
    has_fuselage: bool
    #: (n,) the one-step preview gain g of :func:`lqr_design` [1/rad]
    preview_gain: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(getattr(self, k)) for k in
                ("flights", "flight_obs", "thermal_obs", "K", "ss_gain", "mode_freq",
                 "mode_zeta", "mode_weight", "mode_id", "preview_gain")} | {
                    "dt": np.array(self.dt),
                                               "has_fuselage": np.array(self.has_fuselage)}

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> GridDesign:
        return cls(**{k: np.asarray(a[k]) for k in ("flights", "flight_obs", "thermal_obs", "K",
                                                      "ss_gain", "mode_freq", "mode_zeta",
                                                      "mode_weight")},
                   mode_id=np.asarray(a["mode_id"]).astype(np.int64), dt=float(a["dt"]),
                   has_fuselage=bool(a["has_fuselage"]),
                   preview_gain=np.asarray(a["preview_gain"], dtype=float))

    def nearest(self, flight_obs: np.ndarray) -> int:
        """Index of the grid flight nearest to an observed ``flight`` block, distances in
        grid steps per coordinate (coordinates the grid does not vary are ignored); a
        flight outside the grid takes the nearest edge point."""
        f = np.asarray(flight_obs, dtype=float).reshape(-1)
        d2 = np.zeros(self.flight_obs.shape[0])
        for j in range(self.flight_obs.shape[1]):
            vals = np.unique(np.round(self.flight_obs[:, j], 9))
            if vals.size < 2:
                continue
            step = float(np.min(np.diff(vals)))
            d2 += ((self.flight_obs[:, j] - f[j]) / step) ** 2
        return int(np.argmin(d2))

    def nominal_index(self) -> int:
        """The grid flight nearest the centre of the grid (the median of each observed
        flight coordinate): the nominal design point."""
        return self.nearest(np.median(self.flight_obs, axis=0))

    def dominant_poles(self, i: int, n_modes: int, min_weight: float = 0.1
                       ) -> list[tuple[complex, dict[str, Any]]]:
        """Discrete poles of the ``n_modes`` largest-weight flexible modes at grid flight
        ``i`` (those of weight >= ``min_weight``, at least the largest one: the rule of
        :meth:`LinearModel.dominant_modes`), rebuilt from their frequency and damping."""
        ok = np.flatnonzero(self.mode_id[i] >= -1)
        if ok.size == 0:
            raise BaselineUnsupported(f"no flexible mode at grid flight {self.flights[i]}")
        order = ok[np.argsort(-self.mode_weight[i, ok], kind="stable")]
        keep = [j for j in order[:max(int(n_modes), 1)]
                if self.mode_weight[i, j] >= min_weight] or [int(order[0])]
        out = []
        for j in keep:
            f, z = float(self.mode_freq[i, j]), float(self.mode_zeta[i, j])
            wn = 2 * math.pi * f / math.sqrt(max(1.0 - z * z, 1e-12))
            lam = complex(np.exp((-z * wn + 1j * 2 * math.pi * f) * self.dt))
            out.append((lam, {"freq_hz": f, "zeta": z, "weight": float(self.mode_weight[i, j]),
                              "mode_id": int(self.mode_id[i, j])}))
        return out


def _training_distribution(env, training: str = "train_v1", preheat_s: float | None = None
                           ) -> TrainingDistribution:
    """The training distribution of ``env``'s variant (its family's)."""
    return TrainingDistribution(env.unwrapped.variant.id, training, preheat_s=preheat_s)


def design_preheats(env, training: str = "train_v1", preheat_s: float | None = None
                    ) -> tuple[float | None, ...]:
    """The pre-heats [s] the fixed baselines are designed at for training distribution
    ``training``: ``train_v1``: ``(preheat_s,)`` (None: the config's); ``train_v2``: its
    pre-heat grid (scaled by ``preheat_s / 400`` when given, as the distribution is)."""
    dist = _training_distribution(env, training, preheat_s)
    return (preheat_s,) if dist.version == "train_v1" else dist.preheats()


def design_flights(env, grid: str = "train") -> list[dict[str, float]]:
    """The flights of design grid ``grid`` (:data:`DESIGN_GRIDS`) for ``env``'s family."""
    if grid not in DESIGN_GRIDS:
        raise ValueError(f"design grid {grid!r} is unknown; available: {list(DESIGN_GRIDS)}")
    flights = _training_distribution(env).flights()
    if grid == "coarse":
        flights = [f for f in flights if f["mach"] in (5.5, 6.5, 7.5)
                   and f["altitude_km"] in (28.0, 35.0, 42.0)]
    return flights


def _design_env(env, preheat_s: float | None):
    """A fresh env of ``env``'s class and kwargs with the design pre-heat."""
    u = env.unwrapped
    kw = u.init_kwargs()
    kw["preheat_s"] = preheat_s
    kw["render_mode"] = None
    return type(u)(**kw)


def _mode_identity(model: LinearModel, m: ModeEstimate) -> int:
    if m.kind == "fuselage" or model.rom_freqs_hz.size == 0:
        return -1
    return int(np.argmin(np.abs(model.rom_freqs_hz - m.freq_hz)))


def _build_grid_design(env, flights: Sequence[Mapping[str, float]], preheat_s: float | None,
                       progress: bool) -> GridDesign:
    from tqdm.auto import tqdm

    denv = _design_env(env, preheat_s)
    try:
        structure = denv.observation_structure
        s = denv.settings
        rows: list[dict[str, Any]] = []
        for f in tqdm(list(flights), desc="baseline designs on the training grid",
                      disable=not progress, leave=False):
            obs, _ = denv.reset(seed=0, options={"flight": dict(f), "reference": "zero",
                                                 "disturbance": None})
            mdl = identify_linear_model(denv)
            K, ss, g = lqr_design(mdl, s)
            rows.append({"g": g, "obs": np.asarray(obs[structure["flight"]], dtype=float),
                         "thermal": np.asarray(obs[structure["thermal"]], dtype=float),
                         "K": K, "ss": ss, "modes": [
                             (m.freq_hz, m.zeta, m.weight, _mode_identity(mdl, m))
                             for m in mdl.modes], "dt": mdl.dt, "fus": mdl.has_fuselage})
    finally:
        denv.close()
    M = max((len(r["modes"]) for r in rows), default=0)
    n = len(rows)
    freq, zeta, wgt = (np.full((n, M), np.nan) for _ in range(3))
    mid = np.full((n, M), -2, dtype=np.int64)
    for i, r in enumerate(rows):
        for j, (fq, z, w, k) in enumerate(r["modes"]):
            freq[i, j], zeta[i, j], wgt[i, j], mid[i, j] = fq, z, w, k
    return GridDesign(np.array([[f["mach"], f["altitude_km"], f["alpha_deg"]] for f in flights]),
                      np.array([r["obs"] for r in rows]), np.array([r["thermal"] for r in rows]),
                      np.array([r["K"] for r in rows]),
                      np.array([r["ss"] for r in rows]), freq, zeta, wgt, mid,
                      float(rows[0]["dt"]), bool(rows[0]["fus"]),
                      np.array([r["g"] for r in rows], dtype=float))


_GRID_DESIGNS: dict[str, GridDesign] = {}


def design_on_grid(env, grid: str = "train", *, preheat_s: float | None = None,
                   progress: bool = False, cache: bool = True) -> GridDesign:
    """The :class:`GridDesign` of ``env``'s settings on design grid ``grid``, at the
    training pre-heat ``preheat_s`` (None: the config's). Computed once per process and
    cached on disk (``baselinegrid_*.npz`` in the hsv_gym cache, keyed by the config hash,
    the ROM operators, the env settings and the grid); a fresh env of the same kwargs is
    used, ``env`` itself is not touched."""
    import hashlib
    import json

    from hsv_gym.cache import cache_dir, cached_build
    from hsv_gym.config import config_hash

    u = env.unwrapped
    flights = design_flights(env, grid)
    fp = [kv for kv in u.settings_fingerprint() if kv[0] != "preheat_s"]
    key = {"version": GRID_DESIGN_VERSION, "config_hash": config_hash(u.settings.cfg),
           "rom_id": u.rom_identity(), "settings": [list(kv) for kv in fp],
           "env_class": type(u).__name__, "preheat_s": preheat_s, "flights": flights}
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    if digest in _GRID_DESIGNS:
        return _GRID_DESIGNS[digest]

    def build() -> GridDesign:
        return _build_grid_design(env, flights, preheat_s, progress)

    if cache:
        name = getattr(u.settings.cfg, "name", "config")
        design = cached_build(cache_dir() / f"baselinegrid_{name}_{digest}.npz",
                              kind="baseline_grid", key=key, build=build,
                              encode=lambda d: (d.arrays(), {"grid": grid}),
                              decode=lambda a, meta: GridDesign.from_arrays(a))
    else:
        design = build()
    _GRID_DESIGNS[digest] = design
    return design


class _GridDesignMixin(BaselineController):
    """For controllers designed once on the training grid (no per-episode
    identification): :meth:`reset` only binds the env's observation layout and settings
    and fetches the grid designs (:func:`design_on_grid`, one per design pre-heat of the
    training distribution, :func:`design_preheats`), computed at the first reset and
    cached, then calls ``_design()`` once. :attr:`design` is the nominal one: the median
    design pre-heat's."""

    kind = "fixed"
    needs_model = False

    def _grid_init(self, grid: str, design_preheat_s: float | None,
                   training: str = "train_v1") -> None:
        if grid not in DESIGN_GRIDS:
            raise ValueError(f"design grid {grid!r} is unknown; available: "
                             f"{list(DESIGN_GRIDS)}")
        if training not in TRAINING_DISTRIBUTIONS:
            raise ValueError(f"training distribution {training!r} is unknown; allowed: "
                             f"{list(TRAINING_DISTRIBUTIONS)}")
        self.grid = grid
        self.design_preheat_s = design_preheat_s
        self.training = training
        self.design: GridDesign | None = None
        self.designs: list[GridDesign] = []
        self.preheats: tuple[float | None, ...] = ()
        self.nominal_preheat: float | None = None

    def _grid_design(self) -> GridDesign:
        """The nominal grid design (fetched at the first ``reset(env)``)."""
        if self.design is None:
            raise self._unbound("its grid design")
        return self.design

    def reset(self, env=None) -> None:
        if env is not None:
            self.check_env(env)
            u = self.env = env.unwrapped
            self.structure = dict(u.observation_structure)
            if self.design is None:
                self.preheats = design_preheats(env, self.training, self.design_preheat_s)
                self.designs = [design_on_grid(env, self.grid, preheat_s=p)
                                for p in self.preheats]
                nominal = (len(self.preheats) - 1) // 2
                self.design = self.designs[nominal]
                self.nominal_preheat = self.preheats[nominal]
                try:
                    self._design()
                except ValueError as err:  # no solution on this grid's design
                    raise BaselineUnsupported(f"baseline {self.name!r}: design on the "
                                              f"{self.grid!r} grid failed: {err}") from err
        self._first = True
        self._reset_memory()


class FixedShaper(_GridDesignMixin, InputShaperController):
    """ZV / ZVD sampled input shaper designed once, at the nominal point of the training
    grid (the grid flight nearest its centre, :meth:`GridDesign.nominal_index`), on the
    dominant modes identified there (the oracle shaper's rule), and then used unchanged
    in every episode: a practitioner's fixed shaper, which relies on ZV/ZVD's frequency
    insensitivity across the envelope. On ``train_v2`` the nominal point has the median
    pre-heat of its grid (600 s)."""

    def __init__(self, order: int = 1, n_modes: int = 1, grid: str = "train",
                 design_preheat_s: float | None = None, training: str = "train_v1") -> None:
        InputShaperController.__init__(self, order, n_modes)
        self._grid_init(grid, design_preheat_s, training)
        self.name += "_fixed"
        self.poles: list[tuple[complex, dict[str, Any]]] = []
        self.design_flight: list[float] = []

    def _design(self) -> None:
        design = self._grid_design()
        i = design.nominal_index()
        self.design_flight = design.flights[i].tolist()
        self.poles = design.dominant_poles(i, self.n_modes, self.min_weight)
        self.taps = discrete_shaper([lam for lam, _ in self.poles], self.order)

    def describe(self):
        return {"name": self.name, "kind": self.kind, "grid": self.grid,
                "training": self.training, "design_flight": self.design_flight,
                "design_preheat_s": self.nominal_preheat, "taps": self.taps.tolist(),
                "modes": [m for _, m in self.poles]}


class ScheduledLQR(_GridDesignMixin, BaselineController):
    """Gain-scheduled LQR designed once on the training grid: at each grid flight the
    LQR of :class:`LQRController` on the model identified there (training pre-heat); in
    an episode the gain and steady-state map of the grid flight nearest to the observed
    flight condition (the observation's ``flight`` block: Mach, altitude, α — which fix
    the dynamic pressure; :meth:`GridDesign.nearest`), held for the episode, and the
    equilibrium taken from the episode's first observation (the env starts at rest).

    On ``train_v2`` (several design pre-heats) the schedule is over the thermal state
    too: at the nearest grid flight, the design pre-heat whose ``thermal`` observation
    block is nearest (Euclidean) to the episode's first one.

    What it uses: only the observation (modal d and ḋ, actuator, fuselage, reference,
    previous action, flight block, and on ``train_v2`` the thermal block). What it does
    not know: the episode's exact thermal state (on ``train_v1`` the ``thermal`` block is
    not scheduled on: the training grid has one pre-heat) and anything outside the grid
    (held-out flights take the nearest edge point's gain).

    With ``preview`` (``lqr_sched_preview``) it acts on the observation's one-step
    reference preview as :class:`LQRController` does, with the scheduled point's preview
    gain (:func:`lqr_design`)."""

    name = "lqr_sched"

    def __init__(self, grid: str = "train", design_preheat_s: float | None = None,
                 training: str = "train_v1", preview: bool = False) -> None:
        super().__init__()
        self._grid_init(grid, design_preheat_s, training)
        self.preview = bool(preview)
        if self.preview:
            self.name = "lqr_sched_preview"
        self.index: int | None = None
        self.preheat_index: int | None = None
        self.K: np.ndarray | None = None
        self._g: float | None = None

    def _design(self) -> None:  # the whole grid is designed; the gain is picked per episode
        pass

    def _reset_memory(self) -> None:
        self.index = None

    def _act(self, obs):
        S, design, settings = self._structure(), self._grid_design(), self._env().settings
        if self._first or self.index is None:
            i = self.index = design.nearest(obs[S["flight"]])
            th = np.asarray(obs[S["thermal"]], dtype=float)
            j = self.preheat_index = int(np.argmin(
                [np.sum((d.thermal_obs[i] - th) ** 2) for d in self.designs]))
            K = self.K = self.designs[j].K[i]
            self._ss_gain = self.designs[j].ss_gain[i]
            self._g = float(self.designs[j].preview_gain[i]) if self.preview else None
            self._x0 = observed_state(obs, S, settings, design.has_fuselage)
        else:
            assert self.K is not None  # picked at the episode's first step
            K = self.K
        x = observed_state(obs, S, settings, design.has_fuselage) - self._x0
        return lqr_action(obs, x, S, K, self._ss_gain, self._g, settings.delta_max)

    def describe(self):
        d = {"name": self.name, "kind": self.kind, "grid": self.grid,
             "training": self.training, "preview": self.preview,
             "schedule": "nearest grid flight to the observed (Mach, altitude, alpha)"
             + (", then the design pre-heat of the nearest thermal observation"
                if len(self.preheats) > 1 else "")}
        if self.designs:
            Ks = np.concatenate([g.K for g in self.designs])
            d["grid_flights"] = int(self._grid_design().flights.shape[0])
            d["design_preheats_s"] = list(self.preheats)
            d["gain_norm_range"] = [float(np.min(np.linalg.norm(Ks, axis=1))),
                                    float(np.max(np.linalg.norm(Ks, axis=1)))]
        return d


#: how a baseline is designed (:attr:`BaselineSpec.kind`)
BASELINE_DESIGN_KINDS = ("open_loop", "oracle", "fixed", "clairvoyant")


@dataclass(frozen=True)
class BaselineSpec:
    """One registered baseline: its name, a factory of a fresh controller and how it is
    designed (``kind``): ``"oracle"`` — per episode, on the linear model identified at
    the episode's exact flight condition and thermal state (knowledge a deployed
    controller does not have); ``"fixed"`` — once, on the training grid, using in an
    episode only what the observation shows (its controller is a :class:`_GridDesignMixin`);
    ``"open_loop"`` — no design; ``"clairvoyant"`` — an oracle that also knows the
    episode's future reference and disturbance (:class:`ClairvoyantLQR`): a headroom
    reference, not a baseline to beat."""

    name: str
    factory: Callable[[], BaselineController]
    kind: str
    #: one line for tables
    summary: str = ""

    def __post_init__(self) -> None:
        if self.kind not in BASELINE_DESIGN_KINDS:
            raise ValueError(f"baseline {self.name!r}: kind = {self.kind!r}; allowed: "
                             f"{list(BASELINE_DESIGN_KINDS)}")


#: every baseline, in the order of the reports (``hsv-gym evaluate --baseline all``)
BASELINE_SPECS: tuple[BaselineSpec, ...] = (
    BaselineSpec("open_loop", OpenLoopStep, "open_loop", "the paper's open-loop command"),
    BaselineSpec("zv", lambda: InputShaperController(order=1), "oracle",
                 "ZV shaper on the dominant M_y mode"),
    BaselineSpec("zvd", lambda: InputShaperController(order=2), "oracle",
                 "ZVD shaper on the dominant M_y mode"),
    BaselineSpec("zvd2", lambda: InputShaperController(order=2, n_modes=2), "oracle",
                 "ZVD shaper on the two dominant M_y modes"),
    BaselineSpec("notch", NotchCommand, "oracle", "notch at the dominant M_y mode"),
    BaselineSpec("lqr", LQRController, "oracle", "LQR on the identified linear model"),
    BaselineSpec("zv_fixed", lambda: FixedShaper(order=1), "fixed",
                 "ZV shaper designed once on the training grid"),
    BaselineSpec("zvd_fixed", lambda: FixedShaper(order=2), "fixed",
                 "ZVD shaper designed once on the training grid"),
    BaselineSpec("zvd2_fixed", lambda: FixedShaper(order=2, n_modes=2), "fixed",
                 "two-mode ZVD shaper designed once on the training grid"),
    BaselineSpec("lqr_sched", ScheduledLQR, "fixed",
                 "LQR gain-scheduled over the training grid"),
    BaselineSpec("lqr_preview", lambda: LQRController(preview=True), "oracle",
                 "LQR with the one-step reference preview"),
    BaselineSpec("lqr_sched_preview", lambda: ScheduledLQR(preview=True), "fixed",
                 "gain-scheduled LQR with the one-step reference preview"),
    BaselineSpec("lqr_clairvoyant", ClairvoyantLQR, "clairvoyant",
                 "the optimal plan knowing the episode's future (headroom reference)"),
)
#: name → row of :data:`BASELINE_SPECS`
BASELINE_BY_NAME: Mapping[str, BaselineSpec] = MappingProxyType(
    {b.name: b for b in BASELINE_SPECS})
#: name → factory of a fresh controller (derived from :data:`BASELINE_SPECS`)
BASELINES: Mapping[str, Callable[[], BaselineController]] = MappingProxyType(
    {b.name: b.factory for b in BASELINE_SPECS})
#: name → design kind (derived from :data:`BASELINE_SPECS`; see :class:`BaselineSpec`)
BASELINE_KINDS: Mapping[str, str] = MappingProxyType({b.name: b.kind for b in BASELINE_SPECS})


def check_baseline(name: str, env) -> None:
    """Raise :class:`BaselineUnsupported` (naming the baseline and why) if baseline
    ``name`` cannot run on ``env``; ``ValueError`` if the name is unknown."""
    make_baseline(name).check_env(env)


def make_baseline(name: str, *, design_grid: str = "train",
                  design_preheat_s: float | None = None,
                  training: str = "train_v1") -> BaselineController:
    """A fresh baseline controller by name (a row of :data:`BASELINE_SPECS`). The *fixed*
    ones (:attr:`BaselineSpec.kind`) are designed on ``design_grid``
    (:data:`DESIGN_GRIDS`) at the pre-heats of training distribution ``training``
    (:func:`design_preheats`; on ``train_v1`` the training pre-heat ``design_preheat_s``,
    None: the config's) at their first reset."""
    spec = BASELINE_BY_NAME.get(name)
    if spec is None:
        raise ValueError(f"baseline {name!r} is unknown; available: "
                         f"{sorted(BASELINE_BY_NAME)}")
    c = spec.factory()
    if isinstance(c, _GridDesignMixin):
        c._grid_init(design_grid, design_preheat_s, training)
    return c
