"""``hsv-gym info``: versions, shipped config presets, cache contents.

Versions are read from the installed distributions' metadata (``importlib.metadata``),
so the command does not import torch or SB3 and answers in well under a second.
"""

from __future__ import annotations

import argparse
import platform
import sys
from importlib import metadata
from typing import Any

from hsv_gym.cli import add_command, add_json_option, command_names, print_json

#: Distribution names reported by ``info`` (distribution name -> label).
DEPENDENCIES = {
    "numpy": "numpy",
    "scipy": "scipy",
    "torch": "torch",
    "gymnasium": "gymnasium",
    "stable-baselines3": "stable_baselines3",
    "pydantic": "pydantic",
    "PyYAML": "pyyaml",
    "matplotlib": "matplotlib",
    "scikit-learn": "scikit_learn",
    "ambiance": "ambiance",
}


def register(subparsers: Any) -> None:
    p = add_command(subparsers, "info", run,
                    help="versions, config presets and cached artifacts",
                    description="Show the hsv_gym version, Python and key dependency "
                                "versions, the shipped configuration presets and what the "
                                "artifact cache holds.")
    add_json_option(p)


def _dist_version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _presets() -> list[dict[str, Any]]:
    from hsv_gym.config import CONFIG_DIR, ConfigError, config_hash, load_config

    out = []
    for path in sorted(CONFIG_DIR.glob("*.yaml")):
        entry: dict[str, Any] = {"name": path.stem, "path": str(path)}
        try:
            cfg = load_config(path)
            entry.update(valid=True, config_hash=config_hash(cfg),
                         mesh=[cfg.mesh.n_chord, cfg.mesh.n_span, cfg.mesh.n_web])
        except ConfigError as err:
            entry.update(valid=False, error=str(err).splitlines()[0])
        out.append(entry)
    return out


def collect_info() -> dict[str, Any]:
    """Everything ``hsv-gym info`` reports, as a JSON-ready dict."""
    from hsv_gym._version import __version__
    from hsv_gym.cache import CACHE_ENV_VAR, cache_dir, list_artifacts
    from hsv_gym.config import CONFIG_DIR

    root = cache_dir()
    arts = list_artifacts(root)
    return {
        "hsv_gym": __version__,
        "python": platform.python_version(),
        "python_executable": sys.executable,
        "platform": platform.platform(),
        "versions": {label: _dist_version(dist) for dist, label in DEPENDENCIES.items()},
        "config_dir": str(CONFIG_DIR),
        "config_dir_exists": CONFIG_DIR.is_dir(),
        "presets": _presets(),
        "commands": command_names(),
        "cache": {
            "dir": str(root),
            "env_var": CACHE_ENV_VAR,
            "exists": root.is_dir(),
            "n_artifacts": len(arts),
            "total_bytes": sum(a.size_bytes for a in arts),
            "artifacts": [{"name": a.name, "size_bytes": a.size_bytes} for a in arts],
        },
    }


def _size(n: int) -> str:
    size = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if size < 1024 or unit == "GiB":
            return f"{size:.0f} {unit}" if unit == "B" else f"{size:.1f} {unit}"
        size /= 1024
    return f"{n} B"  # pragma: no cover


def run(args: argparse.Namespace) -> int:
    info = collect_info()
    if args.json:
        print_json(info)
        return 0
    print(f"hsv_gym {info['hsv_gym']}  (Python {info['python']}, {info['platform']})")
    print("dependencies:")
    for label, ver in info["versions"].items():
        print(f"  {label:<18} {ver or 'not installed'}")
    print(f"config presets in {info['config_dir']}:")
    if not info["presets"]:
        print("  (none found)")
    for p in info["presets"]:
        state = f"hash {p['config_hash']}, mesh {p['mesh']}" if p["valid"] else p["error"]
        print(f"  {p['name']:<18} {state}")
    print(f"commands: {', '.join(info['commands'])}")
    c = info["cache"]
    where = "" if c["exists"] else " (not created yet)"
    print(f"cache: {c['dir']}{where}  [override with ${c['env_var']}]")
    if c["artifacts"]:
        for a in c["artifacts"]:
            print(f"  {a['name']:<50} {_size(a['size_bytes']):>10}")
        print(f"  {c['n_artifacts']} artifact(s), {_size(c['total_bytes'])} in total")
    else:
        print("  no cached artifacts")
    return 0
