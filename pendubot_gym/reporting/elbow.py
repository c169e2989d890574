"""The figures of ``scripts/elbow_friction.py``: success against the elbow's friction, the
C.1 friction scenario's trajectories and the evidence (:mod:`pendubot_gym.benchmarks.elbow_study`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from agents.extended import MODES, ExtendedReferencePolicy
from pendubot_gym.benchmarks.elbow_results import ElbowStudyReport
from pendubot_gym.benchmarks.elbow_study import BALANCE_COULOMB
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.reporting.figures import pyplot, save

__all__ = ["make_figures"]


def make_figures(report: ElbowStudyReport, traces: dict[str, Any], out: str | Path,
                 sweep_episodes: int | None = None) -> list[str]:
    """The study's PNGs in ``out`` from :func:`pendubot_gym.benchmarks.elbow_study.run_study`'s
    ``(report, traces)`` (``sweep_episodes``: the episodes per sweep level, for the titles);
    returns their file names."""
    plt = pyplot()
    names = []
    colors = {"paper": "tab:red", "extended": "tab:blue"}
    for kind, unit, fname in (("coulomb", "elbow Coulomb level g4 (N m)", "success_vs_elbow_coulomb.png"),
                              ("viscous", "elbow viscous coefficient g6 (N m s/rad)", "success_vs_elbow_viscous.png")):
        fig, ax = plt.subplots(figsize=(7, 4))
        for name, res in report.sweep.items():
            lv = np.array(res[kind].levels)
            ax.plot(lv, res[kind].success, "o--", color=colors[name], alpha=0.5, label=f"{name}: success")
            ax.plot(lv, res[kind].good, "s-", color=colors[name], label=f"{name}: success, limit cycle <= 5 mrad")
        if kind == "coulomb":
            c = 0.12 * math.pi / 2
            ax.axvline(c, color="k", lw=0.8, ls=":")
            ax.text(c, 0.08, " C.1 elbow (x0.5-2 in the scenario)", fontsize=8)
        else:
            ax.set_xscale("log")
        ax.set_xlabel(unit)
        ax.set_ylabel("fraction of episodes")
        ax.set_ylim(-0.05, 1.05)
        n = sweep_episodes
        ax.set_title(f"dfki_c1, 6 N m, 2 ms, shoulder friction as identified; {n} episodes per level", fontsize=9)
        ax.legend(fontsize=8, loc="center right")
        save(fig, Path(out) / fname, tight=True)
        names.append(fname)

    # trajectories of the C.1 friction scenario
    r, sc = traces["extended"]
    rp, _ = traces["paper"]
    t = r.times
    col = ExtendedReferencePolicy.column
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for i in range(3):
        x = r.states[i]
        ax[0].plot(t, wrap(x[:, 0] - math.pi / 2), color=f"C{i}", label=f"extended, seed {r.seeds[i]}")
        ax[0].plot(t, wrap(x[:, 1]), color=f"C{i}", ls=":")
        ax[1].plot(t, r.policy_state[i, :, col("mode")] + 0.04 * i, color=f"C{i}")
        ax[2].plot(t, r.torque[i], color=f"C{i}", lw=0.8)
        ax[3].plot(t, r.policy_state[i, :, col("c_hat")], color=f"C{i}")
        ax[3].axhline(r.friction[i, 1, 3], color=f"C{i}", ls="--", lw=0.8)
    ax[0].plot(t, wrap(rp.states[0, :, 0] - math.pi / 2), color="tab:red", lw=0.8, label="paper, seed 0")
    ax[0].plot(t, wrap(rp.states[0, :, 1]), color="tab:red", lw=0.8, ls=":")
    ax[0].set_ylabel("qa - pi/2 (solid), qu (dotted) [rad]")
    ax[0].legend(fontsize=7, loc="lower right")
    ax[1].set_yticks(list(MODES.values()), list(MODES))
    ax[1].set_ylabel("mode")
    ax[2].set_ylabel("shoulder torque [N m]")
    ax[3].set_ylabel("c_hat (solid), true g4 (dashed) [N m]")
    ax[3].set_xlabel("time [s]")
    fig.suptitle("C.1 friction scenario: dfki_c1, DFKI friction on both joints x log-U[0.5, 2]", fontsize=10)
    save(fig, Path(out) / "scenario_trajectories.png", tight=True)
    names.append("scenario_trajectories.png")

    # evidence: limit cycles of linear balancing grow with the Coulomb level; energy budget
    ev = report.evidence
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for name, res in ev.balance_limit_cycles.items():
        ax[0].loglog(res.levels, np.array(res.limit_cycle_median_rad) * 1e3, "o-", color=colors[name],
                     label=f"{name} (balance started near the top)")
    lv = np.array(BALANCE_COULOMB)
    ref = ev.balance_limit_cycles["paper"].limit_cycle_median_rad[0] * 1e3 / lv[0]
    ax[0].loglog(lv, ref * lv, "k:", label="proportional to c")
    ax[0].axhline(5.0, color="k", lw=0.8)
    ax[0].text(lv[0], 5.4, "5 mrad", fontsize=8)
    ax[0].set_xlabel("elbow Coulomb level (N m), shoulder frictionless")
    ax[0].set_ylabel("limit-cycle amplitude, last 2 s (mrad)")
    ax[0].legend(fontsize=7)
    blocks = report.done_when.mapped
    labels = ["final deficit E_top - E", "work lost at the shoulder", "work lost at the elbow"]
    keys = ["deficit", "shoulder_loss", "elbow_loss"]
    xpos = np.arange(3)
    for k, name in enumerate(("paper", "extended")):
        vals = [blocks[name].energy_budget_median_J[key] for key in keys]
        ax[1].bar(xpos + 0.38 * k, vals, width=0.36, color=colors[name], label=name)
    ax[1].set_xticks(xpos + 0.19, labels, fontsize=8)
    ax[1].set_ylabel("J (median over the 100 episodes)")
    ax[1].set_title("energy budget, C.1 friction scenario", fontsize=9)
    ax[1].legend(fontsize=8)
    save(fig, Path(out) / "evidence.png", tight=True)
    names.append("evidence.png")
    return names
