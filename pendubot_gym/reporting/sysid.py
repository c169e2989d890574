"""The identification report: markdown tables and PNG figures.

:func:`write_report` takes what :mod:`scripts/identify.py <pendubot_gym.sysid.workflow>` computed
(the identified models, the compared ones, held-out rollout errors and torque residuals per
split and torque input) and writes ``report.md`` with its figures beside it:

* ``friction_<input>.png``: per joint, the friction torque the data imply (recorded torque minus
  the identified rigid body's, in velocity bins: mean and spread) with the friction curves of
  the identified and the compared models;
* ``rollout_<input>.png``: held-out RMS angle error against the horizon, per split and model;
* ``residuals_<input>.png``: held-out torque residual RMS per joint, per split and model.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.friction import atan_law_torque, friction_torque
from pendubot_gym.dynamics.model_file import ModelFile
from pendubot_gym.reporting.figures import pyplot, save
from pendubot_gym.reporting.tables import Column, format_value, markdown_table
from pendubot_gym.sysid.derivatives import Smoothed, smooth
from pendubot_gym.sysid.workflow import StudyOutcome

__all__ = ["binned_friction", "write_report", "write_study_report"]

_JOINTS = ("shoulder (actuated)", "elbow")
_BASE_COLUMNS = ("base parameter", "value", Column("std", "std (block bootstrap of the least-squares stage)",
                                                   lambda v: format_value(v, 6, "f")))


def binned_friction(model: ModelFile, smoothed: Sequence[Smoothed], torque: str, bins: int = 41,
                    edge: float = 0.05) -> list[dict[str, np.ndarray]]:
    """Per joint: velocity bin centres, and the mean, standard deviation and count of the
    friction torque implied by the data in each bin: the recorded torque (filtered, delayed by the
    model's actuation delay) minus the model's frictionless inverse dynamics (N m)."""
    p = model.model_vector()
    p_rigid = p.copy()
    p_rigid[5:17] = 0.0
    v_all, f_all = [], []
    for s in smoothed:
        keep = (s.t >= s.t[0] + edge) & (s.t <= s.t[-1] - edge)
        x = np.column_stack([s.q, s.dq])[keep]
        rigid = kernel.inverse_dynamics_batch(x, s.ddq[keep], p_rigid)
        f_all.append(s.torque(torque, model.replay_delay)[keep] - rigid)
        v_all.append(s.dq[keep])
    v, f = np.vstack(v_all), np.vstack(f_all)
    out = []
    for j in range(2):
        lim = float(np.quantile(np.abs(v[:, j]), 0.995))
        edges = np.linspace(-lim, lim, bins + 1)
        idx = np.clip(np.digitize(v[:, j], edges) - 1, 0, bins - 1)
        count = np.bincount(idx, minlength=bins)
        mean = np.bincount(idx, f[:, j], minlength=bins) / np.maximum(count, 1)
        sq = np.bincount(idx, f[:, j] ** 2, minlength=bins) / np.maximum(count, 1)
        std = np.sqrt(np.maximum(sq - mean**2, 0.0))
        ok = count >= 5
        out.append({"v": (0.5 * (edges[1:] + edges[:-1]))[ok], "mean": mean[ok], "std": std[ok], "count": count[ok]})
    return out


def _plot_friction(path: Path, binned, models: Mapping[str, ModelFile], extra: Mapping[str, Any]) -> None:
    plt = pyplot()
    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    for j, ax in enumerate(axs):
        b = binned[j]
        ax.errorbar(b["v"], b["mean"], yerr=b["std"], fmt="o", ms=3, color="0.5", lw=0.8,
                    label="data: recorded torque − identified rigid body (bin mean ± std)")
        v = np.linspace(b["v"].min(), b["v"].max(), 800)
        for name, m in models.items():
            ax.plot(v, friction_torque(v, m.friction[j], m.coulomb), lw=1.6, label=f"{name} (eq. 7, {m.coulomb})")
        for name, fn in extra.items():
            ax.plot(v, fn(v, j), "--", lw=1.2, label=name)
        ax.set_title(f"friction, {_JOINTS[j]}")
        ax.set_xlabel("joint speed (rad/s)")
        ax.set_ylabel("torque (N m)")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7, loc="upper left")
    save(fig, path, tight=True)


def _plot_rollout(path: Path, splits: Sequence[Mapping[str, Any]], torque: str) -> None:
    plt = pyplot()
    fig, axs = plt.subplots(1, len(splits), figsize=(4.2 * len(splits), 3.6), squeeze=False)
    for ax, split in zip(axs[0], splits, strict=True):
        for name, res in split["rollout"][torque].items():
            ax.plot(res["curve_t"], res["curve"], lw=1.4, label=name)
        ax.set_title(f"held out: {split['test']}", fontsize=9)
        ax.set_xlabel("horizon (s)")
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axs[0][0].set_ylabel(f"RMS angle error (rad), {torque} torque")
    axs[0][0].legend(fontsize=7)
    save(fig, path, tight=True)


def _plot_residuals(path: Path, splits: Sequence[Mapping[str, Any]], torque: str) -> None:
    plt = pyplot()
    names = list(splits[0]["residuals"][torque])
    fig, axs = plt.subplots(1, 2, figsize=(max(10.0, 2.2 * len(splits)), 4.0))
    width = 0.8 / len(names)
    labels = [textwrap.fill(s["test"], 18) for s in splits]  # split names can be long ("second halves ...")
    for j, ax in enumerate(axs):
        for i, name in enumerate(names):
            vals = [s["residuals"][torque][name][j] for s in splits]
            ax.bar(np.arange(len(splits)) + i * width, vals, width, label=name)
        ax.set_xticks(np.arange(len(splits)) + 0.4 - width / 2, labels, fontsize=7, rotation=25, ha="right",
                      rotation_mode="anchor")
        ax.set_title(f"held-out torque residual RMS, {_JOINTS[j]}", fontsize=9)
        ax.set_ylabel("N m")
        ax.set_ylim(0, 1.25 * ax.get_ylim()[1])  # room for the legend above the bars
        ax.grid(alpha=0.3, axis="y")
    axs[0].legend(fontsize=7, ncol=len(names), loc="upper center")
    save(fig, path, tight=True)


def _rollout_table(splits, torque: str, horizons, reference: str | None) -> list[str]:
    names = list(splits[0]["rollout"][torque])
    key_horizons = [h for h in (0.25, 0.5) if h in horizons] or list(horizons)
    head = "| held out | model | " + " | ".join(f"{h:g} s" for h in horizons) + " |"
    if reference:
        head += f" vs {reference} at {' / '.join(f'{h:g}' for h in key_horizons)} s |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for s in splits:
        ref = s["rollout"][torque].get(reference) if reference else None
        for name in names:
            r = s["rollout"][torque][name]
            row = f"| {s['test']} | {name} | " + " | ".join(format_value(r["rms"][h], 4, "f") for h in horizons) + " |"
            if reference:
                if name == reference or ref is None:
                    row += " |"
                else:
                    row += " " + " / ".join(f"{100 * (r['rms'][h] / ref['rms'][h] - 1):+.0f} %"
                                            for h in key_horizons) + " |"
            lines.append(row)
    return lines


def write_report(out: Path, summary: Mapping[str, Any], final: Mapping[str, Any], splits: Sequence[Mapping[str, Any]],
                 binned: Mapping[str, Any], curve_models: Mapping[str, Mapping[str, ModelFile]],
                 extra_curves: Mapping[str, Any], reference: str | None) -> Path:
    """Write ``out/report.md`` and its figures (see the module docstring); returns the path."""
    out.mkdir(parents=True, exist_ok=True)
    horizons = summary["horizons"]
    md = ["# System identification report", ""]
    recordings = [{"recording": r["name"], "samples": r["n"], "duration (s)": f"{r['duration']:.2f}",
                   "median / max period (ms)": f"{r['dt_median'] * 1e3:.2f} / {r['dt_max'] * 1e3:.2f}",
                   "max speed shoulder / elbow (rad/s)": f"{r['v_max'][0]:.1f} / {r['v_max'][1]:.1f}"}
                  for r in summary["recordings"]]
    md += [f"Command: `{summary['command']}`", "",
           "Recordings (paper coordinates after the layout's conversion):", "", markdown_table(recordings)]
    md += ["", "Method: `pendubot_gym.sysid.identify` (zero-phase filtered derivatives, inverse-dynamics least "
           "squares in "
           "the base parameters, rotor and linear friction coefficients with an outer search of the friction shapes "
           "and the actuation delay, block-bootstrap uncertainty, simulation-error refinement over replayed windows, "
           "the horizon grown by continuation, which also decides each Stribeck hump). "
           "Rollout error: windows started from the filtered state, replayed with the recorded torques on both joints; "
           "the wrapped angle error at the horizon, RMS over windows and both joints.", ""]
    for torque, fin in final.items():
        md += [f"## Identified on the training recordings ({', '.join(fin['train'])}), {torque} torque", "",
               f"Model file: `{fin['path']}` (identification {fin['seconds']:.1f} s). "
               f"Actuation delay **{fin['delay'] * 1e3:.2f} ms**.", "",
               markdown_table([{"base parameter": k, "value": f"{v:.6g}", "std": fin["std"].get(k)}
                               for k, v in fin["base"].items()], _BASE_COLUMNS)]
        md += ["", markdown_table([{"physical parameter": k, "value": f"{v:.6g}"} for k, v in fin["params"].items()])]
        friction = [{"friction eq. (7)": joint, **{f"g{i + 1}": f"{v:.4g}" for i, v in enumerate(fin["friction"][j])}}
                    for j, joint in enumerate(("actuated", "unactuated"))]
        md += ["", markdown_table(friction)]
        md += ["", "Warnings: " + ("; ".join(fin["warnings"]) if fin["warnings"] else "none"), ""]
        if fin.get("notes"):
            md += ["Physical mapping: " + "; ".join(fin["notes"]), ""]
        fig = f"friction_{torque}.png"
        _plot_friction(out / fig, binned[torque], curve_models[torque], extra_curves)
        md += [f"![friction]({fig})", "",
               f"*Friction per joint: the data's friction torque ({torque} torque minus the identified rigid body) "
               "in velocity bins against the models' friction laws.*", ""]
    if splits:
        for torque in splits[0]["rollout"]:
            md += [f"## Held-out recordings, {torque} torque", "",
                   "Each row: a model identified on the other recordings (or a given one) replayed on the held-out one "
                   f"with its {torque} torques. RMS angle error (rad) at the horizon:", ""]
            md += _rollout_table(splits, torque, horizons, reference)
            fig = f"rollout_{torque}.png"
            _plot_rollout(out / fig, splits, torque)
            md += ["", f"![rollout]({fig})", "", f"*RMS angle error against the horizon on each held-out recording, "
                   f"{torque} torque (log scale).*", "", "Held-out torque residual RMS (N m, shoulder / elbow):", "",
                   markdown_table([{"held out": s["test"], **{n: f"{v[0]:.3f} / {v[1]:.3f}"
                                                              for n, v in s["residuals"][torque].items()}}
                                   for s in splits])]
            fig = f"residuals_{torque}.png"
            _plot_residuals(out / fig, splits, torque)
            md += ["", f"![residuals]({fig})", "", f"*Held-out torque residuals ({torque} torque) per joint.*", ""]
    path = out / "report.md"
    path.write_text("\n".join(md) + "\n")
    return path


def write_study_report(out: Path, outcome: StudyOutcome) -> Path:
    """``report.md`` and its figures in ``out`` for a study of :func:`pendubot_gym.sysid.workflow.run_study`:
    friction binned from the training recordings against each final model's and the compared
    models' curves, rollout errors and torque residuals per held-out split; returns its path."""
    results, final_models, compared = outcome.results, outcome.final_models, outcome.compared
    torques = list(final_models)
    sm_all = [smooth(r, outcome.eval_cutoff) for r in outcome.train]
    binned = {t: binned_friction(final_models[t], sm_all, t) for t in torques}
    curve_models = {t: {"identified": final_models[t], **{n: m for n, m in compared.items() if np.any(m.friction)}}
                    for t in torques}
    extra = {}
    for n, m in compared.items():
        if "cf" in m.identification:
            b, cf = np.asarray(m.identification["b"], float), np.asarray(m.identification["cf"], float)
            extra[f"{n}: b v + cf atan(100 v)"] = (lambda v, j, b=b, cf=cf: atan_law_torque(v, b[j], cf[j]))
    reference = next((n for n in compared if n != outcome.baseline), None)
    return write_report(out, results, results["final"], results["splits"], binned, curve_models, extra, reference)
