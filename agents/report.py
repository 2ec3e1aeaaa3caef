"""Evaluation report: ``metrics.json``, ``report.md`` (controllers as rows) and PNG plots.

Only this module writes files; :mod:`hsv_gym_agents.evaluate` returns arrays. Matplotlib is
imported lazily with the non-interactive Agg backend.

Targets checked in the report (see the project brief):

* the best learned policy (highest mean return among the SB3 policies) reduces the
  normalised M_y oscillation RMS by ≥ 50 % vs the open-loop step (paired mean ratio over
  the scenarios ≤ 0.5), with δ tracking RMSE ≤ 1.1 × the ZVD shaper's;
* aim: a better combined score than ZVD. The combined score is the env return (the same
  weighted sum of moment oscillation, tracking and command-rate penalties the agents are
  trained on; higher is better).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_report", "check_targets", "markdown_table"]

_COLUMNS = [
    ("rms_moment_norm", "M_y osc. RMS / M_step", "{:.2f}"),
    ("rms_ratio_vs_open_loop", "RMS ratio vs open loop", "{:.3f}"),
    ("peak_moment_norm", "peak \\|ΔM_y\\| / M_step", "{:.1f}"),
    ("tracking_rmse_deg", "δ tracking RMSE [°]", "{:.3f}"),
    ("settling_time_s", "settling [s]", "{:.3f}"),
    ("cmd_rate_rms_deg_s", "cmd rate RMS [°/s]", "{:.1f}"),
    ("delta_rate_max_deg_s", "max \\|δ̇\\| [°/s]", "{:.1f}"),
    ("max_temperature_k", "max T [K]", "{:.0f}"),
    ("return", "return (score)", "{:.2f}"),
]


def _fmt_ci(d: Mapping[str, Any], fmt: str) -> str:
    m = d.get("mean", float("nan"))
    lo, hi = d.get("ci_low", float("nan")), d.get("ci_high", float("nan"))
    if m is None or not np.isfinite(m):
        return "–"
    s = fmt.format(m)
    if lo is not None and hi is not None and np.isfinite(lo) and np.isfinite(hi):
        s += f" [{fmt.format(lo)}, {fmt.format(hi)}]"
    return s


def markdown_table(agg: Mapping[str, Mapping[str, Any]], order: Sequence[str] | None = None
                   ) -> str:
    names = list(order or agg)
    head = "| controller | " + " | ".join(c[1] for c in _COLUMNS) + " | terminated |"
    sep = "|" + "---|" * (len(_COLUMNS) + 2)
    rows = [head, sep]
    for n in names:
        a = agg[n]
        cells = [_fmt_ci(a.get(k, {}), f) for k, _, f in _COLUMNS]
        rows.append(f"| {n} | " + " | ".join(cells)
                    + f" | {a.get('terminations', 0)}/{a.get('episodes', 0)} |")
    return "\n".join(rows)


def check_targets(agg: Mapping[str, Mapping[str, Any]], learned: Sequence[str],
                  zvd: str = "zvd") -> dict[str, Any]:
    """Evaluate the brief's targets (module doc) on the aggregates."""
    out: dict[str, Any] = {"learned": list(learned)}
    if not learned or zvd not in agg or "open_loop" not in agg:
        out["status"] = "not evaluated (needs a learned policy, open_loop and zvd rows)"
        return out
    best = max(learned, key=lambda n: agg[n]["return"]["mean"])
    ratio = agg[best]["rms_ratio_vs_open_loop"]["mean"]
    trk, trk_zvd = agg[best]["tracking_rmse_deg"]["mean"], agg[zvd]["tracking_rmse_deg"]["mean"]
    ret, ret_zvd = agg[best]["return"]["mean"], agg[zvd]["return"]["mean"]
    out.update({
        "best_learned": best,
        "rms_reduction_vs_open_loop": 1.0 - ratio,
        "rms_target_met": bool(ratio <= 0.5),
        "tracking_rmse_deg": trk, "tracking_rmse_zvd_deg": trk_zvd,
        "tracking_target_met": bool(trk <= 1.1 * trk_zvd),
        "return": ret, "return_zvd": ret_zvd,
        "beats_zvd_combined": bool(ret > ret_zvd),
    })
    out["status"] = "met" if out["rms_target_met"] and out["tracking_target_met"] else "not met"
    return out


def _jsonable(x: Any) -> Any:
    from hsv_gym.jsonutil import to_jsonable

    return to_jsonable(x)


def _plot_histories(path: Path, results, scenario: str, order: Sequence[str]) -> bool:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rs = {r.controller: r for r in results if r.scenario == scenario}
    if not rs:
        return False
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for n in order:
        r = rs.get(n)
        if r is None:
            continue
        tr = r.traces
        if "t_sub" in tr and tr["t_sub"].size:
            ax1.plot(tr["t_sub"], tr["dM_sub"] / 1e3, lw=0.8, label=n)
            ax2.plot(tr["t_sub"], np.degrees(tr["delta_sub"]), lw=1.0, label=n)
        else:
            ax1.plot(tr["t"], tr["dM"] / 1e3, lw=0.8, label=n)
            ax2.plot(tr["t"], np.degrees(tr["delta"]), lw=1.0, label=n)
    any_r = next(iter(rs.values()))
    ax2.step(any_r.traces["t"], np.degrees(any_r.traces["delta_ref"]), "k--", lw=0.8,
             where="pre", label="δ_ref")
    ax1.set_ylabel("M_y − M_y,qs [kN·m]")
    ax2.set_ylabel("δ [deg]")
    ax2.set_xlabel("t [s]")
    ax1.set_title(f"scenario {scenario}: pitching-moment oscillation and deflection")
    ax1.legend(ncol=4, fontsize=8)
    ax2.legend(ncol=4, fontsize=8)
    ax1.grid(alpha=0.3)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def _plot_spectra(path: Path, results, scenario: str, order: Sequence[str]) -> bool:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rs = {r.controller: r for r in results if r.scenario == scenario}
    if not rs:
        return False
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for n in order:
        r = rs.get(n)
        if r is None:
            continue
        tr = r.traces
        x = tr.get("dM_sub")
        dt = float(tr["t_sub"][1] - tr["t_sub"][0]) if x is not None and x.size > 1 else None
        if x is None or dt is None:
            x, dt = tr["dM"], float(tr["t"][1] - tr["t"][0])
        w = np.hanning(x.size)
        X = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2 / w.sum()
        f = np.fft.rfftfreq(x.size, dt)
        ax.semilogy(f, np.maximum(X / 1e3, 1e-6), lw=0.9, label=n)
    ax.set_xlim(0, 150)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|ΔM_y| amplitude [kN·m]")
    ax.set_title(f"scenario {scenario}: spectrum of M_y − M_y,qs (1 kHz sub-steps, Hann)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(ncol=4, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def write_report(out_dir: str | Path, results, agg: Mapping[str, Any],
                 m_steps: Mapping[str, float], *, meta: Mapping[str, Any],
                 learned: Sequence[str] = (), scenarios: Sequence = (),
                 controllers: Mapping[str, Any] | None = None,
                 plot_scenarios: Sequence[str] | None = None) -> dict[str, Path]:
    """Write metrics.json, report.md and the plots; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    order = list(agg)
    targets = check_targets(agg, learned)
    descr = {}
    for n, c in (controllers or {}).items():
        if hasattr(c, "describe"):
            try:
                descr[n] = c.describe()
            except Exception as err:  # describe is informative only
                descr[n] = {"error": str(err)}
    doc = {
        "meta": dict(meta),
        "scenarios": [s.as_dict() for s in scenarios],
        "static_moment_step_nm": dict(m_steps),
        "aggregate": agg,
        "targets": targets,
        "controllers": descr,
        "episodes": [{"controller": r.controller, "scenario": r.scenario, **r.metrics}
                     for r in results],
    }
    paths = {"metrics": out / "metrics.json", "report": out / "report.md"}
    paths["metrics"].write_text(json.dumps(_jsonable(doc), indent=2))
    figs = []
    names = plot_scenarios or ([s.name for s in scenarios][:1]
                               + [s.name for s in scenarios if "heldout_reference" in s.tags][:1])
    for sc in names:
        p1, p2 = out / f"history_{sc}.png", out / f"spectrum_{sc}.png"
        if _plot_histories(p1, results, sc, order):
            figs.append(p1)
        if _plot_spectra(p2, results, sc, order):
            figs.append(p2)
    for i, p in enumerate(figs):
        paths[f"figure{i}"] = p
    lines = [f"# hsv_gym evaluation: {meta.get('env_id', '')}", ""]
    lines.append(f"Scenario set **{meta.get('scenario_set', '?')}** ({len(scenarios)} "
                 f"episodes per controller), config `{meta.get('config', '?')}` "
                 f"(hash `{meta.get('config_hash', '?')}`)"
                 + (f", pre-heat override {meta['preheat_override_s']} s"
                    if meta.get("preheat_override_s") else "") + ". Deterministic actions.")
    if meta.get("training"):
        lines += ["", "Training: " + ", ".join(f"{k} = {v}" for k, v in meta["training"].items())]
    lines += ["", "Mean over scenarios [95 % t-interval]. M_step = static moment step of the "
              "scenario (max |M_qs(t) − M_qs(0)| under the open-loop command); RMS and "
              "tracking over all 1 ms sub-steps; RMS ratio = paired per-scenario ratio to "
              "the open-loop step. Score = env return (higher is better).", "",
              markdown_table(agg, order), ""]
    lines += ["## Targets", ""]
    if targets.get("status", "").startswith("not evaluated"):
        lines.append(targets["status"])
    else:
        lines += [
            f"* best learned policy: `{targets['best_learned']}`",
            f"* M_y oscillation RMS reduction vs open loop: "
            f"{100 * targets['rms_reduction_vs_open_loop']:.1f} % (target ≥ 50 %: "
            f"{'met' if targets['rms_target_met'] else 'not met'})",
            f"* δ tracking RMSE {targets['tracking_rmse_deg']:.3f}° vs ZVD "
            f"{targets['tracking_rmse_zvd_deg']:.3f}° (target ≤ +10 %: "
            f"{'met' if targets['tracking_target_met'] else 'not met'})",
            f"* combined score (return) {targets['return']:.2f} vs ZVD "
            f"{targets['return_zvd']:.2f} (aim: beat ZVD: "
            f"{'yes' if targets['beats_zvd_combined'] else 'no'})",
        ]
    lines += ["", "## Per-scenario normalised M_y RMS", ""]
    scen_names = [s.name for s in scenarios]
    lines.append("| scenario | M_step [N·m] | " + " | ".join(order) + " |")
    lines.append("|" + "---|" * (len(order) + 2))
    table = {(r.controller, r.scenario): r.metrics for r in results}
    for sc in scen_names:
        cells = []
        for n in order:
            m = table.get((n, sc))
            v = None if m is None else m["rms_moment_norm"]
            cells.append("–" if v is None or not math.isfinite(v) else f"{v:.2f}"
                         + (" (T)" if m and m["terminated"] else ""))
        lines.append(f"| {sc} | {m_steps.get(sc, float('nan')):.0f} | " + " | ".join(cells)
                     + " |")
    if figs:
        lines += ["", "## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figs]
    paths["report"].write_text("\n".join(lines) + "\n")
    return paths
