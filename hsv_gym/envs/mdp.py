"""The MDP of the pitch envs, declared once: observation blocks, reward terms,
termination reasons, the numbers ``info`` reports, and the env parameters the compiled
step reads.

Everything RL-facing is derived from these tables: the observation layout
(:func:`observation_layout`) and its bounds, the block offsets the compiled observation
writes at (passed in the env parameters, so :func:`hsv_gym.envs.kernel.observe_member`
writes at named offsets), the reward-weight kwargs and their validation
(:mod:`hsv_gym.envs.kwargs`), the column layout of the output arena (:data:`OUT_NAMES`),
``info``'s keys and types, the evaluation record of the agents and the tables of the env
pages (generated at docs build). The arithmetic stays hand-written and compiled in
:mod:`hsv_gym.envs.kernel`; a numpy reference of the reward sits in
:mod:`hsv_gym.envs.rewards` and is tested against it.

The integer constants below (``OB_*`` block indices, ``RT_*`` reward terms, ``R_*``
termination codes, ``O_*`` output columns, ``P_*`` env parameters, ``E_*`` env-arena
fields) are what the kernels index with; numba folds them at compile time
(:mod:`hsv_gym._jit` recompiles when this file changes).

Recipes
-------
* **a reward term**: one :class:`RewardTerm` row in :data:`REWARD_TERMS` (name, weight
  kwarg, default, how it accumulates), one line of arithmetic in
  :func:`hsv_gym.envs.kernel.finish_member` (``o[O_TERM0 + RT_<NAME>] = ...``), the same
  line in numpy in :func:`hsv_gym.envs.rewards.reward_terms`, and the weight kwarg in
  :class:`~hsv_gym.envs.pitch_base.PitchEnv`'s signature. A term accumulated per
  aeroelastic substep also needs its statistic in
  :data:`hsv_gym.dynamics.layout.SUBSTEP_STATS`. ``tests/test_mdp.py`` fails on each
  step skipped (a term the kernel leaves unwritten, a kernel that disagrees with the
  numpy reference, a signature without the kwarg).
* **an observation block**: one :class:`ObsBlock` row in :data:`OBSERVATION` and its write
  in :func:`hsv_gym.envs.kernel.observe_member` (``raw[ob(ep, OB_<NAME>)] = ...``); the
  layout, bounds, offsets and docs follow. ``tests/test_mdp.py`` fails when a block's
  entries are left unwritten.
* **a termination reason**: one :class:`Termination` row in :data:`TERMINATIONS` (order =
  priority) and its test in :func:`hsv_gym.envs.kernel.finish_member`.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

__all__ = ["ObsBlock", "RewardTerm", "Termination", "InfoField", "OBSERVATION",
           "REWARD_TERMS", "TERMINATIONS", "INFO_FIELDS", "OUT_NAMES", "REWARD_KEYS",
           "TERMINATION_REASONS", "REASON_NAMES", "ENV_PARAMS", "ENV_FIELDS",
           "observation_layout", "env_params_size", "OBS_CLIP", "REWARD_WEIGHT_MAX",
           "D_REF", "DDOT_REF", "Z_REF", "ZDOT_REF"]

#: Clip level of the O(1)-scaled dynamic observations.
OBS_CLIP = 10.0
#: Largest reward weight / termination penalty (keeps every reward term finite).
REWARD_WEIGHT_MAX = 1.0e6
#: Observation scales of the modal coordinates of the mass-orthonormal Ritz basis
#: (units √kg·m and √kg·m/s): the heated static state sits at |d| ≲ 0.35, the open-loop
#: 3.9° step reaches |ḋ| ≈ 11 on the paper config.
D_REF = 0.5
DDOT_REF = 10.0
#: Fuselage displacement (about its start equilibrium) and velocity scales [m], [m/s]:
#: the Sec. VI.B 8° pulse gives |z| ≈ 0.01 m, |ż| ≈ 0.3 m/s.
Z_REF = 0.05
ZDOT_REF = 0.5


# ---------------------------------------------------------------------------- observation
@dataclass(frozen=True)
class ObsBlock:
    """One block of the observation vector: ``size`` entries (an int, or ``"m"``: one per
    Ritz coordinate of the ROM), each clipped into [low, high] after scaling."""

    name: str
    size: int | str
    low: float
    high: float
    #: what the entries are (docs)
    elements: str
    #: how they are scaled to O(1) (docs)
    scale: str
    #: unit of the physical value (docs)
    unit: str

    def length(self, m: int) -> int:
        return m if self.size == "m" else int(self.size)


_C = OBS_CLIP
#: the observation, block by block, in order
OBSERVATION: tuple[ObsBlock, ...] = (
    ObsBlock("force_z", 1, -_C, _C, "interface force $F_z^{W/B}$",
             "/ `force_ref_n` (5e4)", "N"),
    ObsBlock("moment_y", 1, -_C, _C, "pitching moment $M_y^{W/B}$ (+ nose-up)",
             "/ `moment_ref_nm` (1e5)", "N·m"),
    ObsBlock("moment_qs", 1, -_C, _C, "quasi-static moment $M_y^{qs}$ (CS static)",
             "/ `moment_ref_nm`", "N·m"),
    ObsBlock("modal_d", "m", -_C, _C, "m modal coordinates d (mass-orthonormal Ritz basis)",
             f"/ {D_REF:g}", "√kg·m"),
    ObsBlock("modal_ddot", "m", -_C, _C, "m modal rates ḋ", f"/ {DDOT_REF:g}", "√kg·m/s"),
    ObsBlock("fuselage", 2, -_C, _C, "fuselage z − z_eq(start), ż",
             f"/ {Z_REF:g} m, / {ZDOT_REF:g} m/s", "m, m/s"),
    ObsBlock("actuator", 2, -1.5, 1.5, "δ, δ̇", "/ δ_max, / (ω_δ δ_max)", "rad, rad/s"),
    ObsBlock("reference", 2, -1.5, 1.5, "δ_ref(t), δ_ref(t + control period) (preview)",
             "/ δ_max", "rad"),
    ObsBlock("last_action", 1, -1.0, 1.0, "previous action $a_{k-1}$", "–", "–"),
    ObsBlock("flight", 3, -1.5, 1.5, "M, h, α normalised to the Table 3 envelope",
             "2(x − lo)/(hi − lo) − 1", "–, m, rad"),
    ObsBlock("thermal", 2, 0.0, 2.0, "max skin T, max heat-shield T",
             "/ material T_max (873 K, 1500 K)", "K"),
    ObsBlock("time", 1, 0.0, 2.0, "t / `episode_duration_s`", "–", "s"),
)
(OB_FORCE_Z, OB_MOMENT_Y, OB_MOMENT_QS, OB_MODAL_D, OB_MODAL_DDOT, OB_FUSELAGE,
 OB_ACTUATOR, OB_REFERENCE, OB_LAST_ACTION, OB_FLIGHT, OB_THERMAL,
 OB_TIME) = range(len(OBSERVATION))
N_BLOCKS = len(OBSERVATION)


def observation_layout(n_modes: int) -> tuple[OrderedDict[str, slice], np.ndarray, np.ndarray]:
    """Observation structure (name → slice) and the Box bounds (low, high) float32."""
    struct: OrderedDict[str, slice] = OrderedDict()
    lo: list[float] = []
    hi: list[float] = []
    i = 0
    for b in OBSERVATION:
        n = b.length(n_modes)
        struct[b.name] = slice(i, i + n)
        lo += [b.low] * n
        hi += [b.high] * n
        i += n
    return struct, np.array(lo, dtype=np.float32), np.array(hi, dtype=np.float32)


def block_offsets(n_modes: int) -> np.ndarray:
    """Start offset of every block and the total size (N_BLOCKS + 1,) as float64 (they
    travel in the env parameter vector)."""
    struct, _, _ = observation_layout(n_modes)
    return np.array([s.start for s in struct.values()] + [sum(
        s.stop - s.start for s in struct.values())], dtype=float)


# ---------------------------------------------------------------------------- reward
@dataclass(frozen=True)
class RewardTerm:
    """One additive term of the reward: ``info["reward_<name>"]``, weighted by the kwarg
    ``kwarg`` (default ``default``, in [0, REWARD_WEIGHT_MAX]); ``accumulate`` says over
    what it is formed (docs): ``"substep_mean"`` (mean over the control period's
    aeroelastic substeps), ``"control_step"`` (once per control step) or
    ``"termination"`` (when the episode terminates). Every term but ``"termination"`` is
    zero on a diverged step."""

    name: str
    kwarg: str
    default: float
    accumulate: str
    #: the term as LaTeX (docs)
    math: str

    @property
    def key(self) -> str:
        return f"reward_{self.name}"


#: the reward terms, in the order they are summed
REWARD_TERMS: tuple[RewardTerm, ...] = (
    RewardTerm("moment", "moment_weight", 1.0, "substep_mean",
               r"-w_m \frac{1}{k}\sum_j \Big(\frac{M_{y,j}^{W/B} - M_{y,j}^{qs}}{M_{ref}}"
               r"\Big)^2"),
    RewardTerm("tracking", "tracking_weight", 1.0, "substep_mean",
               r"-w_t \frac{1}{k}\sum_j \Big(\frac{\delta_j - \delta_{ref}(t_j)}"
               r"{\delta_{max}}\Big)^2"),
    RewardTerm("effort", "effort_weight", 0.1, "control_step", r"-w_e (a_k - a_{k-1})^2"),
    RewardTerm("termination", "termination_penalty", 100.0, "termination",
               r"-P\,[\text{terminated}]"),
)
RT_MOMENT, RT_TRACKING, RT_EFFORT, RT_TERMINATION = range(len(REWARD_TERMS))
N_TERMS = len(REWARD_TERMS)
REWARD_KEYS = tuple(t.key for t in REWARD_TERMS)


# ---------------------------------------------------------------------------- termination
@dataclass(frozen=True)
class Termination:
    """One termination reason (``info["termination_reason"]``); the first that matches
    (table order) is reported."""

    name: str
    #: when it fires (docs)
    condition: str


#: termination reasons, in priority order (code = position + 1; 0 = none)
TERMINATIONS: tuple[Termination, ...] = (
    Termination("numerical_divergence", "the step failed (non-finite state, secant without "
                "convergence, singular stiffness, failed refresh) or a non-finite load or "
                "temperature; the member is restored to its state before the step, the last "
                "finite observation is returned and the reward is −P"),
    Termination("thermal_limit", "skin T > 873 K (TIMETAL 834) or heat-shield T > 1500 K "
                "(René 41)"),
    Termination("structural_limit", "|M_y^{W/B}| > `moment_limit_nm` (default 1e6 N·m, "
                "≈ 10× the open-loop step peak) or the elastic z displacement of a tip probe "
                "node (37, 247, 475) > `tip_displacement_limit_m` (default 0.5 m)"),
    Termination("actuator_limit", "|δ| or |δ̇| reached the actuator limits of the config "
                "(10°, 200°/s on the paper config: unreachable with δ_max ≤ 10°, kept as a "
                "guard)"),
)
R_NONE, R_DIVERGENCE, R_THERMAL, R_STRUCTURAL, R_ACTUATOR = range(len(TERMINATIONS) + 1)
TERMINATION_REASONS = tuple(t.name for t in TERMINATIONS)
#: reason code → name (None for 0)
REASON_NAMES: tuple[str | None, ...] = (None, *TERMINATION_REASONS)


# ---------------------------------------------------------------------------- outputs
@dataclass(frozen=True)
class InfoField:
    """One number ``info`` reports per step (SI units); ``kind`` "float", "bool" or
    "int"."""

    name: str
    kind: str
    doc: str


#: the physical numbers of ``info`` (after the reward terms and the flags)
INFO_FIELDS: tuple[InfoField, ...] = (
    InfoField("time_s", "float", "episode time t [s]"),
    InfoField("delta_rad", "float", "deflection δ [rad]"),
    InfoField("delta_rate_rad_s", "float", "deflection rate δ̇ [rad/s]"),
    InfoField("delta_ref_rad", "float", "reference δ_ref(t) [rad]"),
    InfoField("delta_target_rad", "float", "the action's target a·δ_max [rad]"),
    InfoField("moment_y_nm", "float", "pitching moment M_y^{W/B} at the attachment [N·m]"),
    InfoField("moment_qs_nm", "float", "quasi-static moment M_y^{qs} [N·m]"),
    InfoField("force_z_n", "float", "interface force F_z^{W/B} [N]"),
    InfoField("fuselage_z_m", "float", "fuselage z − z_eq(start) [m]"),
    InfoField("fuselage_zdot_m_s", "float", "fuselage ż [m/s]"),
    InfoField("tip_elastic_z_m", "float", "largest elastic |z| of the three probe nodes [m]"),
    InfoField("skin_max_k", "float", "hottest skin temperature [K]"),
    InfoField("shield_max_k", "float", "hottest heat-shield temperature [K]"),
    InfoField("temperature_max_k", "float", "hottest temperature of the surface [K]"),
    InfoField("mach", "float", "Mach number of the flight"),
    InfoField("altitude_m", "float", "altitude of the flight [m]"),
    InfoField("alpha_rad", "float", "angle of attack α of the flight [rad]"),
    InfoField("alpha_net_rad", "float", "α_net = α + δ + pulse [rad]"),
    InfoField("alpha_net_in_envelope", "bool", "α_net inside the Table 3 range"),
    InfoField("secant_updates", "int", "secant updates of the coupling since the start"),
    InfoField("rom_extrapolating", "bool", "the thermal state left the kriging box by > 5 %"),
)

#: columns of the output arena (one row per member): reward, its terms, the flags, the
#: reason code, then :data:`INFO_FIELDS`
OUT_NAMES: tuple[str, ...] = ("reward", *REWARD_KEYS, "terminated", "truncated", "diverged",
                              "reason", *(f.name for f in INFO_FIELDS))
O_REWARD = 0
O_TERM0 = 1
O_TERM = O_TERM0 + N_TERMS
O_TRUNC, O_DIV, O_REASON = O_TERM + 1, O_TERM + 2, O_TERM + 3
#: first info column
O_INFO = O_REASON + 1
(O_TIME, O_DELTA, O_DRATE, O_DREF, O_DTARGET, O_MY, O_MQS, O_FZ, O_FUSZ, O_FUSZD, O_TIP,
 O_SKIN, O_SHIELD, O_TMAX, O_MACH, O_ALT, O_ALPHA, O_AN, O_AN_IN, O_SECANT,
 O_EXTRAP) = range(O_INFO, O_INFO + len(INFO_FIELDS))
N_OUT = len(OUT_NAMES)


# ---------------------------------------------------------------------------- parameters
#: named env parameters (one float64 vector; moment_ref and delta_max adjacent: they are
#: the substep statistics' scales, ep[P_MREF:P_MREF + 2]): then the reward weights (N_TERMS, table
#: order), the observation block offsets (N_BLOCKS + 1), the observation bounds low, high
ENV_PARAMS = ("moment_ref", "delta_max", "force_ref", "omega", "moment_limit", "tip_limit",
              "act_delta_limit", "act_rate_limit", "T_skin_max", "T_shield_max", "mach_lo",
              "mach_hi", "alt_lo", "alt_hi", "an_lo", "an_hi", "episode_duration",
              "control_dt", "d_ref", "ddot_ref", "z_ref", "zdot_ref")
(P_MREF, P_DMAX, P_FREF, P_OMEGA, P_MLIM, P_TIPLIM, P_ADLIM, P_ARLIM, P_TSKIN, P_TSHIELD,
 P_MACH_LO, P_MACH_HI, P_ALT_LO, P_ALT_HI, P_AN_LO, P_AN_HI, P_DURATION, P_CDT, P_DREF,
 P_DDREF, P_ZREF, P_ZDREF) = range(len(ENV_PARAMS))
# the kernels pass ep[P_MREF:P_MREF + 2] as the substep statistics' (M_ref, δ_max)
assert P_DMAX == P_MREF + 1, "moment_ref and delta_max must stay adjacent in ENV_PARAMS"
#: reward weight j is ep[P_W0 + j]
P_W0 = len(ENV_PARAMS)
#: observation block j starts at ep[P_OB0 + j]; ep[P_OB0 + N_BLOCKS] is the size
P_OB0 = P_W0 + N_TERMS
#: the observation bounds: low at ep[EP_LOW + k], high at ep[EP_LOW + obs_dim + k]
EP_LOW = P_OB0 + N_BLOCKS + 1


def env_params_size(obs_dim: int) -> int:
    """Length of the env parameter vector for an observation of ``obs_dim`` entries."""
    return EP_LOW + 2 * obs_dim


#: env-layer per-member state (reference schedule, start equilibrium, previous action and
#: target, the substep statistics the reward terms are formed from)
ENV_FIELDS: tuple[tuple[str, tuple[str | int, ...]], ...] = (
    ("ref_t", ("Kr",)), ("ref_v", ("Kr1",)), ("z_eq", ()), ("prev_action", ()),
    ("delta_target", ()), ("stats", ("ns",)),
)
E_REFT, E_REFV, E_ZEQ, E_PREV, E_TARGET, E_STATS = range(len(ENV_FIELDS))
