"""Environment pages: one per registered id, generated from the env class docstring.

The class docstring is the manual (Gymnasium's fixed sections: Description, Action
Space, Observation Space, Rewards, Starting State, Episode End, Arguments, Version
History); this script converts its reST markup (:mod:`rst2md`) and puts in front of it
what only running the env can show: the spaces of a made env, a rendered frame and the
time history of a short rollout. The rollout runs on the coarse *test* config (seconds,
in the build's temporary ROM cache, see ``hooks.py``) with the open-loop baseline of
``hsv_gym_agents.baselines`` (the paper's command: the action follows the reference).
"""

from __future__ import annotations

import importlib
import inspect
import io
import re
import sys
import warnings
from pathlib import Path
from typing import Any

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).resolve().parent))
from rst2md import convert  # noqa: E402

#: the config every executed page uses (never the paper ROM: ~10 minutes to build)
CONFIG = "test"
SEED = 0


def slug(cls: type) -> str:
    """``CoupledPitchEnv`` → ``coupled-pitch`` (the page's file name)."""
    name = cls.__name__.removesuffix("Env")
    return re.sub(r"(?<!^)(?=[A-Z])", "-", name).lower()


def resolver(module: Any):
    """Full dotted name of a role target as seen from ``module`` (its imports)."""

    def resolve(name: str) -> str:
        obj = vars(module)[name]
        if inspect.ismodule(obj):
            return obj.__name__
        return f"{obj.__module__}.{obj.__qualname__}"

    return resolve


def load(entry_point: str) -> type:
    mod, _, attr = entry_point.partition(":")
    return getattr(importlib.import_module(mod), attr)


def rollout(env_id: str) -> dict[str, Any]:
    """One default episode on the test config under the open-loop baseline."""
    import gymnasium as gym
    import numpy as np

    from hsv_gym.materials import MaterialRangeWarning
    from hsv_gym_agents.baselines import make_baseline

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MaterialRangeWarning)
        env = gym.make(env_id, config=CONFIG, render_mode="rgb_array")
        obs, info = env.reset(seed=SEED)
    ctrl = make_baseline("open_loop")
    ctrl.reset(env.unwrapped)
    keys = ("time_s", "moment_y_nm", "moment_qs_nm", "delta_rad", "delta_ref_rad",
            "fuselage_z_m")
    hist: dict[str, list[float]] = {k: [info[k]] for k in keys}
    ret, steps, done = 0.0, 0, False
    while not done:
        action, _ = ctrl.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += float(reward)
        steps += 1
        done = terminated or truncated
        for k in keys:
            hist[k].append(info[k])
    frame = env.render()
    out = {"return": ret, "steps": steps, "frame": frame, "end": info["termination_reason"],
           "action_space": env.action_space, "observation_space": env.observation_space,
           "spring_fuselage": env.unwrapped.settings.fuselage == "spring",
           **{k: np.asarray(v) for k, v in hist.items()}}
    env.close()
    return out


def png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return buf.getvalue()


def history_figure(r: dict[str, Any], spring_fuselage: bool) -> bytes:
    import numpy as np
    from matplotlib.figure import Figure

    n = 3 if spring_fuselage else 2
    fig = Figure(figsize=(8, 1.9 * n + 0.6), layout="constrained")
    ax = fig.subplots(n, 1, sharex=True)
    t = r["time_s"]
    ax[0].plot(t, r["moment_y_nm"] * 1e-3, label=r"$M_y^{W/B}$")
    ax[0].plot(t, r["moment_qs_nm"] * 1e-3, "--", label=r"$M_y^{qs}$ (CS static)")
    ax[0].set_ylabel("moment [kN·m]")
    ax[1].plot(t, np.degrees(r["delta_rad"]), label=r"$\delta$")
    ax[1].plot(t, np.degrees(r["delta_ref_rad"]), "--", label=r"$\delta_{ref}$")
    ax[1].set_ylabel("deflection [deg]")
    if spring_fuselage:
        ax[2].plot(t, r["fuselage_z_m"] * 1e3, label="fuselage z")
        ax[2].set_ylabel("z [mm]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=8)
    ax[-1].set_xlabel("t [s] (control instants)")
    return png(fig)


def frame_png(frame: Any) -> bytes:
    from matplotlib.figure import Figure

    h, w = frame.shape[:2]
    fig = Figure(figsize=(w / 100, h / 100))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.imshow(frame)
    ax.set_axis_off()
    return png(fig)


def page(env_id: str, spec: Any, cls: type, r: dict[str, Any]) -> str:
    module = sys.modules[cls.__module__]
    summary = convert((module.__doc__ or "").strip().splitlines()[0])
    name = slug(cls)
    obs = r["observation_space"]
    rows = [("Id", f"`{env_id}`"),
            ("Class", f"[`{cls.__name__}`][{cls.__module__}.{cls.__qualname__}]")]
    if isinstance(spec.vector_entry_point, str):
        vec = spec.vector_entry_point.replace(":", ".")
        rows.append(("Native vector env", f"[`{vec.rsplit('.', 1)[-1]}`][{vec}]"))
    rows += [
        ("Make", f'`gymnasium.make("{env_id}")`'),
        ("Action space", f"`{r['action_space']}`"),
        ("Observation space", f"`Box({obs.low.min():g}…{obs.high.max():g}, {obs.shape}, "
                              f"{obs.dtype})` on the test config"),
    ]
    table = "\n".join(["| property | value |", "|---|---|",
                       *(f"| {k} | {v} |" for k, v in rows)])
    end = r["end"] or "truncation"
    doc = convert(inspect.cleandoc(cls.__doc__ or ""), resolver(module))
    return f"""# {env_id.split("/", 1)[1]}

{summary}

{table}

![Rendered frame]({name}-frame.png)

![Time history]({name}-history.png)

*Generated by the docs build* (`docs/_gen/gen_envs.py`): one default episode on the
coarse `test` config (`gymnasium.make("{env_id}", config="test")`,
`reset(seed={SEED})`) under the open-loop baseline (`make_baseline("open_loop")`: the
action follows the reference): {r['steps']} steps, return {r['return']:.2f}, ended by
{end}. First the frame `render()` returns at the end (`render_mode="rgb_array"`), then
the time history at the control instants: $M_y^{{W/B}}$ against its quasi-static value, δ
against δ_ref{" and the fuselage z" if r["spring_fuselage"] else ""}. The paper-config
reference returns are in *Rewards* below.

{doc}
"""


def main() -> None:
    import gymnasium as gym

    from hsv_gym.envs import ENV_IDS

    for env_id in ENV_IDS:
        spec = gym.spec(env_id)
        cls = load(spec.entry_point)
        name = slug(cls)
        r = rollout(env_id)
        with mkdocs_gen_files.open(f"environments/{name}-frame.png", "wb") as fh:
            fh.write(frame_png(r["frame"]))
        with mkdocs_gen_files.open(f"environments/{name}-history.png", "wb") as fh:
            fh.write(history_figure(r, r["spring_fuselage"]))
        with mkdocs_gen_files.open(f"environments/{name}.md", "w") as fh:
            fh.write(page(env_id, spec, cls, r))


main()
