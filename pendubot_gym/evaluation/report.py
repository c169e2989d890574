"""Write the comparison report: ``report.md``, ``results.json``, one CSV per table, PNG plots.

:func:`write_report` takes the dict :mod:`scripts.compare` builds (``plant``, ``config``,
``policies`` — ``{spec: protocol.summarize(...)}`` —, ``trajectories``, ``timing``, ``speedup``,
``labels``) and writes everything into one folder. The discussion sentences are generated from
the numbers only.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from pendubot_gym.evaluation.metrics import wrap
from pendubot_gym.evaluation.protocol import NOISE_CATEGORIES, ROBUSTNESS

__all__ = ["write_report", "summary_rows", "robustness_rows"]

SUMMARY_COLUMNS = [
    ("policy", "policy"),
    ("nominal_success", "nominal success"),
    ("randomized_success", "rand. friction success"),
    ("time_to_balance", "time to balance (s, median)"),
    ("swing_up_time", "swing-up time v2 (s, median)"),
    ("energy", "energy (J)"),
    ("max_torque", "max torque (N m)"),
    ("integrated_torque", "integrated torque (N m s)"),
    ("torque_cost", "torque cost"),
    ("torque_smoothness", "smoothness (N m)"),
    ("velocity_cost", "velocity cost"),
    ("limit_cycle_qa_mrad", "limit cycle qa (mrad)"),
    ("limit_cycle_qu_mrad", "limit cycle qu (mrad)"),
    ("v2_score", "v2 score (nominal)"),
    ("robustness_score", "robustness (7)"),
]


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    a = abs(v)
    if a != 0 and (a < 1e-3 or a >= 1e4):
        return f"{v:.2e}"
    return f"{v:.{digits}g}" if a < 1 else f"{v:.{digits + 1}g}"


def summary_rows(data: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for spec, s in data["policies"].items():
        cats = s["categories"]
        nom = cats.get("nominal", {})
        m = nom.get("metrics_over_successes", {})

        def mrad(key: str, m: dict = m) -> float | None:
            v = m.get(key)
            return None if v is None else 1e3 * v

        rows.append({
            "policy": spec,
            "nominal_success": nom.get("success"),
            "randomized_success": cats.get("friction_randomized", {}).get("success"),
            "time_to_balance": m.get("time_to_balance"),
            "swing_up_time": m.get("swing_up_time"),
            "energy": m.get("energy"),
            "max_torque": m.get("max_torque"),
            "integrated_torque": m.get("integrated_torque"),
            "torque_cost": m.get("torque_cost"),
            "torque_smoothness": m.get("torque_smoothness"),
            "velocity_cost": m.get("velocity_cost"),
            "limit_cycle_qa_mrad": mrad("limit_cycle_qa"),
            "limit_cycle_qu_mrad": mrad("limit_cycle_qu"),
            "v2_score": nom.get("v2_score_mean"),
            "robustness_score": s.get("robustness_score"),
        })
    return rows


def robustness_rows(data: dict[str, Any], key: str = "score") -> list[dict[str, Any]]:
    rows = []
    for spec, s in data["policies"].items():
        row: dict[str, Any] = {"policy": spec}
        for c in ROBUSTNESS:
            if c in s["categories"]:
                row[c] = s["categories"][c][key]
        if key == "score":
            row["mean (7)"] = s.get("robustness_score")
            row["mean v2 six"] = s.get("robustness_score_v2_six")
        else:
            vals = [row[c] for c in ROBUSTNESS if c in row]
            row["mean"] = float(np.mean(vals)) if vals else None
        rows.append(row)
    return rows


def _markdown(rows: list[dict[str, Any]], headers: list[tuple[str, str]] | None = None) -> str:
    if not rows:
        return "(no rows)\n"
    headers = headers or [(k, k) for k in rows[0]]
    out = ["| " + " | ".join(h for _, h in headers) + " |", "|" + "---|" * len(headers)]
    for r in rows:
        out.append("| " + " | ".join(_fmt(r.get(k)) for k, _ in headers) + " |")
    return "\n".join(out) + "\n"


def _csv(path: Path, rows: list[dict[str, Any]]) -> None:
    if not rows:
        return
    keys = list(rows[0])
    for r in rows[1:]:
        keys += [k for k in r if k not in keys]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def _level_rows(data: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for spec, s in data["policies"].items():
        for c, v in s["categories"].items():
            for lv in v["levels"]:
                rows.append({"policy": spec, "category": c, **lv})
    return rows


# -- plots ------------------------------------------------------------------------------------------


def _plot_categories(data: dict[str, Any], out: Path) -> list[tuple[str, str]]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    labels = data.get("labels", {})
    specs = list(data["policies"])
    for c in ROBUSTNESS:
        per_policy = {p: data["policies"][p]["categories"].get(c) for p in specs}
        if not any(per_policy.values()):
            continue
        subs = []
        for v in per_policy.values():
            if v:
                for lv in v["levels"]:
                    if lv["sub"] not in subs:
                        subs.append(lv["sub"])
        ncol = min(3, len(subs))
        nrow = -(-len(subs) // ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol + 2.6, 3.1 * nrow + 0.5), squeeze=False,
                                 sharey=True)
        flat = list(axes.flat)
        for ax in flat[len(subs):]:
            ax.set_visible(False)
        markers = "osD^vP*X"
        for ax, sub in zip(flat, subs, strict=False):
            for ip, p in enumerate(specs):
                v = per_policy[p]
                if not v:
                    continue
                lv = sorted((r for r in v["levels"] if r["sub"] == sub), key=lambda r: r["level"])
                x = np.array([r["level"] for r in lv])
                y = np.array([r["success"] for r in lv])
                w = np.array([r["runs"] for r in lv])
                if c == "pulses" and x.size > 6:  # one run per draw: bin by largest amplitude
                    edges = np.linspace(x.min(), x.max() + 1e-9, 6)
                    idx = np.digitize(x, edges) - 1
                    xb, yb = [], []
                    for b in range(5):
                        sel = idx == b
                        if sel.any():
                            xb.append(0.5 * (edges[b] + edges[b + 1]))
                            yb.append(float(np.average(y[sel], weights=w[sel])))
                    x, y = np.array(xb), np.array(yb)
                off = 0.03 * (ip - (len(specs) - 1) / 2)  # offset so that equal lines stay visible
                ax.plot(x, y + off, "-", marker=markers[ip % len(markers)], ms=3.5, lw=1.1, alpha=0.85, label=p)
            ax.set_title(sub or c, fontsize=9)
            ax.set_xlabel(labels.get(c, "level"), fontsize=8)
            ax.set_ylim(-0.12, 1.12)
            ax.grid(alpha=0.3)
            if c in NOISE_CATEGORIES:
                ax.axhline(0.5, color="k", lw=0.6, ls=":")
        for row in axes:
            row[0].set_ylabel("success fraction")
        flat[ncol - 1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
        fig.suptitle(f"{c}: success against the perturbation level ({data['plant']})", fontsize=10)
        fig.tight_layout()
        name = f"success_{c}.png"
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        caption = (f"Success fraction against the {labels.get(c, 'level')} in category `{c}`, one line per policy "
                   "(lines offset vertically by up to ±0.08 so that equal ones stay visible)")
        if c in NOISE_CATEGORIES:
            caption += " (dotted: the 50 % pass line)"
        if c == "pulses":
            caption += " (runs binned by their largest pulse amplitude)"
        files.append((name, caption))
    return files


def _plot_trajectories(data: dict[str, Any], out: Path) -> list[tuple[str, str]]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    traj = data.get("trajectories", {})
    if not traj:
        return []
    n = len(traj)
    fig, axes = plt.subplots(n, 2, figsize=(11, 2.2 * n + 0.6), squeeze=False, sharex=True)
    for row, (spec, tr) in enumerate(traj.items()):
        t = np.asarray(tr["t"])
        x = np.asarray(tr["states"])
        u = np.asarray(tr["torque"])
        ax = axes[row][0]
        ax.plot(t, wrap(x[:, 0] - np.pi / 2), label="qa − π/2")
        ax.plot(t, wrap(x[:, 1]), label="qu")
        ax.set_ylim(-3.3, 3.3)
        ax.set_ylabel("rad")
        ax.set_title(f"{spec}: angles (seed {tr['seed']}, {'success' if tr['success'] else 'failure'})", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
        ax = axes[row][1]
        ax.plot(t, u, color="C2", lw=0.8)
        ax.set_ylabel("N m")
        ax.set_title(f"{spec}: shoulder torque", fontsize=9)
        ax.grid(alpha=0.3)
    axes[-1][0].set_xlabel("time (s)")
    axes[-1][1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(out / "trajectories.png", dpi=100)
    plt.close(fig)
    return [("trajectories.png", "A typical nominal episode per policy (the first nominal seed): angles from "
             "upright wrapped to [−π, π) (left) and the applied shoulder torque (right)")]


# -- sentences --------------------------------------------------------------------------------------


def discussion(data: dict[str, Any]) -> list[str]:
    rows = {r["policy"]: r for r in summary_rows(data)}
    pols = data["policies"]
    out = []
    if not rows:
        return out

    def pct(v: float | None) -> str:
        return "—" if v is None else f"{100 * v:.0f} %"

    ok = [p for p, r in rows.items() if r["nominal_success"] is not None]
    if ok:
        top = max(rows[p]["nominal_success"] for p in ok)
        best = [p for p in ok if rows[p]["nominal_success"] == top]
        out.append(f"On the nominal plant the highest success ({pct(top)}) is reached by " +
                   ", ".join(f"`{p}` (mean v2 score {_fmt(rows[p]['v2_score'])})" for p in best) + ".")
        timed = [p for p in ok if rows[p]["time_to_balance"] is not None]
        if timed:
            fast = min(timed, key=lambda p: rows[p]["time_to_balance"])
            slow = max(timed, key=lambda p: rows[p]["time_to_balance"])
            out.append(f"The fastest to balance is `{fast}` (median {_fmt(rows[fast]['time_to_balance'])} s), "
                       f"the slowest `{slow}` ({_fmt(rows[slow]['time_to_balance'])} s).")
        failing = [p for p in ok if rows[p]["nominal_success"] < 0.5]
        if failing:
            out.append("Below 50 % nominal success: " + ", ".join(f"`{p}` ({pct(rows[p]['nominal_success'])})"
                                                                 for p in failing) + ".")
    rob = {p: s.get("robustness_score") for p, s in pols.items() if s.get("robustness_score") is not None}
    if rob:
        order = sorted(rob, key=rob.get, reverse=True)
        out.append("Robustness score (mean of the seven categories): " +
                   ", ".join(f"`{p}` {rob[p]:.3f}" for p in order) + ".")
        weakest: dict[str, list[str]] = {}
        for p in order:
            if not rob[p]:
                continue
            cats = {c: pols[p]["categories"][c]["score"] for c in ROBUSTNESS if c in pols[p]["categories"]}
            worst = min(cats, key=cats.get)
            weakest.setdefault(f"`{worst}` ({cats[worst]:.2f})", []).append(f"`{p}`")
        for w, ps in weakest.items():
            out.append(f"Weakest category of {', '.join(ps)}: {w}.")
    groups = {
        "reference variant": [p for p in rob if p.startswith("reference")],
        "pure learner": [p for p in rob if not p.startswith(("reference", "hybrid"))],
        "hybrid": [p for p in rob if p.startswith("hybrid")],
    }
    best = {g: max(ps, key=rob.get) for g, ps in groups.items() if ps}
    if len(best) > 1:
        out.append("Best robustness per kind: " + "; ".join(f"{g} `{p}` {rob[p]:.3f}" for g, p in best.items()) + ".")
    if "reference" in rows and "reference:lqr" in rows:
        a, b = rows["reference"]["limit_cycle_qa_mrad"], rows["reference:lqr"]["limit_cycle_qa_mrad"]
        if a is not None and b is not None:
            out.append(f"At the top the observer-based law leaves a limit cycle of {_fmt(a)} mrad in qa, LQR alone "
                       f"{_fmt(b)} mrad (nominal successes).")
    out += _paper_vs_learner(rows, pols, groups, rob)
    return out


def _paper_vs_learner(rows: dict[str, dict[str, Any]], pols: dict[str, Any], groups: dict[str, list[str]],
                      rob: dict[str, float]) -> list[str]:
    """The paper's controller (``reference``) against the best pure learner and the hybrid."""
    learners = [p for p in groups.get("pure learner", []) if rows.get(p, {}).get("nominal_success") is not None]
    if "reference" not in rows or not learners:
        return []
    ref = rows["reference"]
    best = max(learners, key=lambda p: (rows[p]["nominal_success"], rob.get(p, 0.0)))
    lrn = rows[best]

    def pair(key: str, unit: str = "", pct: bool = False) -> str:
        a, b = ref.get(key), lrn.get(key)
        if pct:
            return "—" if a is None or b is None else f"{100 * a:.0f} % vs {100 * b:.0f} %"
        return f"{_fmt(a)} vs {_fmt(b)}{unit}"

    out = [f"The paper's controller (`reference`) against the best pure learner (`{best}`): nominal success "
           f"{pair('nominal_success', pct=True)}, randomised friction {pair('randomized_success', pct=True)}; "
           f"median time to balance {pair('time_to_balance', ' s')}; torque smoothness "
           f"{pair('torque_smoothness', ' N m')} (std of the torque steps, lower is smoother); limit cycle at the "
           f"top {pair('limit_cycle_qa_mrad', ' mrad')} in qa; robustness {pair('robustness_score')}."]
    better, worse, equal = [], [], []
    for c in ROBUSTNESS:
        sa = pols["reference"]["categories"].get(c, {}).get("score")
        sb = pols[best]["categories"].get(c, {}).get("score")
        if sa is None or sb is None:
            continue
        (equal if abs(sa - sb) < 1e-9 else better if sa > sb else worse).append(f"`{c}`")
    parts = []
    if better:
        parts.append("the reference scores higher in " + ", ".join(better))
    if worse:
        parts.append("the learner in " + ", ".join(worse))
    if equal:
        parts.append("they tie in " + ", ".join(equal))
    if parts:
        out.append("Per robustness category " + "; ".join(parts) + ".")
    hybrids = [p for p in groups.get("hybrid", []) if p in rows]
    if hybrids:
        h = rows[hybrids[0]]
        out.append(f"The hybrid (`{hybrids[0]}`) swings up in a median {_fmt(h['time_to_balance'])} s to balance "
                   f"(the learner {_fmt(lrn['time_to_balance'])} s, the reference {_fmt(ref['time_to_balance'])} s) "
                   f"and balances with the observer: limit cycle {_fmt(h['limit_cycle_qa_mrad'])} mrad in qa "
                   f"(learner {_fmt(lrn['limit_cycle_qa_mrad'])}, reference {_fmt(ref['limit_cycle_qa_mrad'])}); "
                   f"robustness {_fmt(rob.get(hybrids[0]))}.")
    return out


# -- the report -------------------------------------------------------------------------------------


def write_report(data: dict[str, Any], out_dir: str | Path) -> Path:
    """Write ``report.md``, ``results.json``, CSVs and PNGs into ``out_dir``; returns ``report.md``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = summary_rows(data)
    rob = robustness_rows(data)
    succ = robustness_rows(data, key="success")
    levels = _level_rows(data)
    _csv(out / "summary.csv", summary)
    _csv(out / "robustness.csv", rob)
    _csv(out / "robustness_success.csv", succ)
    _csv(out / "levels.csv", levels)
    figures = _plot_categories(data, out) + _plot_trajectories(data, out)
    json_data = {k: v for k, v in data.items() if k != "trajectories"}
    (out / "results.json").write_text(json.dumps(json_data, indent=1, default=float))

    cfg = data.get("config", {})
    lines = [f"# Policy comparison on `{data['plant']}`", ""]
    lines.append(f"Command: `{cfg.get('command', '')}`  ")
    lines.append(f"Env: `{cfg.get('env_id')}` with `{cfg.get('env_kwargs')}`; {cfg.get('duration')} s episodes at "
                 f"{cfg.get('control_dt')} s control; success: {cfg.get('success_rule')}. Seeds from "
                 f"{cfg.get('seed')} (category c uses seed + 10000 c + i). Budget: {cfg.get('episodes')} nominal and "
                 f"randomised-friction episodes, {cfg.get('levels')} levels, {cfg.get('repeats')} repeats per noise "
                 f"level, {cfg.get('pulse_runs')} pulse runs.")
    if cfg.get("notes"):
        lines += [""] + [f"* {n}" for n in cfg["notes"]]
    lines += ["", "## Summary (nominal plant; metrics are over successful episodes, v2 score over all)", ""]
    lines.append(_markdown(summary, SUMMARY_COLUMNS))
    lines += ["## Robustness (v2 scoring: noise categories = fraction of levels above 50 % success; "
              "others = fraction of runs)", ""]
    lines.append(_markdown(rob))
    lines += ["Success fraction over all runs of each category:", ""]
    lines.append(_markdown(succ))
    lines += ["## Discussion (generated from the numbers above)", ""]
    lines += [" ".join(discussion(data)), ""]
    lines += ["## Figures", ""]
    for name, caption in figures:
        lines += [f"![{caption}]({name})", "", f"*{caption}.*", ""]
    lines += ["## Appendix: timing and the batched speed-up", ""]
    timing = data.get("timing", {})
    if timing:
        lines.append(f"Total wall time {timing.get('total_s', 0):.1f} s; per policy: " +
                     ", ".join(f"`{p}` {t:.1f} s" for p, t in timing.get("per_policy_s", {}).items()) + ".")
        lines.append("")
    for sp in data.get("speedup", []):
        lines.append(
            f"* `{sp['policy']}` on `{sp['plant']}`, robustness benchmark ({sp['runs']} runs, "
            f"{sp['env_steps']:,} env-steps, one batch, numba threads: {sp.get('threads', '?')}): "
            f"batched {sp['batched_s']:.2f} s "
            f"({sp['batched_per_run_ms']:.2f} ms per run). Loop (one `gym.make` env at a time, one `predict` per env "
            f"and step) on a subset of {sp['loop_runs']} of those runs: {sp['loop_s']:.2f} s "
            f"({sp['loop_per_run_ms']:.1f} ms per run; same successes as batched: {sp['same_success']}). "
            f"Speed-up per run: **{sp['ratio']:.0f}x** (target 100x: {'met' if sp['ratio'] >= 100 else 'not met'}).")
        steps = sp["env_steps"] / sp["runs"]
        b_us = 1e3 * sp["batched_per_run_ms"] / steps
        l_us = 1e3 * sp["loop_per_run_ms"] / steps
        lines.append(
            f"  Per env-step: batched {b_us:.2f} µs, loop {l_us:.1f} µs ({sp.get('substeps', '?')} RK4 substep(s) "
            f"or more per control step); 100x would need {l_us / 100:.2f} µs per env-step batched.")
        if sp["plant"] == "dfki_c1":
            ext = 1e3 * steps / 3000.0  # anchors.md: RealAIGym's pure-Python RK4 loop, about 3,000 steps/s
            lines.append(f"  For scale (not measured in this run): RealAIGym's pure-Python simulator at about 3,000 "
                         f"RK4 steps/s (anchors.md) would take about {ext:.0f} ms per run of {steps:.0f} steps, "
                         f"{ext / sp['batched_per_run_ms']:.0f}x the batched time.")
    lines.append("")
    lines.append("CSV files: `summary.csv`, `robustness.csv`, `robustness_success.csv`, `levels.csv` (success per "
                 "policy, category, sub-parameter and level); all numbers also in `results.json`.")
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
