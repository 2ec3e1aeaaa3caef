"""Lossless, pickle-free (de)serialisation of this package's artifacts to a dict of arrays.

:func:`to_arrays` walks an object tree and returns ``{name: numpy array}``: every numpy
array (and numpy scalar) of the tree becomes one entry, stored bit for bit, and the
structure around them becomes a JSON description in the 0-d unicode entry
:data:`TREE_KEY`. :func:`from_arrays` rebuilds the tree from that dict. The dict can be
written with ``numpy.savez`` and read back with ``numpy.load(..., allow_pickle=False)``
(see :mod:`hsv_gym.cache`); nothing in it is ever executed.

What can be in the tree
-----------------------
* ``None``, ``bool``, ``int``, ``float``, ``complex``, ``str``, members of ``hsv_gym`` enums;
* numpy arrays of any non-object dtype (C or Fortran order is kept), numpy scalars,
  scipy CSR/CSC sparse matrices and arrays;
* ``list``, ``tuple`` and ``dict`` (keys of any supported type, insertion order kept);
* instances of dataclasses defined in ``hsv_gym`` — every ``dataclasses.fields`` entry is
  stored, except fields declared with ``metadata={SKIP: True}`` (derived data such as a
  lazily rebuilt full-order model), which are restored to their default; ``__init__`` and
  ``__post_init__`` are not run on load, the fields are set as they were;
* pydantic models defined in ``hsv_gym`` (stored as their JSON dump, re-validated on load);
* other instances of classes defined in ``hsv_gym`` that keep their state in ``__dict__``
  (stored and restored as that dict, ``__init__`` not run).

The walk is generic: a field added to a dataclass of the tree is stored without any
change here, and a value of an unsupported type (a function, a third-party object, an
object array) raises :class:`TypeError` naming its path at :func:`to_arrays` time, not at
load time. The same array object reached twice is stored once and restored as one object
(aliasing is kept). Classes are resolved on load only inside the ``hsv_gym`` package
(module names ``hsv_gym`` or ``hsv_gym.*``, never ``__main__``, class defined in that
module), so a description can name no other code.

Example
-------
>>> import numpy as np
>>> from hsv_gym.serialize import from_arrays, to_arrays
>>> arrays = to_arrays({"phi": np.eye(2), "n": 3})
>>> sorted(arrays)
['__tree__', 'phi']
>>> from_arrays(arrays)["n"]
3
"""

from __future__ import annotations

import dataclasses
import enum
import importlib
import json
import re
from typing import Any

import numpy as np

__all__ = ["TREE_KEY", "TREE_FORMAT", "SKIP", "to_arrays", "from_arrays"]

#: name of the entry holding the JSON description of the tree
TREE_KEY = "__tree__"
#: version of the description; :func:`from_arrays` refuses any other
TREE_FORMAT = 1
#: dataclass field metadata key: ``field(metadata={SKIP: True})`` is not serialised
SKIP = "hsv_gym_serialize_skip"

_PACKAGE = "hsv_gym"
_MODULE_RE = re.compile(r"^hsv_gym(\.[A-Za-z_][A-Za-z0-9_]*)*$")
_QUAL_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


def _is_pydantic_model(obj: Any) -> bool:
    try:
        from pydantic import BaseModel
    except ImportError:  # pragma: no cover - pydantic is a dependency
        return False
    return isinstance(obj, BaseModel)


def _sparse_kind(obj: Any) -> tuple[str, str] | None:
    """(``"csr"``/``"csc"``, ``"matrix"``/``"array"``) of a scipy CSR/CSC matrix, else None."""
    import scipy.sparse as sp

    for cls, fmt, kind in ((sp.csr_matrix, "csr", "matrix"), (sp.csc_matrix, "csc", "matrix"),
                           (sp.csr_array, "csr", "array"), (sp.csc_array, "csc", "array")):
        if type(obj) is cls:
            return fmt, kind
    return None


def _class_name(cls: type, path: str) -> str:
    mod = cls.__module__
    if not _MODULE_RE.match(mod) or mod.endswith("__main__") or "<locals>" in cls.__qualname__:
        raise TypeError(f"{path}: instances of {mod}.{cls.__qualname__} cannot be serialised "
                        f"(only classes defined at module level in the {_PACKAGE} package)")
    return f"{mod}:{cls.__qualname__}"


def _resolve(name: Any) -> type:
    """The class named ``module:qualname`` — only inside the package (see module doc)."""
    if not isinstance(name, str) or name.count(":") != 1:
        raise ValueError(f"bad class reference {name!r} in the serialised tree")
    mod, qual = name.split(":")
    if not _MODULE_RE.match(mod) or mod.endswith("__main__") or not _QUAL_RE.match(qual):
        raise ValueError(f"class reference {name!r} is outside the {_PACKAGE} package")
    obj: Any = importlib.import_module(mod)
    for part in qual.split("."):
        obj = getattr(obj, part, None)
    if not isinstance(obj, type) or obj.__module__ != mod:
        raise ValueError(f"class reference {name!r} does not name a class of {mod}")
    return obj


class _Encoder:
    def __init__(self) -> None:
        self.arrays: dict[str, np.ndarray] = {}
        self._seen: dict[int, tuple[str, np.ndarray]] = {}

    def _array(self, arr: np.ndarray, path: str) -> str:
        hit = self._seen.get(id(arr))
        if hit is not None and hit[1] is arr:
            return hit[0]
        if arr.dtype.hasobject:
            raise TypeError(f"{path}: array of dtype {arr.dtype} (object arrays would need "
                            "pickle)")
        key = path
        n = 1
        while key in self.arrays or key == TREE_KEY:
            n += 1
            key = f"{path}~{n}"
        self.arrays[key] = arr
        self._seen[id(arr)] = (key, arr)  # keep ``arr`` referenced: ids stay unique
        return key

    def encode(self, obj: Any, path: str) -> Any:
        if obj is None or isinstance(obj, (bool, str)):
            return obj
        if isinstance(obj, int) and type(obj) is int:
            return obj
        if type(obj) is float:
            return obj
        if type(obj) is complex:
            return {"t": "complex", "v": [obj.real, obj.imag]}
        if isinstance(obj, np.ndarray):
            if type(obj) is not np.ndarray:
                raise TypeError(f"{path}: numpy array subclass {type(obj).__name__}")
            return {"t": "array", "k": self._array(obj, path)}
        if isinstance(obj, np.generic):
            return {"t": "scalar", "k": self._array(np.asarray(obj), path)}
        if type(obj) is list:
            return {"t": "list", "v": [self.encode(v, f"{path}.{i}") for i, v in enumerate(obj)]}
        if type(obj) is tuple:
            return {"t": "tuple", "v": [self.encode(v, f"{path}.{i}") for i, v in enumerate(obj)]}
        if type(obj) is dict:
            items = []
            for i, (k, v) in enumerate(obj.items()):
                label = k if isinstance(k, str) and _QUAL_RE.match(k) else str(i)
                items.append([self.encode(k, f"{path}.{i}#key"), self.encode(v, f"{path}.{label}")])
            return {"t": "dict", "v": items}
        if isinstance(obj, enum.Enum):
            return {"t": "enum", "c": _class_name(type(obj), path), "v": obj.name}
        if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
            cname = _class_name(type(obj), path)
            fields = {f.name: self.encode(getattr(obj, f.name), f"{path}.{f.name}")
                      for f in dataclasses.fields(obj) if not f.metadata.get(SKIP, False)}
            return {"t": "dataclass", "c": cname, "f": fields}
        sparse = _sparse_kind(obj)
        if sparse is not None:
            fmt, kind = sparse
            parts = {n: self.encode(getattr(obj, n), f"{path}.{n}")
                     for n in ("data", "indices", "indptr")}
            return {"t": "sparse", "fmt": fmt, "kind": kind, "shape": list(obj.shape), **parts}
        if _is_pydantic_model(obj):
            cname = _class_name(type(obj), path)
            return {"t": "model", "c": cname, "v": obj.model_dump(mode="json")}
        if hasattr(obj, "__dict__") and not isinstance(obj, type) and not callable(obj):
            cname = _class_name(type(obj), path)
            state = {}
            for k, v in vars(obj).items():
                state[k] = self.encode(v, f"{path}.{k}")
            return {"t": "object", "c": cname, "d": state}
        raise TypeError(f"{path}: values of type {type(obj).__module__}."
                        f"{type(obj).__qualname__} cannot be serialised")


def to_arrays(obj: Any, root: str = "root") -> dict[str, np.ndarray]:
    """``obj`` (see the module doc for what it may contain) as ``{name: array}``: one entry
    per distinct numpy array or scalar (named by its path below ``root``, e.g.
    ``root.basis.Phi``), plus the JSON description under :data:`TREE_KEY`. The arrays are
    the tree's own objects (not copies). Raises :class:`TypeError` naming the path of an
    unsupported value."""
    enc = _Encoder()
    tree = enc.encode(obj, root)
    out = dict(enc.arrays)
    doc = {"format": TREE_FORMAT, "tree": tree}
    out[TREE_KEY] = np.array(json.dumps(doc, allow_nan=True, separators=(",", ":")))
    return out


class _Decoder:
    def __init__(self, arrays: dict[str, np.ndarray]) -> None:
        self.arrays = arrays
        self.used: set[str] = set()

    def _get(self, key: Any) -> np.ndarray:
        if not isinstance(key, str) or key not in self.arrays or key == TREE_KEY:
            raise ValueError(f"serialised tree refers to a missing array {key!r}")
        self.used.add(key)
        return self.arrays[key]

    def decode(self, node: Any) -> Any:
        if node is None or isinstance(node, (bool, int, float, str)):
            return node
        if not isinstance(node, dict) or "t" not in node:
            raise ValueError(f"malformed node {str(node)[:80]!r} in the serialised tree")
        t = node["t"]
        if t == "array":
            return self._get(node["k"])
        if t == "scalar":
            arr = self._get(node["k"])
            if arr.ndim != 0:
                raise ValueError(f"scalar {node['k']!r} stored with shape {arr.shape}")
            return arr[()]
        if t == "complex":
            re_, im = node["v"]
            return complex(float(re_), float(im))
        if t == "list":
            return [self.decode(v) for v in node["v"]]
        if t == "tuple":
            return tuple(self.decode(v) for v in node["v"])
        if t == "dict":
            return {self.decode(k): self.decode(v) for k, v in node["v"]}
        if t == "sparse":
            import scipy.sparse as sp

            fmt, kind = node["fmt"], node["kind"]
            if fmt not in ("csr", "csc") or kind not in ("matrix", "array"):
                raise ValueError(f"unknown sparse format {fmt!r}/{kind!r}")
            build = getattr(sp, f"{fmt}_{kind}")
            parts = tuple(self.decode(node[n]) for n in ("data", "indices", "indptr"))
            mat = build(parts, shape=tuple(int(n) for n in node["shape"]))
            # the constructor may narrow the index dtype: keep the stored arrays exactly
            mat.data, mat.indices, mat.indptr = parts
            return mat
        cls = _resolve(node.get("c"))
        if t == "enum":
            if not issubclass(cls, enum.Enum):
                raise ValueError(f"{node['c']} is not an Enum")
            return cls[node["v"]]
        if t == "dataclass":
            if not dataclasses.is_dataclass(cls):
                raise ValueError(f"{node['c']} is not a dataclass")
            stored = node["f"]
            obj = object.__new__(cls)
            for f in dataclasses.fields(cls):
                if f.name in stored:
                    value = self.decode(stored[f.name])
                elif not f.metadata.get(SKIP, False):
                    raise ValueError(f"{node['c']}: field {f.name!r} missing from the "
                                     "serialised tree (built by another version?)")
                elif f.default is not dataclasses.MISSING:
                    value = f.default
                elif f.default_factory is not dataclasses.MISSING:
                    value = f.default_factory()
                else:
                    value = None
                object.__setattr__(obj, f.name, value)
            unknown = set(stored) - {f.name for f in dataclasses.fields(cls)}
            if unknown:
                raise ValueError(f"{node['c']}: unknown fields {sorted(unknown)} in the "
                                 "serialised tree (built by another version?)")
            return obj
        if t == "model":
            if not hasattr(cls, "model_validate"):
                raise ValueError(f"{node['c']} is not a pydantic model")
            return cls.model_validate(node["v"])
        if t == "object":
            if dataclasses.is_dataclass(cls) or hasattr(cls, "model_validate"):
                raise ValueError(f"{node['c']} stored as a plain object")
            obj = object.__new__(cls)
            obj.__dict__.update({k: self.decode(v) for k, v in node["d"].items()})
            return obj
        raise ValueError(f"unknown node type {t!r} in the serialised tree")


def from_arrays(arrays: dict[str, np.ndarray]) -> Any:
    """Rebuild the tree stored by :func:`to_arrays` (the arrays are used as given, not
    copied). Raises :class:`ValueError` when the description is missing, of another
    :data:`TREE_FORMAT`, malformed, names a class outside the package, or does not match
    the arrays (an array missing or left over)."""
    if TREE_KEY not in arrays:
        raise ValueError(f"no {TREE_KEY!r} entry: not a serialised tree")
    raw = np.asarray(arrays[TREE_KEY])
    if raw.ndim != 0 or raw.dtype.kind != "U":
        raise ValueError(f"{TREE_KEY!r} entry is not a 0-d unicode array")
    try:
        doc = json.loads(str(raw[()]))
    except json.JSONDecodeError as err:
        raise ValueError(f"{TREE_KEY!r} entry is not JSON ({err})") from None
    if not isinstance(doc, dict) or doc.get("format") != TREE_FORMAT:
        fmt = doc.get("format") if isinstance(doc, dict) else None
        raise ValueError(f"serialised tree format {fmt!r}, expected {TREE_FORMAT}")
    dec = _Decoder(arrays)
    obj = dec.decode(doc.get("tree"))
    extra = set(arrays) - dec.used - {TREE_KEY}
    if extra:
        raise ValueError(f"arrays not referenced by the serialised tree: {sorted(extra)[:5]}")
    return obj
