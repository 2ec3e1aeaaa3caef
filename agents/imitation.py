r"""Imitation of a privileged teacher by an observation-only policy (DAgger).

A *student* — the actor of an SB3 PPO policy, on the VecNormalize-normalised env
observation — is fitted by regression to the actions of a *teacher* controller
(default: the oracle LQR of :mod:`hsv_gym_agents.baselines`, re-designed every episode
on the linear model identified at the episode's exact state) at the states the student
itself visits: DAgger (Ross, Gordon & Bagnell 2011, "A reduction of imitation learning
and structured prediction to no-regret online learning", AISTATS). The teacher is
privileged *at training time only*: the trained student sees the env observation and
nothing else — no identification, no model, no teacher — so at run time it is an
observation-only controller like any PPO policy, and it is saved, loaded, shipped and
evaluated as one (it *is* an SB3 PPO model, which :func:`~hsv_gym_agents.train.train`
can go on training with PPO from the env reward).

Rounds (:class:`ImitationSettings`). Round r plays ``episodes`` training episodes
(scenarios drawn from :class:`~hsv_gym_agents.scenarios.TrainingDistribution`, episode
seeds from the run's seed); each whole episode is flown by the teacher with probability
``beta`` and by the current student otherwise, while the teacher (stepped every control
period, so a teacher with memory keeps it) labels every visited observation with the
action it would take. The dataset aggregates all rounds; after each round the student
is re-fitted on all of it (mean-squared error on the policy's own action: the
correction to the reference command for a residual policy). The observation statistics
are those of round 0's teacher episodes, frozen into the VecNormalize statistics the
policy is saved with.

With ``clamp_schedule`` the scheduling inputs (:data:`SCHEDULE_BLOCKS`: flight
condition and temperatures) are clamped to the range round 0's episodes covered, in
the statistics the policy is saved with: outside the training distribution (a held-out
pre-heat) the student then holds its learned schedule at the edge of what it was
trained on instead of extrapolating it.

The teacher's labels are exact at every visited state, so the student needs no
exploration noise and no return estimates; what it cannot do is beat its teacher —
the env reward is used only by the PPO stage that may follow
(:class:`~hsv_gym_agents.train.CriticWarmup` first fits PPO's value function with the
actor frozen, so that the first policy updates do not follow an untrained critic's
advantages).

Every round's counters are kept (:class:`ImitationReport`): env steps played (the
teacher's identification steps, ``identify_linear_model``'s finite differences, are not
env steps and are counted separately as ``teacher_designs``), the fit error against
the labels' variance, the student's and the teacher's mean return on the round's
episodes, and the student's return on the learning-curve set when an evaluation
function is given.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

__all__ = ["ImitationSettings", "ImitationReport", "imitate", "actor_parameters",
           "curve_points", "TEACHERS", "SCHEDULE_BLOCKS", "DEFAULT_ROUNDS"]

#: teachers a student may imitate: baselines whose action at a state depends only on the
#: observation and on memory driven by the reference (not on their own past actions), so
#: that their label at a state the student visits is the action they would take there
TEACHERS = ("lqr", "lqr_sched", "lqr_preview", "lqr_sched_preview", "zvd", "zvd_fixed")
#: the observation blocks a student's gains are scheduled on (``clamp_schedule``)
SCHEDULE_BLOCKS = ("flight", "thermal")


#: the default DAgger schedule: 200 teacher episodes, then 5 rounds of 100, the student
#: flying half, a quarter, then all of them
DEFAULT_ROUNDS: tuple[tuple[int, float], ...] = ((200, 1.0), (100, 0.5), (100, 0.25),
                                                  (100, 0.0), (100, 0.0), (100, 0.0))


def _default_rounds() -> tuple[tuple[int, float], ...]:
    return DEFAULT_ROUNDS


@dataclass(frozen=True)
class ImitationSettings:
    """DAgger schedule (see the module doc).

    ``rounds``: ``(episodes, beta)`` per round — round 0 must have ``beta = 1`` (the
    teacher's episodes define the observation statistics); ``epochs_first`` /
    ``epochs``: passes over the aggregated dataset after round 0 / later rounds;
    ``learning_rate`` (Adam) and ``batch_size`` of the fit; ``teacher``: one of
    :data:`TEACHERS`; ``clamp_schedule``: clamp the observation's scheduling inputs
    (the :data:`SCHEDULE_BLOCKS`) to the range round 0's episodes covered, in the saved
    statistics (:class:`~hsv_gym_agents.train.ScheduleClampVecNormalize`), so that the
    policy holds its schedule at the edge of what it was trained on instead of
    extrapolating it."""

    teacher: str = "lqr"
    rounds: tuple[tuple[int, float], ...] = field(default_factory=_default_rounds)
    epochs_first: int = 30
    epochs: int = 15
    learning_rate: float = 1e-3
    batch_size: int = 256
    clamp_schedule: bool = False

    def __post_init__(self) -> None:
        if self.teacher not in TEACHERS:
            raise ValueError(f"imitation teacher {self.teacher!r}; allowed: {list(TEACHERS)}")
        rounds = tuple((int(n), float(b)) for n, b in self.rounds)
        object.__setattr__(self, "rounds", rounds)
        if not rounds:
            raise ValueError("imitation rounds: at least one (episodes, beta) round")
        for i, (n, b) in enumerate(rounds):
            if n < 1:
                raise ValueError(f"imitation rounds[{i}] episodes = {n}; allowed: >= 1")
            if not 0.0 <= b <= 1.0:
                raise ValueError(f"imitation rounds[{i}] beta = {b}; allowed: [0, 1]")
        if rounds[0][1] != 1.0:
            raise ValueError(f"imitation rounds[0] beta = {rounds[0][1]}; round 0 must be "
                             "the teacher's (beta = 1): it sets the observation statistics")
        for name in ("epochs_first", "epochs", "batch_size"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"imitation {name} = {v!r}; allowed: an integer >= 1")
        if not isinstance(self.clamp_schedule, bool):
            raise ValueError(f"imitation clamp_schedule = {self.clamp_schedule!r}; allowed: "
                             "true or false")
        if not (math.isfinite(self.learning_rate) and 0 < self.learning_rate <= 1):
            raise ValueError(f"imitation learning_rate = {self.learning_rate!r}; allowed: "
                             "(0, 1]")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> ImitationSettings:
        """From a JSON/YAML mapping (``rounds`` as a list of pairs); unknown keys are
        refused by name."""
        known = set(cls.__dataclass_fields__)
        bad = sorted(set(data) - known)
        if bad:
            raise ValueError(f"imitation setting(s) {bad} unknown; allowed: {sorted(known)}")
        kw = dict(data)
        if "rounds" in kw:
            kw["rounds"] = tuple(tuple(r) for r in kw["rounds"])
        return cls(**kw)

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["rounds"] = [list(r) for r in self.rounds]
        return d


@dataclass
class ImitationReport:
    """What :func:`imitate` did, round by round (JSON-able via :meth:`as_dict`)."""

    settings: dict[str, Any]
    rounds: list[dict[str, Any]]
    env_steps: int
    teacher_designs: int
    wall_s: float
    #: the scheduling inputs' clamp (indices, raw lo/hi), ``None`` without one
    clamp: dict[str, Any] | None = None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def actor_parameters(policy) -> list:
    """The parameters of an SB3 ``ActorCriticPolicy`` that set its actions: the actor
    trunk, the action head and the log-std (not the value function's)."""
    import torch

    params = list(policy.action_net.parameters())
    if not getattr(policy, "share_features_extractor", True):
        params += list(policy.pi_features_extractor.parameters())
    params += list(policy.mlp_extractor.policy_net.parameters())
    if isinstance(getattr(policy, "log_std", None), torch.nn.Parameter):
        params.append(policy.log_std)
    return params


def _actor_mean(policy, x):
    """The deterministic action (the Gaussian mean) of ``policy`` on normalised obs."""
    features = policy.extract_features(x, policy.pi_features_extractor)
    return policy.action_net(policy.mlp_extractor.forward_actor(features))


class _Student:
    """The policy's deterministic action on a raw observation (one env)."""

    def __init__(self, policy, vecnorm, transform) -> None:
        self.policy, self.vecnorm, self.transform = policy, vecnorm, transform

    def policy_action(self, obs: np.ndarray) -> np.ndarray:
        import torch

        x = obs[None].astype(np.float32)
        if self.vecnorm is not None:
            x = self.vecnorm.normalize_obs(x)
        with torch.no_grad():
            a = _actor_mean(self.policy, torch.as_tensor(x, dtype=torch.float32)).numpy()[0]
        return np.clip(a, -1.0, 1.0)

    def env_action(self, obs: np.ndarray) -> np.ndarray:
        a = self.policy_action(obs)
        return (np.asarray(self.transform(obs, a), dtype=np.float32) if self.transform
                else a.astype(np.float32))


def _policy_label(obs: np.ndarray, env_action: np.ndarray, transform) -> np.ndarray:
    """The policy-space action that makes the env action ``env_action`` (the teacher's):
    the correction to the reference command for a residual policy."""
    if transform is None:
        return np.asarray(env_action, dtype=np.float64)
    ref = obs[transform.ref_index:transform.ref_index + 1]
    return (np.asarray(env_action, dtype=np.float64) - ref) / transform.scale


def _episode(env, options, seed, teacher, student: _Student | None, transform,
             ) -> tuple[np.ndarray, np.ndarray, float]:
    """One episode: the student flies (``None``: the teacher), the teacher labels."""
    obs, _ = env.reset(seed=seed, options=options)
    teacher.reset(env)
    O: list[np.ndarray] = []
    L: list[np.ndarray] = []
    ret, done = 0.0, False
    while not done:
        a_t = np.asarray(teacher.predict(obs)[0], dtype=np.float32).reshape(-1)
        O.append(np.asarray(obs, dtype=np.float64))
        L.append(_policy_label(obs, a_t, transform))
        a = a_t if student is None else student.env_action(obs)
        obs, r, term, trunc, _ = env.step(a)
        ret += float(r)
        done = bool(term or trunc)
    return np.asarray(O), np.asarray(L), ret


def _fit(policy, X: np.ndarray, Y: np.ndarray, epochs: int, lr: float, batch: int,
         gen) -> float:
    """Adam on the actor's parameters, MSE of the actor mean against ``Y``; returns the
    last epoch's mean loss."""
    import torch

    log_std = getattr(policy, "log_std", None)
    params = [p for p in actor_parameters(policy) if p is not log_std]
    opt = torch.optim.Adam(params, lr=lr)
    xt = torch.as_tensor(X, dtype=torch.float32)
    yt = torch.as_tensor(Y, dtype=torch.float32)
    n = len(xt)
    last = float("nan")
    policy.set_training_mode(True)
    for _ in range(epochs):
        perm = torch.randperm(n, generator=gen)
        tot = 0.0
        for i in range(0, n, batch):
            b = perm[i:i + batch]
            loss = ((_actor_mean(policy, xt[b]) - yt[b]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            tot += float(loss.detach()) * len(b)
        last = tot / n
    policy.set_training_mode(False)
    if not math.isfinite(last):
        raise FloatingPointError(f"imitation fit diverged (loss {last})")
    return last


def imitate(policy, vecnorm, env_factory: Callable[[], Any], sample_options: Callable,
            settings: ImitationSettings, *, seed: int = 0, transform=None,
            design_grid: str = "train", design_preheat_s: float | None = None,
            training: str = "train_v1", evaluate: Callable[[], float] | None = None,
            progress: bool = False) -> ImitationReport:
    """Fit ``policy`` (an SB3 ``ActorCriticPolicy``, in place) to the teacher by DAgger.

    ``vecnorm``: the VecNormalize whose observation statistics the policy is saved with
    (set here from round 0's episodes; ``None``: raw observations); ``env_factory()``:
    a fresh single env of the training physics; ``sample_options(rng)``: an episode's
    reset options (the training distribution); ``transform``: the residual action map
    of the policy (:class:`~hsv_gym_agents.train.ResidualAction`, ``None``: absolute
    actions); ``design_grid``/``design_preheat_s``/``training``: for a fixed teacher's
    design (:func:`~hsv_gym_agents.baselines.make_baseline`);
    ``evaluate()``: the student's return on the learning-curve set after each round."""
    import torch

    from .baselines import make_baseline

    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(int(seed))
    env = env_factory()
    teacher = make_baseline(settings.teacher, design_grid=design_grid,
                            design_preheat_s=design_preheat_s, training=training)
    student = _Student(policy, vecnorm, transform)
    obs_chunks: list[np.ndarray] = []
    lab_chunks: list[np.ndarray] = []
    rounds: list[dict[str, Any]] = []
    clamp: dict[str, Any] | None = None
    steps = designs = 0
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=sum(n for n, _ in settings.rounds), unit="ep", desc="imitation",
                   dynamic_ncols=True, mininterval=1.0)
    try:
        for r, (n_ep, beta) in enumerate(settings.rounds):
            tr = time.perf_counter()
            ret_s: list[float] = []
            ret_t: list[float] = []
            for _ in range(n_ep):
                options = sample_options(rng)
                ep_seed = int(rng.integers(2**31 - 1))
                by_teacher = r == 0 or rng.uniform() < beta
                O, L, ret = _episode(env, options, ep_seed, teacher,
                                     None if by_teacher else student, transform)
                if not np.all(np.isfinite(L)):
                    raise FloatingPointError(f"imitation round {r}: the teacher "
                                             f"{settings.teacher!r} gave a non-finite action "
                                             f"at {options.get('flight')}")
                obs_chunks.append(O)
                lab_chunks.append(L)
                (ret_t if by_teacher else ret_s).append(ret)
                steps += len(O)
                designs += 1
                if bar is not None:
                    bar.update(1)
            raw = np.concatenate(obs_chunks)
            Y = np.concatenate(lab_chunks)
            if r == 0 and vecnorm is not None:
                vecnorm.obs_rms.mean = raw.mean(axis=0)
                vecnorm.obs_rms.var = raw.var(axis=0)
                vecnorm.obs_rms.count = float(len(raw))
            if r == 0 and settings.clamp_schedule:
                clamp = _schedule_clamp(vecnorm, raw, env.unwrapped.observation_structure)
            X = raw if vecnorm is None else vecnorm.normalize_obs(raw.astype(np.float32))
            mse = _fit(policy, X, Y, settings.epochs_first if r == 0 else settings.epochs,
                       settings.learning_rate, settings.batch_size, gen)
            row = {"round": r, "episodes": n_ep, "beta": beta, "samples": int(len(Y)),
                   "env_steps": steps, "fit_mse": mse, "label_var": float(Y.var()),
                   "student_return": float(np.mean(ret_s)) if ret_s else None,
                   "teacher_return": float(np.mean(ret_t)) if ret_t else None,
                   "wall_s": time.perf_counter() - tr}
            if evaluate is not None:
                row["eval_return"] = float(evaluate())
            rounds.append(row)
    finally:
        if bar is not None:
            bar.close()
        env.close()
    return ImitationReport(settings.as_dict(), rounds, steps, designs,
                           time.perf_counter() - t0, clamp)


def _schedule_clamp(vecnorm, raw: np.ndarray, structure: Mapping[str, slice]
                    ) -> dict[str, Any]:
    """Set ``vecnorm``'s clamp to the range of the :data:`SCHEDULE_BLOCKS` in ``raw``."""
    if not hasattr(vecnorm, "set_clamp"):
        raise ValueError("imitation clamp_schedule needs the policy's observation "
                         "normalisation (normalize: true) as a ScheduleClampVecNormalize")
    lo = np.full(raw.shape[1], -np.inf)
    hi = np.full(raw.shape[1], np.inf)
    idx = np.concatenate([np.arange(structure[b].start, structure[b].stop)
                          for b in SCHEDULE_BLOCKS])
    lo[idx] = raw[:, idx].min(axis=0)
    hi[idx] = raw[:, idx].max(axis=0)
    vecnorm.set_clamp(lo, hi)
    return {"indices": idx.tolist(), "lo": lo[idx].tolist(), "hi": hi[idx].tolist()}


def curve_points(report: Mapping[str, Any]) -> tuple[list[int], list[float]]:
    """(env steps, eval return) of the rounds that were evaluated."""
    rows = [r for r in report.get("rounds", []) if r.get("eval_return") is not None]
    return [int(r["env_steps"]) for r in rows], [float(r["eval_return"]) for r in rows]

