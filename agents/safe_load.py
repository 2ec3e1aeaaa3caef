"""Loading policy files without running code from them.

Two of the files an SB3 run leaves are pickles in effect: ``model.zip``'s ``data`` entry
holds cloudpickled objects (the policy class, the spaces, the schedules, ``policy_kwargs``)
that SB3's ``load`` unpickles, and ``vecnormalize.pkl`` is a plain pickle. Either can run
any code when loaded. This module reads both without that:

* :func:`load_sb3_model` reads the zip's ``data`` JSON itself and hands SB3 a replacement
  for every pickled entry (``custom_objects``), built from the readable fields SB3
  writes beside each one: the policy class is the algorithm's own MLP policy (its module
  and methods must match the entry), the spaces are ``Box``es rebuilt from their dtype,
  shape and bounds, ``policy_kwargs`` are the JSON values plus activation / optimiser /
  feature-extractor classes named in an allowlist (:data:`SAFE_CLASSES`), schedules and
  buffer classes (not used to act) are constants / ``None``. SB3 then never unpickles;
  the weights (``*.pth``) it loads with ``torch.load(weights_only=True)``. An entry of any
  other kind is refused (:class:`UnsafePolicyFile`), naming it.
* :func:`load_vecnormalize` unpickles with a restricted unpickler that resolves only the
  globals a ``VecNormalize`` pickle holds (:data:`VECNORMALIZE_GLOBALS`: the class and
  hsv_gym's own subclass of it, its ``RunningMeanStd``, gymnasium's ``Box``, numpy arrays,
  dtypes and random generators);
  anything else (``os.system``, ``builtins.eval``, ...) is refused before it is called.

``trust_pickle=True`` (``hsv-gym evaluate --trust-pickle``) uses SB3's and pickle's own
loaders instead: for a file from a source you trust whose entries the safe path does not
know. The trust model is documented in ``docs/development/security.md``.
"""

from __future__ import annotations

import io
import json
import os
import pickle
import re
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["UnsafePolicyFile", "load_sb3_model", "load_vecnormalize", "safe_custom_objects",
           "SAFE_CLASSES", "VECNORMALIZE_GLOBALS", "MAX_FILE_BYTES"]

#: largest policy file read [bytes] (the shipped model.zip files are ~200 kB)
MAX_FILE_BYTES = 256 << 20

#: classes a ``policy_kwargs`` entry may name (SB3 writes them as ``"<class '...'>"``)
SAFE_CLASSES: frozenset[tuple[str, str]] = frozenset(
    [("torch.nn.modules.activation", n) for n in
     ("Tanh", "ReLU", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus", "Mish",
      "SELU", "CELU", "Hardtanh")]
    + [("torch.optim.adam", "Adam"), ("torch.optim.adamw", "AdamW"),
       ("torch.optim.rmsprop", "RMSprop"), ("torch.optim.sgd", "SGD")]
    + [("stable_baselines3.common.torch_layers", n) for n in
       ("FlattenExtractor", "MlpExtractor")]
    + [("torch.nn.modules.rnn", "LSTM")])

#: the globals a VecNormalize pickle may resolve (module, name)
VECNORMALIZE_GLOBALS: frozenset[tuple[str, str]] = frozenset([
    ("stable_baselines3.common.vec_env.vec_normalize", "VecNormalize"),
    # hsv_gym's own subclass (the scheduled-clamp learners of the benchmark)
    ("hsv_gym_agents.train", "ScheduleClampVecNormalize"),
    ("stable_baselines3.common.running_mean_std", "RunningMeanStd"),
    ("gymnasium.spaces.box", "Box"),
    ("numpy", "dtype"), ("numpy", "ndarray"),
    ("numpy._core.multiarray", "_reconstruct"), ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "scalar"), ("numpy.core.multiarray", "scalar"),
    ("numpy.random._pickle", "__generator_ctor"),
    ("numpy.random._pickle", "__bit_generator_ctor"),
    ("numpy.random._pcg64", "PCG64"),
    ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
    ("numpy.random.bit_generator", "SeedSequence"),
    ("collections", "OrderedDict"),
])

_CLASS_RE = re.compile(r"^<class '([A-Za-z_][\w.]*)\.([A-Za-z_]\w*)'>$")
_VAL_RE = re.compile(r"val=([-+0-9.eE]+|inf|-inf|nan)\)")


class UnsafePolicyFile(ValueError):
    """A policy file the safe loaders will not read: the message names the file and the
    entry, and says how to load it if its source is trusted (``--trust-pickle``)."""


def _read(path: Path, what: str) -> bytes:
    from hsv_gym.fileio import read_bounded

    return read_bounded(path, what=what, max_bytes=MAX_FILE_BYTES, error=UnsafePolicyFile)


# ---------------------------------------------------------------------------- VecNormalize
class _VecNormalizeUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in VECNORMALIZE_GLOBALS:
            return super().find_class(module, name)
        raise UnsafePolicyFile(f"refers to {module}.{name}, which a VecNormalize file "
                               "never holds")


def load_vecnormalize(path: str | os.PathLike, *, trust_pickle: bool = False) -> Any:
    """The ``VecNormalize`` saved in ``path`` (SB3's ``vecnormalize.pkl``), read by the
    restricted unpickler (module doc) unless ``trust_pickle``. Raises
    :class:`UnsafePolicyFile` for a file that refers to anything else."""
    from stable_baselines3.common.vec_env import VecNormalize

    p = Path(path)
    data = _read(p, "VecNormalize file")
    if trust_pickle:
        obj = pickle.loads(data)
    else:
        try:
            obj = _VecNormalizeUnpickler(io.BytesIO(data)).load()
        except UnsafePolicyFile as err:
            raise UnsafePolicyFile(f"{p} {err}: refused (nothing in it was run); load it "
                                   "with --trust-pickle only if you trust its source"
                                   ) from None
        except Exception as err:  # noqa: BLE001 - a damaged or foreign file
            raise UnsafePolicyFile(f"{p}: not a VecNormalize file ({type(err).__name__}: "
                                   f"{err})") from None
    if not isinstance(obj, VecNormalize):
        raise UnsafePolicyFile(f"{p} holds a {type(obj).__name__}, not a VecNormalize")
    return obj


# ---------------------------------------------------------------------------- SB3 zip
def _safe_class(text: Any, where: str) -> Any:
    import importlib

    m = _CLASS_RE.match(text) if isinstance(text, str) else None
    if m is None or (m.group(1), m.group(2)) not in SAFE_CLASSES:
        raise UnsafePolicyFile(f"{where} = {text!r} is not one of the classes the safe "
                               "loader knows")
    return getattr(importlib.import_module(m.group(1)), m.group(2))


def _readable(entry: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in entry.items() if k not in (":type:", ":serialized:")}


def _policy_kwargs(entry: Mapping[str, Any], where: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in _readable(entry).items():
        out[k] = _safe_class(v, f"{where}[{k!r}]") if (
            isinstance(v, str) and v.startswith("<class ")) else v
    return out


def _array(text: Any, shape: tuple[int, ...], dtype: np.dtype, where: str) -> np.ndarray:
    if not isinstance(text, str) or "..." in text:
        raise UnsafePolicyFile(f"{where} = {str(text)[:60]!r}: bounds not readable")
    vals = np.array([float(x) for x in text.replace("[", " ").replace("]", " ").split()],
                    dtype=np.float64)
    if vals.size == 1:
        vals = np.full(shape, vals[0])
    if vals.size != int(np.prod(shape)):
        raise UnsafePolicyFile(f"{where}: {vals.size} bounds for shape {shape}")
    return vals.reshape(shape).astype(dtype)


def _box(entry: Mapping[str, Any], where: str) -> Any:
    from gymnasium.spaces import Box

    if entry.get(":type:") != "<class 'gymnasium.spaces.box.Box'>":
        raise UnsafePolicyFile(f"{where} is a {entry.get(':type:')}, not a gymnasium Box")
    r = _readable(entry)
    shape = tuple(int(n) for n in r.get("_shape", ()))
    dtype = np.dtype(str(r.get("dtype", "float32")))
    def bound(name: str) -> Any:  # str(ndarray) of the bound, or its repr (a scalar)
        vals = [r.get(name), r.get(f"{name}_repr")]
        return next((v for v in vals if isinstance(v, str)), None)

    low = _array(bound("low"), shape, dtype, f"{where}.low")
    high = _array(bound("high"), shape, dtype, f"{where}.high")
    return Box(low=low, high=high, shape=shape, dtype=dtype)


def _policy_class(entry: Mapping[str, Any], algo_cls: Any, where: str) -> Any:
    """The algorithm's MLP policy class, when the entry's module and methods are its."""
    aliases = getattr(algo_cls, "policy_aliases", {})
    for alias in ("MlpPolicy", "MlpLstmPolicy"):
        pol = aliases.get(alias)
        if pol is None:
            continue
        r = _readable(entry)
        methods = {k for k, v in r.items() if isinstance(v, str) and v.startswith(
            "<function ")}
        own = {k for k, v in vars(pol).items() if callable(v)}
        if r.get("__module__") == pol.__module__ and methods and methods <= own:
            return pol
    raise UnsafePolicyFile(f"{where}: a policy class from {entry.get('__module__')!r} that "
                           f"is not {algo_cls.__name__}'s MLP policy")


def safe_custom_objects(data: Mapping[str, Any], algo_cls: Any, source: str = "model"
                        ) -> dict[str, Any]:
    """A replacement for every pickled entry of an SB3 ``data`` document (module doc), so
    that ``algo_cls.load(..., custom_objects=...)`` unpickles nothing."""
    out: dict[str, Any] = {}
    for key, entry in data.items():
        if not (isinstance(entry, dict) and ":serialized:" in entry):
            continue
        where = f"{source}: entry {key!r}"
        typ = str(entry.get(":type:", ""))
        if key == "policy_class":
            out[key] = _policy_class(entry, algo_cls, where)
        elif key in ("observation_space", "action_space"):
            out[key] = _box(entry, where)
        elif key == "policy_kwargs":
            out[key] = _policy_kwargs(entry, where)
        elif (key.endswith("_buffer_class") or key.startswith("_last_")
              or key in ("action_noise", "ep_info_buffer", "ep_success_buffer")):
            out[key] = None  # training-time state (last observations, episode buffers,
            # buffer classes, exploration noise): not used to act
        elif key == "train_freq":
            out[key] = 1  # off-policy training frequency: not used to act
        elif key == "target_entropy":  # entropy tuning target (SAC, TQC): not used to
            out[key] = None  # act; set to SB3's default -dim(action) below
        elif "Schedule" in typ or "function" in typ or key in ("lr_schedule", "clip_range",
                                                                "clip_range_vf"):
            m = _VAL_RE.search(str(entry.get("value_schedule", "")))
            out[key] = float(m.group(1)) if m else 0.0  # used in training only
        else:
            raise UnsafePolicyFile(f"{where} ({typ}) is a pickled object the safe loader "
                                   "does not know: refused (nothing in it was run); load "
                                   "the model with --trust-pickle only if you trust its "
                                   "source")
    if "target_entropy" in out:
        space = out.get("action_space")
        out["target_entropy"] = -float(np.prod(space.shape)) if space is not None else -1.0
    return out


def load_sb3_model(path: str | os.PathLike, algo_cls: Any, *, trust_pickle: bool = False
                   ) -> Any:
    """``algo_cls.load(path)`` on the CPU without unpickling the zip's ``data`` entries
    (module doc), unless ``trust_pickle``."""
    p = Path(path)
    if trust_pickle:
        return algo_cls.load(p, device="cpu")
    raw = _read(p, "model file")
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            info = z.getinfo("data")
            if info.file_size > 16 << 20:
                raise UnsafePolicyFile(f"{p}: its data entry is {info.file_size:,} bytes")
            data = json.loads(z.read("data"))
    except (zipfile.BadZipFile, KeyError, ValueError) as err:
        if isinstance(err, UnsafePolicyFile):
            raise
        raise ValueError(f"{p} is not an SB3 model file ({type(err).__name__}: {err})"
                         ) from None
    if not isinstance(data, dict):
        raise ValueError(f"{p}: its data entry is not a JSON object")
    custom = safe_custom_objects(data, algo_cls, str(p))
    return algo_cls.load(io.BytesIO(raw), device="cpu", custom_objects=custom)
