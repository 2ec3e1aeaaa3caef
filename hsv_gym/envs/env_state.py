"""Exact, versioned snapshots of one pitch-env member (``get_state`` / ``set_state``).

A :class:`PitchState` is everything that decides what one member (the single env, or
member i of the native vector env) does next, copied out of the batched
:class:`~hsv_gym.envs.core.PitchCore`:

* ``sim``/``sim_int``: every field of the simulator arenas (thermal POD coordinates,
  modal and fuselage coordinates at both time levels, actuator, past loads, the held
  Δt_AT refresh, flight condition, step counter, temperature-maxima anchors, ...), one
  entry per field of :data:`hsv_gym.dynamics.layout.STATE_FIELDS` /
  :data:`~hsv_gym.dynamics.layout.STATE_INT_FIELDS`: the names come from the layout
  tables, so a field added there is captured without touching this module;
* ``env``: every field of the env arena (:data:`~hsv_gym.envs.mdp.ENV_FIELDS`:
  reference schedule, start equilibrium, previous action, reward accumulators);
* ``member``: the core's other per-member rows (:attr:`PitchCore.MEMBER_ROWS`: the output
  row the ``info`` dict is read from, the raw and the returned observation, the start
  modal state) and ``scenario`` its per-member episode objects
  (:attr:`PitchCore.MEMBER_ITEMS`: flight, reference schedule, disturbance);
* the member's random generator (bit-generator name and state), its seed, the episode's
  elapsed control steps and whether it ended (a pending autoreset).

The reset caches (pre-heated thermal states and start states by flight) are not part of
a state: they only hold values that a reset recomputes bitwise the same
(tests/test_env_state.py restores into a fresh env, whose caches are empty, across
episode ends). Neither is the render trace (it restarts at the restored point), nor a
``TimeLimit`` wrapper's counter (use ``env.unwrapped`` or a vector env).

Restoring checks, before touching anything, that the state was taken from the same env
class, configuration (:func:`hsv_gym.config.config_hash`), ROM (a hash of the packed
operators the compiled step reads), env settings and format version, and that every
arena field has the shape of this env's layout; any difference raises
:class:`StateMismatchError` naming what differs.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from hsv_gym.config import config_hash
from hsv_gym.dynamics import layout as L
from hsv_gym.envs import mdp as M
from hsv_gym.envs.core import operators_fingerprint

if TYPE_CHECKING:
    from hsv_gym.envs.core import PitchCore

__all__ = ["PitchState", "StateMismatchError", "STATE_FORMAT_VERSION", "capture", "restore",
           "operators_fingerprint", "fingerprint_distance", "FINGERPRINT_TOL"]

#: bumped whenever the meaning of a stored field changes (a state of another format is
#: refused, never reinterpreted). 2: the force-summation interface loads —
#: ``r_n``/``r_nm1`` hold past aerodynamic resultants, ``Fwz`` added; ``g_n``, ``gtau``,
#: ``dT``, ``wqs``, ``cqs`` gone
#: 3: the env arena's reward sums are one ``stats`` field and the member rows are named
#: ``out``/``raw`` (the MDP table of hsv_gym.envs.mdp)
STATE_FORMAT_VERSION = 3

#: env-arena fields whose length is the schedule capacity (padding: +inf / last level)
_CAPACITY_PAD = {"ref_t": "inf", "ref_v": "last"}


class StateMismatchError(ValueError):
    """A :class:`PitchState` that does not belong to this env (the message names what
    differs: format version, env class, config, ROM, settings or a field's shape)."""


@dataclass(frozen=True, eq=False)
class PitchState:
    """Complete state of one pitch-env member (see the module doc). Picklable; the arrays
    are private copies (read-only), so a state never changes after it was taken."""

    format_version: int
    env_class: str
    env_id: str | None
    config_name: str
    config_hash: str
    rom_id: str
    settings: tuple[tuple[str, str], ...]
    sim: dict[str, np.ndarray]
    sim_int: dict[str, np.ndarray]
    env: dict[str, np.ndarray]
    member: dict[str, np.ndarray]
    scenario: dict[str, Any]
    rng_bit_generator: str | None
    rng_state: dict[str, Any] | None
    rng_seed: int | None
    elapsed_steps: int
    needs_reset: bool

    @property
    def time_s(self) -> float:
        """Episode time of the state [s] (the output row's ``time_s``)."""
        return float(self.member["out"][M.O_TIME])

    def same_as(self, other: PitchState) -> bool:
        """Bitwise equality of every array and every metadata item."""
        if not isinstance(other, PitchState):
            return False
        return all(_equal(getattr(self, f.name), getattr(other, f.name))
                   for f in dataclasses.fields(self))

    def __repr__(self) -> str:
        return (f"PitchState({self.env_class.rsplit('.', 1)[-1]}, config={self.config_name!r}"
                f" [{self.config_hash}], t={self.time_s:g} s, "
                f"elapsed_steps={self.elapsed_steps}, format v{self.format_version})")


def _equal(a: Any, b: Any) -> bool:
    """Recursive equality; arrays bitwise (dtype, shape and bytes)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)
                and a.shape == b.shape and a.dtype == b.dtype
                and np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes())
    if isinstance(a, dict):
        return (isinstance(b, dict) and a.keys() == b.keys()
                and all(_equal(a[k], b[k]) for k in a))
    if isinstance(a, tuple | list):
        return (type(a) is type(b) and len(a) == len(b)
                and all(_equal(x, y) for x, y in zip(a, b)))
    return bool(a == b)


def _frozen(x: np.ndarray) -> np.ndarray:
    y = np.array(x, copy=True)
    y.setflags(write=False)
    return y


def _class_name(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


#: largest :func:`fingerprint_distance` of two builds of the same ROM (measured between
#: the 1- and 2-thread builds of the test ROM: 6.4e-8; kriging weights, the worst-conditioned
#: operator, differ by 5e-7 of their largest entry)
FINGERPRINT_TOL = 1e-5


def fingerprint_distance(a: Mapping[str, Any], b: Mapping[str, Any]) -> float:
    """max |a − b| over the chunks of two :func:`rom_fingerprint` results; inf when the
    layouts differ."""
    if a.get("layout") != b.get("layout") or len(a["chunks"]) != len(b["chunks"]):
        return float("inf")
    return float(np.max(np.abs(np.asarray(a["chunks"]) - np.asarray(b["chunks"]))))


def _arena_fields(layout: L.Layout, arena: np.ndarray, i: int) -> dict[str, np.ndarray]:
    row = arena[i]
    return {name: _frozen(layout.view(row, name)) for name in layout.names}


def _env_fields(core: PitchCore, i: int) -> dict[str, np.ndarray]:
    """The env-arena fields of member i, the schedule fields cut to the member's own
    schedule (K switch times, K + 1 levels; ``Kr``/``Kr1`` of the layout table), so a
    state does not depend on the capacity the env's arena has grown to."""
    lay = core.env_layout
    assert lay is not None
    k = max(int(np.isfinite(lay.view(core.env_arena[i], "ref_t")).sum()), 1)
    own = L.Layout(M.ENV_FIELDS, {"Kr": k, "Kr1": k + 1, "ns": L.N_SUBSTEP_STATS})
    out = {}
    for name in lay.names:
        v = lay.view(core.env_arena[i], name)
        shape = own.shapes[name]
        out[name] = _frozen(v[tuple(slice(0, n) for n in shape)] if shape else v)
    return out


def capture(core: PitchCore, i: int, *, env_class: type, env_id: str | None,
            rng: np.random.Generator | None, rng_seed: int | None, elapsed_steps: int,
            needs_reset: bool) -> PitchState:
    """The :class:`PitchState` of member ``i`` of ``core`` (copies)."""
    i = _member(core, i)
    st = core.sim.state
    member = {name: _frozen(getattr(core, name)[i]) for name in core.MEMBER_ROWS}
    scenario = {name: getattr(core, name)[i] for name in core.MEMBER_ITEMS}
    cfg = core.s.cfg
    return PitchState(
        format_version=STATE_FORMAT_VERSION, env_class=_class_name(env_class), env_id=env_id,
        config_name=str(getattr(cfg, "name", "")), config_hash=config_hash(cfg),
        rom_id=core.rom_identity(), settings=core.settings_fingerprint(),
        sim=_arena_fields(st.layout, st.X, i), sim_int=_arena_fields(st.int_layout, st.XI, i),
        env=_env_fields(core, i), member=member, scenario=scenario,
        rng_bit_generator=None if rng is None else type(rng.bit_generator).__name__,
        rng_state=None if rng is None else dict(copy.deepcopy(rng.bit_generator.state)),
        rng_seed=None if rng_seed is None else int(rng_seed),
        elapsed_steps=int(elapsed_steps), needs_reset=bool(needs_reset))


def _member(core: PitchCore, i: int) -> int:
    if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 0 <= i < core.n:
        raise IndexError(f"member index {i!r} out of range [0, {core.n})")
    return int(i)


def check_compatible(core: PitchCore, state: Any, env_class: type) -> None:
    """Raise :class:`StateMismatchError` unless ``state`` can be restored into ``core``."""
    if not isinstance(state, PitchState):
        raise TypeError(f"set_state expects a PitchState (from get_state), got "
                        f"{type(state).__name__}")
    diffs: list[str] = []
    if state.format_version != STATE_FORMAT_VERSION:
        diffs.append(f"format version {state.format_version} (state) vs "
                     f"{STATE_FORMAT_VERSION} (this hsv_gym)")
    name = _class_name(env_class)
    if state.env_class != name:
        diffs.append(f"env class {state.env_class} (state) vs {name} (this env)")
    cfg = core.s.cfg
    h = config_hash(cfg)
    if state.config_hash != h:
        diffs.append(f"config {state.config_name!r} hash {state.config_hash} (state) vs "
                     f"{getattr(cfg, 'name', '')!r} hash {h} (this env)")
    rid = core.rom_identity()
    if state.rom_id != rid:
        diffs.append(f"ROM operators {state.rom_id} (state) vs {rid} (this env)")
    mine, theirs = dict(core.settings_fingerprint()), dict(state.settings)
    for k in sorted(set(mine) | set(theirs)):
        if mine.get(k) != theirs.get(k):
            diffs.append(f"setting {k} = {theirs.get(k, '<absent>')} (state) vs "
                         f"{mine.get(k, '<absent>')} (this env)")
    if diffs:
        raise StateMismatchError("cannot restore this state into this env: "
                                 + "; ".join(diffs))
    st = core.sim.state
    _check_fields("simulator field", st.layout, state.sim)
    _check_fields("simulator int field", st.int_layout, state.sim_int)
    assert core.env_layout is not None
    _check_fields("env field", core.env_layout, state.env, variable=set(_CAPACITY_PAD))
    for k in core.MEMBER_ROWS:
        want = getattr(core, k).shape[1:]
        got = state.member.get(k)
        if got is None or got.shape != want:
            raise StateMismatchError(f"cannot restore this state: member row {k} has shape "
                                     f"{None if got is None else got.shape}, this env "
                                     f"{want}")
    missing = set(core.MEMBER_ITEMS) - set(state.scenario)
    if missing:
        raise StateMismatchError(f"cannot restore this state: no {sorted(missing)}")


def _check_fields(what: str, layout: L.Layout, values: Mapping[str, np.ndarray],
                  variable: frozenset[str] | set[str] = frozenset()) -> None:
    names, have = set(layout.names), set(values)
    if names != have:
        raise StateMismatchError(
            f"cannot restore this state: {what}s differ (missing in the state: "
            f"{sorted(names - have)}; unknown to this env: {sorted(have - names)})")
    for n in layout.names:
        want, got = layout.shapes[n], values[n].shape
        if n in variable:
            if len(want) != len(got):
                raise StateMismatchError(f"cannot restore this state: {what} {n} has "
                                         f"shape {got}, this env {want}")
        elif want != got:
            raise StateMismatchError(f"cannot restore this state: {what} {n} has shape "
                                     f"{got}, this env {want}")


def restore(core: PitchCore, i: int, state: PitchState, env_class: type
            ) -> np.random.Generator | None:
    """Write ``state`` into member ``i`` of ``core`` (after :func:`check_compatible`);
    returns a new generator in the stored bit-generator state (None if none was stored)."""
    i = _member(core, i)
    check_compatible(core, state, env_class)
    rng = make_rng(state)
    st = core.sim.state
    for layout, arena, values in ((st.layout, st.X, state.sim),
                                  (st.int_layout, st.XI, state.sim_int)):
        row = arena[i]
        for n in layout.names:
            layout.view(row, n)[...] = values[n]
    core.write_env_row(i, state.env)
    for k in core.MEMBER_ROWS:
        getattr(core, k)[i] = state.member[k]
    for k in core.MEMBER_ITEMS:
        getattr(core, k)[i] = state.scenario[k]
    if i == 0 and core.trace is not None:  # the render trace restarts here
        core.trace.clear()
        core.record_trace()
    return rng


def make_rng(state: PitchState) -> np.random.Generator | None:
    """A new generator in the state's bit-generator state (None if none was stored)."""
    if state.rng_state is None:
        return None
    cls = getattr(np.random, str(state.rng_bit_generator), None)
    if not (isinstance(cls, type) and issubclass(cls, np.random.BitGenerator)):
        raise StateMismatchError(f"cannot restore this state: unknown bit generator "
                                 f"{state.rng_bit_generator!r}")
    bg = cls()
    bg.state = copy.deepcopy(state.rng_state)
    return np.random.Generator(bg)
