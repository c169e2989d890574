"""The figures of ``scripts/reproduce_paper.py``: the paper's four claims on our env
(:mod:`pendubot_gym.benchmarks.paper`) and the summary of the control-period sweep and the
elbow friction."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from agents.model import HALF_PI
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.reporting.figures import pyplot, save

__all__ = ["make_figures"]


def make_figures(results: dict[str, dict[str, Any]], report: dict[str, Any], out_dir: str | Path) -> list[str]:
    """The four figures of the claims plus the sweep/elbow summary in ``out_dir``, from the task
    results of :func:`pendubot_gym.benchmarks.paper.run_task` (by task name; the traces) and their
    summary (:func:`pendubot_gym.benchmarks.paper.summarize`); returns the file names."""
    plt = pyplot()
    files = []

    def _save(fig, name):
        save(fig, Path(out_dir) / name, dpi=90, tight=True)
        files.append(name)

    # 1. LQR alone: the limit cycle.
    tr = results["balance_observer=False"]["trace"]
    amp = report["claim1_lqr_limit_cycle"]["amplitude_rad"]
    fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    ax[0].plot(tr["t"], 1e3 * wrap(tr["state"][:, 0] - HALF_PI), lw=0.8)
    ax[0].set_ylabel("qa - pi/2 (mrad)")
    ax[1].plot(tr["t"], 1e3 * wrap(tr["state"][:, 1]), lw=0.8, color="C1")
    ax[1].set_ylabel("qu (mrad)")
    ax[2].plot(tr["t"], tr["torque"], lw=0.8, color="C2")
    ax[2].set_ylabel("torque (N m)")
    ax[2].set_xlabel("time (s)")
    ax[0].set_title(f"Claim 1: LQR alone limit-cycles at the top (default friction, 1 ms)\n"
                    f"amplitude over the last {report['claim1_lqr_limit_cycle']['window_s']:g} s: "
                    f"qa {1e3 * amp['qa']:.1f} mrad, qu {1e3 * amp['qu']:.1f} mrad")
    _save(fig, "fig1_lqr_limit_cycle.png")

    # 2. Observer-based LQR: no limit cycle; the estimate against the true disturbance.
    to = results["balance_observer=True"]["trace"]
    c2 = report["claim2_observer_balancing"]
    fig, ax = plt.subplots(3, 1, figsize=(9, 8))
    for trace, label, c in ((tr, "LQR alone (36)", "C0"), (to, "observer-based (40)", "C3")):
        ax[0].plot(trace["t"], 1e3 * wrap(trace["state"][:, 0] - HALF_PI), lw=0.8, label=label, color=c)
        ax[1].plot(trace["t"], 1e3 * wrap(trace["state"][:, 1]), lw=0.8, label=label, color=c)
    ax[0].set_ylabel("qa - pi/2 (mrad)")
    ax[1].set_ylabel("qu (mrad)")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].set_xlabel("time (s)")
    sel = (tr["t"] >= tr["t"][-1] - 2.0) & (tr["t"] <= tr["t"][-1] - 1.0)
    ax[2].plot(tr["t"][sel], tr["omega_true"][sel], lw=1.2, label="true Omega_a (LQR-alone run)", color="k")
    ax[2].plot(tr["t"][sel], tr["omega_hat"][sel], lw=0.9, ls="--", label="observer estimate", color="C3")
    ax[2].set_ylabel("Omega_a (rad/s^2)")
    ax[2].set_xlabel("time (s)")
    ax[2].legend(loc="upper right", fontsize=8)
    ax[0].set_title(f"Claim 2: the observer-based LQR removes the limit cycle "
                    f"(amplitude ratio {c2['ratio_max']:.1e})\n"
                    "bottom: the observer's Omega_a estimate tracks the friction disturbance of the limit cycle")
    _save(fig, "fig2_observer_balancing.png")

    # 3. Swing-up: plain vs robust.
    tp = results["swing_nominal_robust=False"]["trace"]
    trb = results["swing_nominal_robust=True"]["trace"]
    var = report["claim3_swing_up"]["randomized_100"]
    fig, ax = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for trace, label, c in ((tp, "plain law of [11] (Dhat = 0)", "C0"), (trb, "robust law (18a)-(18b)", "C3")):
        ax[0].plot(trace["t"], trace["state"][:, 0], lw=0.8, label=label, color=c)
        ax[1].plot(trace["t"], wrap(trace["state"][:, 1]), lw=0.8, color=c)
        ax[2].plot(trace["t"], trace["energy"], lw=0.8, color=c)
        on = np.flatnonzero(np.diff(trace["mode"], prepend=0) > 0)
        for k in on:
            for a in ax[:3]:
                a.axvline(trace["t"][k], color=c, lw=0.6, ls=":")
    ax[3].plot(trb["t"], trb["dhat"], color="C3", lw=1.0, label="Dhat (robust law)")
    ax[0].axhline(HALF_PI, color="grey", lw=0.6, ls="--")
    ax[0].set_ylabel("qa (rad)")
    ax[1].set_ylabel("qu (rad, wrapped)")
    ax[2].set_ylabel("E - E_top (J)")
    ax[3].set_ylabel("Dhat")
    ax[3].set_xlabel("time (s)  (dotted: switch to balancing)")
    ax[0].legend(loc="lower right", fontsize=8)
    ax[3].legend(loc="lower right", fontsize=8)
    n_var = min(v["n"] for v in var.values())
    txt = "\n".join(f"{k.replace('_', ', ')}: {100 * v['success_rate']:.0f} %" for k, v in var.items())
    ax[2].text(0.98, 0.05, f"success, {n_var} randomised episodes each\n{txt}", transform=ax[2].transAxes,
               ha="right", va="bottom", fontsize=7, bbox={"facecolor": "white", "alpha": 0.8, "lw": 0.5})
    ax[0].set_title("Claim 3: swing-up with friction, plain law of [11] vs robust law (default friction, 1 ms)\n"
                    "both with the observer's friction compensation during the swing-up", fontsize=9)
    _save(fig, "fig3_swing_up.png")

    # 4. Pulses.
    fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for o, c in ((False, "C0"), (True, "C3")):
        trace = results[f"pulses_observer={o}"]["trace"]
        label = "observer-based (40)" if o else "LQR alone (36)"
        ax[0].plot(trace["t"], wrap(trace["state"][:, 0] - HALF_PI), lw=0.8, color=c, label=label)
        ax[1].plot(trace["t"], wrap(trace["state"][:, 1]), lw=0.8, color=c)
    trace = results["pulses_observer=True"]["trace"]
    ax[2].plot(trace["t"], trace["torque"], lw=0.8, color="C3", label="motor torque (observer-based)")
    ax[2].plot(trace["t"], trace["external"][:, 0], lw=1.0, color="k", label="external, shoulder")
    ax[2].plot(trace["t"], trace["external"][:, 1], lw=1.0, color="grey", label="external, elbow")
    ax[0].set_ylabel("qa - pi/2 (rad)")
    ax[1].set_ylabel("qu (rad)")
    ax[2].set_ylabel("torque (N m)")
    ax[2].set_xlabel("time (s)")
    ax[0].set_ylim(-1, 1)
    ax[1].set_ylim(-1.5, 1.5)
    ax[0].legend(loc="lower right", fontsize=8)
    ax[2].legend(loc="lower right", fontsize=8)
    pr = report["claim4_pulses"]["observer"]["per_pulse"]
    rec = ", ".join("never" if p["recovery_time"] is None else f"{p['recovery_time']:.2f} s" for p in pr)
    ax[0].set_title("Claim 4: external torque pulses at 3 s (shoulder 2 N m) and 6 s (elbow 0.2 N m), 0.1 s each\n"
                    f"swing-up then balancing; observer-based law back in the upright region after {rec}", fontsize=9)
    _save(fig, "fig4_pulses.png")

    # 5. Sweep and elbow friction.
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    sweep = report["control_period_sweep"]
    labels = list(next(iter(sweep.values())).keys())
    x = np.arange(len(labels))
    for j, (design, row) in enumerate(sweep.items()):
        ax[0].bar(x + 0.38 * (j - 0.5), [100 * row[k]["success_rate"] for k in labels], 0.38, label=design)
    ax[0].set_xticks(x, labels)
    ax[0].set_ylabel("success (%)")
    ax[0].axhline(95, color="grey", lw=0.6, ls="--")
    ax[0].legend(fontsize=8)
    ax[0].set_title("Control-period sweep (randomised friction)", fontsize=10)
    names, rates = [], []
    for kind, row in report["elbow_friction"].items():
        for value, v in row.items():
            names.append(f"{kind}\n{value} {'N m s' if kind == 'viscous' else 'N m'}")
            rates.append(100 * v["success_rate"])
    ax[1].bar(np.arange(len(names)), rates, color="C2")
    ax[1].set_xticks(np.arange(len(names)), names, fontsize=7)
    ax[1].set_ylabel("success (%)")
    ax[1].set_title("Friction on the elbow (not matched), 1 ms", fontsize=10)
    _save(fig, "fig5_sweep_elbow.png")
    return files
