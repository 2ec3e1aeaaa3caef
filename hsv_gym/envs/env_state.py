"""Exact, versioned snapshots of one pitch-env member (``get_state`` / ``set_state``).

A :class:`PitchState` is everything that decides what one member (the single env, or
member i of the native vector env) does next, copied out of the batched
:class:`~hsv_gym.envs.pitch_base.PitchCore`:

* ``sim``/``sim_int``: every field of the simulator arenas (thermal POD coordinates,
  modal and fuselage coordinates at both time levels, actuator, past loads, the held
  Δt_AT refresh, flight condition, step counter, temperature-maxima anchors, ...), one
  entry per field of :data:`hsv_gym.dynamics.layout.STATE_FIELDS` /
  :data:`~hsv_gym.dynamics.layout.STATE_INT_FIELDS`: the names come from the layout
  tables, so a field added there is captured without touching this module;
* ``env``: every field of the env arena (:data:`~hsv_gym.dynamics.layout.ENV_FIELDS`:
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
import hashlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from hsv_gym.config import config_hash
from hsv_gym.dynamics import layout as L

if TYPE_CHECKING:
    from hsv_gym.envs.pitch_base import PitchCore

__all__ = ["PitchState", "StateMismatchError", "STATE_FORMAT_VERSION", "capture", "restore",
           "rom_identity", "rom_fingerprint", "operators_fingerprint", "fingerprint_distance",
           "FINGERPRINT_TOL",
           "settings_fingerprint"]

#: bumped whenever the meaning of a stored field changes (a state of another format is
#: refused, never reinterpreted). 2: the force-summation interface loads —
#: ``r_n``/``r_nm1`` hold past aerodynamic resultants, ``Fwz`` added; ``g_n``, ``gtau``,
#: ``dT``, ``wqs``, ``cqs`` gone
STATE_FORMAT_VERSION = 2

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
        return float(self.member["_O"][L.O_TIME])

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


def rom_identity(core: PitchCore) -> str:
    """SHA-256 (16 hex chars) of the packed immutable operators the compiled step reads
    (ROM, panel sample, fuselage and CS model all end up there): equal identities mean
    the same dynamics bitwise. Computed once per core."""
    rid = getattr(core, "_rom_id", None)
    if rid is None:
        o = core.sim.operators
        h = hashlib.sha256()
        for a in (o.W, o.WI):
            h.update(str(a.shape).encode())
            h.update(np.ascontiguousarray(a).tobytes())
        rid = h.hexdigest()[:16]
        core._rom_id = rid
    return rid


#: contiguous chunks of the operator arena W summarised by :func:`rom_fingerprint`
FINGERPRINT_CHUNKS = 64
#: largest :func:`fingerprint_distance` of two builds of the same ROM (measured between
#: the 1- and 2-thread builds of the test ROM: 6.4e-8; kriging weights, the worst-conditioned
#: operator, differ by 5e-7 of their largest entry)
FINGERPRINT_TOL = 1e-5


def rom_fingerprint(core: PitchCore) -> dict[str, Any]:
    """A round-off-tolerant identity of the operators the compiled step reads, for
    artifacts that outlive a ROM build (shipped policies): ``layout`` — SHA-256 of the
    integer arena WI (dimensions and offsets, exact) and W's length; ``chunks`` — the
    entries of W compressed to a_i = asinh(W_i / τ) (τ = 1e-12 max|W|: the sign and the
    logarithm of the magnitude, so a stiffness of 1e7 and a mode-shape entry of 0.1 weigh
    alike and relative round-off stays round-off), cut into :data:`FINGERPRINT_CHUNKS`
    contiguous chunks, each projected on a fixed pseudo-random vector r and divided by
    its Σ|r_i a_i|; values in [-1, 1].

    :func:`rom_identity` (bitwise) changes with any round-off, e.g. a ROM rebuilt with
    another BLAS thread count; this one changes by ~1e-8 then and by O(0.1) when an
    operator really differs (another basis sign, panel sample or model). Computed once
    per core."""
    fp = getattr(core, "_rom_fp", None)
    if fp is None:
        o = core.sim.operators
        fp = core._rom_fp = operators_fingerprint(o.W, o.WI)
    return fp


def operators_fingerprint(W: np.ndarray, WI: np.ndarray) -> dict[str, Any]:
    """:func:`rom_fingerprint` of the packed operator arenas ``W`` (float) and ``WI``
    (integer)."""
    wi = np.ascontiguousarray(WI)
    h = hashlib.sha256(str((wi.shape, np.asarray(W).shape)).encode() + wi.tobytes())
    w = np.nan_to_num(np.asarray(W, dtype=float).ravel(), posinf=0.0, neginf=0.0)
    tau = 1e-12 * float(np.max(np.abs(w))) if w.size else 1.0
    w = np.arcsinh(w / (tau if tau > 0 else 1.0))
    r = np.random.default_rng(0).standard_normal(w.size)
    chunks = []
    for part_w, part_r in zip(np.array_split(w, FINGERPRINT_CHUNKS),
                              np.array_split(r, FINGERPRINT_CHUNKS), strict=True):
        rw = part_r * part_w
        den = float(np.abs(rw).sum())
        chunks.append(float(rw.sum() / den) if den > 0 else 0.0)
    return {"layout": h.hexdigest()[:16], "chunks": chunks}


def fingerprint_distance(a: Mapping[str, Any], b: Mapping[str, Any]) -> float:
    """max |a − b| over the chunks of two :func:`rom_fingerprint` results; inf when the
    layouts differ."""
    if a.get("layout") != b.get("layout") or len(a["chunks"]) != len(b["chunks"]):
        return float("inf")
    return float(np.max(np.abs(np.asarray(a["chunks"]) - np.asarray(b["chunks"]))))


def settings_fingerprint(core: PitchCore) -> tuple[tuple[str, str], ...]:
    """The env settings other than the configuration (covered by its hash), as
    ``(name, repr)`` pairs (every field of :class:`~hsv_gym.envs.pitch_base.PitchSettings`)."""
    s = core.s
    return tuple((f.name, repr(getattr(s, f.name))) for f in dataclasses.fields(s)
                 if f.name != "cfg")


def _arena_fields(layout: L.Layout, arena: np.ndarray, i: int) -> dict[str, np.ndarray]:
    row = arena[i]
    return {name: _frozen(layout.view(row, name)) for name in layout.names}


def _env_fields(core: PitchCore, i: int) -> dict[str, np.ndarray]:
    """The env-arena fields of member i, the schedule fields cut to the member's own
    schedule (K switch times, K + 1 levels; ``Kr``/``Kr1`` of the layout table), so a
    state does not depend on the capacity the env's arena has grown to."""
    lay = core._env_layout
    k = max(int(np.isfinite(lay.view(core._E[i], "ref_t")).sum()), 1)
    own = L.Layout(L.ENV_FIELDS, {"Kr": k, "Kr1": k + 1})
    out = {}
    for name in lay.names:
        v = lay.view(core._E[i], name)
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
        rom_id=rom_identity(core), settings=settings_fingerprint(core),
        sim=_arena_fields(st.layout, st.X, i), sim_int=_arena_fields(st.int_layout, st.XI, i),
        env=_env_fields(core, i), member=member, scenario=scenario,
        rng_bit_generator=None if rng is None else type(rng.bit_generator).__name__,
        rng_state=None if rng is None else copy.deepcopy(rng.bit_generator.state),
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
    rid = rom_identity(core)
    if state.rom_id != rid:
        diffs.append(f"ROM operators {state.rom_id} (state) vs {rid} (this env)")
    mine, theirs = dict(settings_fingerprint(core)), dict(state.settings)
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
    _check_fields("env field", core._env_layout, state.env, variable=set(_CAPACITY_PAD))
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
                  variable: set[str] = frozenset()) -> None:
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
    _restore_env_row(core, i, state.env)
    for k in core.MEMBER_ROWS:
        getattr(core, k)[i] = state.member[k]
    for k in core.MEMBER_ITEMS:
        getattr(core, k)[i] = state.scenario[k]
    if i == 0 and core.trace is not None:  # the render trace restarts here
        core.trace.clear()
        core._record_trace()
    return rng


def _restore_env_row(core: PitchCore, i: int, values: Mapping[str, np.ndarray]) -> None:
    """Env-arena row i from ``values``; a schedule longer than this env's capacity grows
    the arena, a shorter one is padded as the env pads (+inf times, last level)."""
    need = values["ref_t"].shape[0]
    if need > core._env_layout.shapes["ref_t"][0]:
        core._alloc_env(need)
    lay = core._env_layout
    row = core._E[i]
    for n in lay.names:
        dst, src = lay.view(row, n), values[n]
        if n in _CAPACITY_PAD and dst.shape != src.shape:
            dst[...] = np.inf if _CAPACITY_PAD[n] == "inf" else src[-1]
            dst[:src.shape[0]] = src
        else:
            dst[...] = src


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
