"""The sweep's report: per algorithm and setting (env id, training randomisation), the success of
each evaluation category aggregated over seeds, a friction-ladder table and plot, the cells.

Written like the comparison report (pendubot_gym/reporting/comparison.py): every column is defined
under its table, sample sizes are in the tables, plots keep everything inside their axes.
Outputs: ``report.md``, ``summary.csv`` (one row per setting and category), ``ladder.csv`` (one
row per setting and friction level), ``cells.csv`` (one row per cell, category and level) and
``success_vs_friction.png``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pendubot_gym.benchmarks.comparison import PLANTS
from pendubot_gym.reporting import stats
from pendubot_gym.reporting.figures import pyplot, save
from pendubot_gym.reporting.tables import format_value, markdown_table, write_csv
from pendubot_gym.training.sweep.evaluation import LADDER, describe
from pendubot_gym.training.sweep.grid import Grid
from pendubot_gym.training.sweep.worker import cell_status, cell_trials

__all__ = ["collect", "summary_rows", "ladder_rows", "sweep_table", "write_report", "ladder_figure"]


def _cell(v: Any) -> str:
    return format_value(v, 3, "g")


def sweep_table(rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None) -> str:
    """A markdown table of ``rows`` (:func:`pendubot_gym.reporting.tables.markdown_table`; columns:
    ``columns`` or every key met, in order), numbers to three significant digits."""
    return markdown_table(rows, columns, fmt=_cell)


def collect(study: Any, grid: Grid) -> dict[tuple[str, str, str], list[dict[str, Any]]]:
    """``{(algo, env, train): [one dict per completed cell: seed, trial, evaluation, train]}``,
    seeds in order; the first COMPLETE trial of each cell (there is one: see worker)."""

    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    cells = {c.key(): c for c in grid.cells()}
    for key, trials in cell_trials(study, grid).items():
        done = [t for t in trials if t.state.name == "COMPLETE"]
        if not done:
            continue
        c, t = cells[key], done[0]
        groups.setdefault((c.algo, c.env, c.train), []).append(
            {"seed": c.seed, "trial": t.number, "key": key, "evaluation": t.user_attrs["evaluation"],
             "train": t.user_attrs.get("train", {}), "artefacts": t.user_attrs.get("artefacts")})
    for cells_ in groups.values():
        cells_.sort(key=lambda d: d["seed"])
    return dict(sorted(groups.items()))


def _interval(lo: float, hi: float) -> str:
    return "—" if math.isnan(lo) else f"[{lo:.2f}, {hi:.2f}]"


def _aggregate(fractions: list[float], k: int, n: int, level: float, resamples: int, seed: int) -> dict[str, Any]:
    lo, hi = stats.bootstrap_ci(fractions, "mean", level, resamples, seed)
    wlo, whi = stats.wilson(k, n, level)
    return {"seeds": len(fractions), "mean": stats.mean(fractions), "mean_ci": _interval(lo, hi),
            "iqm": stats.iqm(fractions), "min": min(fractions), "max": max(fractions),
            "episodes": f"{k}/{n}", "pooled_ci": _interval(wlo, whi), "_ci": (lo, hi), "_wilson": (wlo, whi)}


def _setting(key: tuple[str, str, str]) -> dict[str, str]:
    return {"algo": key[0], "env": key[1].split("/")[-1], "train": key[2]}


def summary_rows(groups: dict, level: float = 0.95, resamples: int = 10_000, seed: int = 0) -> list[dict[str, Any]]:
    """One row per setting and evaluation category (see :data:`SUMMARY_DEFS`)."""
    rows = []
    for key, cells in groups.items():
        names = list(cells[0]["evaluation"])
        for name in names:
            per = [c["evaluation"][name] for c in cells]
            fr = [p["successes"] / p["runs"] for p in per]
            agg = _aggregate(fr, sum(p["successes"] for p in per), sum(p["runs"] for p in per), level, resamples,
                             seed)
            walls = [c["train"].get("wall_time_s") for c in cells if c["train"].get("wall_time_s") is not None]
            rows.append({**_setting(key), "category": name, "runs_per_seed": per[0]["runs"], **agg,
                         "train_s": stats.mean(walls) if walls else None})
    return rows


def ladder_rows(groups: dict, level: float = 0.95, resamples: int = 10_000, seed: int = 0) -> list[dict[str, Any]]:
    """One row per setting and friction level of the ladder (see :data:`LADDER_DEFS`)."""
    rows = []
    for key, cells in groups.items():
        if LADDER not in cells[0]["evaluation"]:
            continue
        levels = [lv["level"] for lv in cells[0]["evaluation"][LADDER]["levels"]]
        for i, lv in enumerate(levels):
            per = [c["evaluation"][LADDER]["levels"][i] for c in cells]
            fr = [p["successes"] / p["runs"] for p in per]
            agg = _aggregate(fr, sum(p["successes"] for p in per), sum(p["runs"] for p in per), level, resamples,
                             seed)
            rows.append({**_setting(key), "friction_scale": lv, "runs_per_seed": per[0]["runs"], **agg})
    return rows


SUMMARY_COLUMNS = ["algo", "env", "train", "category", "seeds", "runs_per_seed", "mean", "mean_ci", "iqm", "min",
                   "max", "episodes", "pooled_ci", "train_s"]
LADDER_COLUMNS = ["algo", "env", "train", "friction_scale", "seeds", "runs_per_seed", "mean", "mean_ci", "iqm",
                  "min", "max", "episodes", "pooled_ci"]


def _definitions(level: float, resamples: int, seed: int) -> dict[str, str]:
    pct = f"{100 * level:g} %"
    return {
        "algo": "the SB3 algorithm",
        "env": "the training env id (without `pendubot_gym/`)",
        "train": "the training randomisation: the grid's name of the env kwargs merged over the config's",
        "category": "the evaluation category (see *Evaluation set*)",
        "friction_scale": "the shoulder friction level: the paper-like law's g1, g4, g6 times this number "
                          "(1 = the plant's)",
        "seeds": "training seeds aggregated (one trained model each; the sample size of mean, IQM and mean CI)",
        "runs_per_seed": "evaluation episodes of each model in this category / level",
        "mean": "mean over seeds of each model's success fraction",
        "mean_ci": f"{pct} percentile-bootstrap interval of that mean over seeds ({resamples} resamples, "
                   f"numpy Generator seed {seed}; needs >= 2 seeds)",
        "iqm": "interquartile mean over seeds (scipy trim_mean 25 %; equals the mean below 4 seeds)",
        "min": "the worst seed's success fraction", "max": "the best seed's",
        "episodes": "successes / episodes pooled over all seeds",
        "pooled_ci": f"{pct} Wilson interval of the pooled fraction (treats episodes as independent: narrower "
                     "than mean_ci, which carries the seed-to-seed spread)",
        "train_s": "mean wall time of a training (s), on a shared machine",
    }


def ladder_figure(rows: list[dict[str, Any]], groups: dict, level: float = 0.95) -> Any:
    """Success against the shoulder friction level: per setting the mean over seeds with its
    bootstrap interval (band and bars) and each seed's curve (thin), y from 0 to 1."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 5.2), layout="constrained")
    settings = list(dict.fromkeys((r["algo"], r["env"], r["train"]) for r in rows))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    levels_all: list[float] = []
    for i, s in enumerate(settings):
        rs = [r for r in rows if (r["algo"], r["env"], r["train"]) == s]
        x = [r["friction_scale"] for r in rs]
        levels_all += x
        m = [r["mean"] for r in rs]
        lo = [r["_ci"][0] for r in rs]
        hi = [r["_ci"][1] for r in rs]
        col = colors[i % len(colors)]
        gkey = next(k for k in groups if _setting(k) == dict(zip(("algo", "env", "train"), s, strict=True)))
        for c in groups[gkey]:
            lv = c["evaluation"][LADDER]["levels"]
            ax.plot([v["level"] for v in lv], [v["successes"] / v["runs"] for v in lv], color=col, lw=0.7,
                    alpha=0.35)
        label = f"{s[0].upper()} on {s[1]}, train {s[2]} ({rs[0]['seeds']} seeds x {rs[0]['runs_per_seed']} runs)"
        if not any(math.isnan(v) for v in lo):
            ax.fill_between(x, lo, hi, color=col, alpha=0.18, lw=0)
            ax.errorbar(x, m, yerr=[[a - b for a, b in zip(m, lo, strict=True)],
                                    [b - a for a, b in zip(m, hi, strict=True)]],
                        color=col, marker="o", ms=4, capsize=3, label=label)
        else:
            ax.plot(x, m, color=col, marker="o", ms=4, label=label)
    ax.axvline(1.0, color="0.5", ls=":", lw=1, label="the plant's friction (scale 1)")
    ax.set_xlabel("shoulder friction scale (paper-like law: g1, g4, g6 x level)")
    ax.set_ylabel("swing-up success fraction")
    ax.set_ylim(-0.03, 1.03)
    if levels_all:
        span = max(levels_all) - min(levels_all) or 1.0
        ax.set_xlim(min(levels_all) - 0.04 * span, max(levels_all) + 0.04 * span)
        ax.set_xticks(sorted(set(levels_all)))
    ax.grid(alpha=0.3)
    # below the axes: no curve is ever hidden behind it
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", fontsize=8, frameon=False)
    ax.set_title(f"Success against shoulder friction: mean over seeds, {100 * level:g} % bootstrap interval "
                 "(band); thin: each seed", fontsize=9)
    return fig


def write_report(study: Any, grid: Grid, out_dir: str | Path, resamples: int = 10_000, level: float = 0.95,
                 seed: int = 0, storage: str = "") -> Path:
    """report.md, the CSV files and the plot of the completed cells of ``study``; its path."""

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    groups = collect(study, grid)
    status = cell_status(study, grid)
    n_done = sum(r["state"] == "done" for r in status)
    summ = summary_rows(groups, level, resamples, seed)
    ladder = ladder_rows(groups, level, resamples, seed)
    write_csv(out / "summary.csv", summ, SUMMARY_COLUMNS)
    write_csv(out / "ladder.csv", ladder, LADDER_COLUMNS)
    cell_rows = []
    for key, cells in groups.items():
        for c in cells:
            for name, res in c["evaluation"].items():
                for lv in res["levels"]:
                    cell_rows.append({**_setting(key), "seed": c["seed"], "trial": c["trial"], "category": name,
                                      "level": lv["level"], "runs": lv["runs"], "successes": lv["successes"],
                                      "train_s": c["train"].get("wall_time_s")})
    write_csv(out / "cells.csv", cell_rows, ["algo", "env", "train", "seed", "trial", "category", "level", "runs",
                                        "successes", "train_s"])
    defs = _definitions(level, resamples, seed)
    lines = [f"# Sweep `{grid.study}`", "",
             f"{n_done} of {len(status)} cells complete (Optuna study `{grid.study}`"
             + (f" on `{storage}`" if storage else "") + "). Grid: algorithms "
             + ", ".join(grid.algos) + "; env ids " + ", ".join(f"`{e}`" for e in grid.envs)
             + "; training randomisations " + ", ".join(f"`{k}` = `{v}`" for k, v in grid.train.items())
             + f"; seeds {', '.join(map(str, grid.seeds))}; "
             + (f"{grid.total_steps} env steps each" if grid.total_steps else "the config's n_timesteps each")
             + ". Each cell trained by scripts/train.py (its command is in the cell's record.json and in the "
               "trial's user attrs) and was evaluated on the same seeded evaluation set through the comparison "
               "protocol.", "", "## Evaluation set", ""]

    lines += [PLANTS[grid.evaluation.plant].describe(), ""]
    lines += [f"- {d}" for d in describe(grid.evaluation)] + [""]
    lines += ["## Success per setting and category", "", sweep_table(summ, SUMMARY_COLUMNS), ""]
    lines += [f"- `{c}`: {defs[c]}" for c in SUMMARY_COLUMNS] + [""]
    if ladder:
        lines += ["## Success against shoulder friction", "", "![success vs friction](success_vs_friction.png)", "",
                  sweep_table(ladder, LADDER_COLUMNS), ""]
        lines += [f"- `{c}`: {defs[c]}" for c in LADDER_COLUMNS if c not in SUMMARY_COLUMNS or c == "friction_scale"]
        lines += ["- the other columns as in the table above", ""]
        save(ladder_figure(ladder, groups, level), out / "success_vs_friction.png", dpi=130)
    lines += ["## Cells", "", sweep_table(status), "",
              "- `cell`: algo_EnvName_train_s<seed>; `state`: done / running / waiting / failed / not queued; "
              "`trials`: Optuna trials of the cell (more than one: a retry after a killed worker, or a skipped "
              "duplicate); `trial`: the trial that completed it; one column per category: successes / runs; "
              "`train_s`: training wall time (s); `worker`: host:pid", "",
              "Files: `summary.csv` and `ladder.csv` (the tables above, intervals also as numbers in report "
              "order), `cells.csv` (every cell, category and level: successes / runs)."]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
