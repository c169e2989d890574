"""The comparison report of the ``realaigym-v2`` protocol: our policies beside RealAIGym's
published leaderboard rows.

:func:`write_report` writes what :func:`pendubot_gym.benchmarks.realaigym.evaluation.evaluate`
measured (:class:`~pendubot_gym.benchmarks.realaigym.results.RealAIGymResults`): ``report.md``
(one table per leaderboard, ours and the published rows marked "published"), ``results.json``,
``simulation.csv``, ``robustness.csv`` and ``swingup.png`` (each policy's simulation run: tip
height and shoulder torque) into a folder.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pendubot_gym.benchmarks.realaigym import leaderboard as lb
from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.benchmarks.realaigym import scoring as sc
from pendubot_gym.benchmarks.realaigym.results import RealAIGymResults, SimulationScores
from pendubot_gym.reporting.figures import pyplot, save
from pendubot_gym.reporting.tables import Column, format_value, markdown_table, write_csv

__all__ = ["leaderboard_table", "write_report"]

_SIM_KEYS = tuple(f.name for f in dataclasses.fields(SimulationScores))
_CAT_LABELS = {"model": "model", "measurement_noise": "velocity noise", "u_noise": "torque noise",
               "u_responsiveness": "torque response", "delay": "delay", "perturbation": "perturbations"}


def _fixed(digits: int, bold: bool = False, missing: str = "") -> Callable[[Any], str]:
    """A cell formatter: ``digits`` decimals (bold: between ``**``); ``missing`` where there is no number."""
    def cell(v: Any) -> str:
        text = format_value(v, digits, "f", missing)
        return f"**{text}**" if bold and text != missing else text

    return cell


_SIMULATION_COLUMNS = (
    Column("policy"), Column("source"), Column("score_v2", "v2 score", _fixed(3, bold=True)),
    Column("success", "success", _fixed(0)), Column("swingup_time", "swing-up (s)", _fixed(2)),
    Column("energy", "energy (J)", _fixed(2)), Column("tau_cost", "torque cost (N² m² s)", _fixed(2)),
    Column("tau_smoothness", "smoothness (N m)", _fixed(4)),
    Column("velocity_cost", "velocity cost (rad²/s)", _fixed(1)),
    Column("score_v1", "v1 score", _fixed(3)),
)


def _simulation_rows(data: RealAIGymResults) -> list[dict[str, Any]]:
    """Ours and the published rows of the simulation leaderboard, best v2 score first."""
    rows = [{"policy": f"`{spec}`", "source": "ours", **dataclasses.asdict(e.simulation)}
            for spec, e in data.policies.items()]
    rows += [{"policy": name, "source": "published", "success": 1.0, "score_v2": r["score"],
              **{k: r[k] for k in ("swingup_time", "energy", "tau_cost", "tau_smoothness", "velocity_cost")}}
             for name, r in lb.SIMULATION_V2.items()]
    return sorted(rows, key=lambda r: -r["score_v2"])


def _robustness_rows(data: RealAIGymResults) -> list[dict[str, Any]]:
    """Ours and the published rows of the robustness leaderboard, best overall score first."""
    rows = []
    for spec, e in data.policies.items():
        if e.robustness is not None:
            note = " (sample)" if e.sampled else ""
            note += "" if e.include_rotor_inertia else " (no Ir runs)"
            rows.append({"policy": f"`{spec}`", "source": "ours" + note, **dataclasses.asdict(e.robustness)})
    rows += [{"policy": name, "source": "published", **r} for name, r in lb.ROBUSTNESS_V2.items()]
    return sorted(rows, key=lambda r: -r["overall"])


_ROBUSTNESS_COLUMNS = (Column("policy"), Column("source"),
                       *(Column(c, _CAT_LABELS[c], _fixed(3)) for c in rp.CATEGORIES),
                       Column("overall", "overall", _fixed(3, bold=True)))


def leaderboard_table(ours: Mapping[str, Mapping[str, Any]]) -> str:
    """One markdown table: our policies (``{name: {"simulation": simulation_benchmark result,
    "robustness": RobustnessResult.scores() or None}}``) and every published row, marked
    "published", sorted by the simulation v2 score (a row without one last)."""
    rows = []
    for name, res in ours.items():
        sim = res.get("simulation") or {}
        rows.append({"policy": name, "source": "ours", **sim, "overall": (res.get("robustness") or {}).get("overall")})
    for name in sorted(set(lb.SIMULATION_V2) | set(lb.ROBUSTNESS_V2)):
        sim = lb.SIMULATION_V2.get(name, {})
        rows.append({"policy": name, "source": "published", **sim, "score_v2": sim.get("score"),
                     "overall": lb.ROBUSTNESS_V2.get(name, {}).get("overall")})
    rows.sort(key=lambda r: -(r["score_v2"] if r.get("score_v2") is not None else -1.0))
    columns = [Column("policy"), Column("source"), Column("score_v2", "sim v2", _fixed(3)),
               Column("swingup_time", "swing-up (s)", _fixed(2)), Column("energy", "energy (J)", _fixed(2)),
               Column("tau_cost", "torque cost", _fixed(2)), Column("tau_smoothness", "smoothness", _fixed(4)),
               Column("velocity_cost", "velocity cost", _fixed(1)), Column("overall", "robustness v2", _fixed(3))]
    return markdown_table(rows, columns) + "\n"


def _plot(data: RealAIGymResults, path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for spec, e in data.policies.items():
        tr = e.trajectory
        if tr is None:
            continue
        ax[0].plot(tr.t, sc.end_effector_height(tr.x), label=spec)
        ax[1].plot(tr.t, tr.u[:, 0], label=spec)
    ax[0].axhline(0.45, color="k", lw=0.6, ls=":", label="threshold 0.45 m")
    ax[0].set_ylabel("tip height (m)")
    ax[1].set_ylabel("shoulder torque (N m)")
    ax[1].set_xlabel("time (s)")
    ax[1].set_xlim(0, 4)
    ax[0].legend(fontsize=8, loc="lower right")
    ax[0].set_title("Simulation leaderboard v2 run: C.1 model 1.0, 6 N m, RK4 at 2 ms, from hanging")
    save(fig, path, dpi=90, tight=True)


def write_report(data: RealAIGymResults, out: str | Path, command: str | None = None) -> Path:
    """``report.md``, ``results.json``, ``simulation.csv``, ``robustness.csv``, ``swingup.png``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _plot(data, out / "swingup.png")
    sim_rows = [{"policy": spec, "source": "ours", **dataclasses.asdict(e.simulation)}
                for spec, e in data.policies.items()]
    sim_rows += [{"policy": name, "source": "published", "success": 1.0, "score_v2": r["score"], **r}
                 for name, r in lb.SIMULATION_V2.items()]
    write_csv(out / "simulation.csv", sim_rows, ["policy", "source", *_SIM_KEYS])
    rob_rows = [{"policy": spec, "source": "ours", **dataclasses.asdict(e.robustness)}
                for spec, e in data.policies.items() if e.robustness is not None]
    rob_rows += [{"policy": name, "source": "published", **r} for name, r in lb.ROBUSTNESS_V2.items()]
    write_csv(out / "robustness.csv", rob_rows, ["policy", "source", *rp.CATEGORIES, "overall"])
    lines = [
        "# RealAIGym pendubot leaderboards v2 (`realaigym-v2`)", "",
        f"Command: `{command}`" if command else "", "",
        "RealAIGym's simulation and robustness leaderboards v2 as their code runs them "
        "(`pendubot_gym.benchmarks.realaigym`; docs/realaigym.md): design C.1 model 1.0 with their identified "
        "parameters, motor inertia and friction zero, 6 N m on the shoulder, one RK4 step of 2 ms per control step, "
        "10 s from hanging at rest. Rows marked *published* are RealAIGym's numbers from their leaderboard pages "
        f"({lb.SOURCE}), not rerun here.", "",
        "## Simulation leaderboard v2", "",
        "Score v2 = success × (1 − ⅕ Σ tanh(π c / n)) over swing-up time, energy, torque cost, smoothness and "
        "velocity cost, n = 20 / 60 / 20 / 0.1 / 400; v1 beside it for our runs.", "",
        markdown_table(_simulation_rows(data), _SIMULATION_COLUMNS), "",
        "![tip height and shoulder torque of each policy's simulation run](swingup.png)", "",
    ]
    ran = {s: e for s, e in data.policies.items() if e.robustness is not None}
    if ran:
        lines += [
            "## Robustness leaderboard v2", "",
            "Success: the final state within (0.35, 0.35, 1, 1) of upright. Model: ten parameters one at a time, 21 "
            "values each (score = successes / runs); noise: 21 levels × 10 runs, a level passes above 50 %; torque "
            "response and delay: 21 runs; perturbations: 50 profiles. Overall = mean of the six. "
            f"Noise draws and perturbation profiles: seed {data.seed}.", "",
            markdown_table(_robustness_rows(data), _ROBUSTNESS_COLUMNS), "",
        ]
        if any(e.sampled for e in ran.values()):
            lines += [f"**Quick check, not the leaderboard**: our robustness rows ran {data.sample} runs of "
                      "each category (spread over its levels), so their scores are not comparable with the "
                      "published rows; run without `--quick` for the benchmark's runs.", ""]
        if not all(e.include_rotor_inertia for e in ran.values()):
            lines += ["Rows marked *no Ir runs*: their model category ran 189 of its 210 runs, without the 21 "
                      "rotor-inertia (Ir 0–1e-4) runs; the published rows include them.", ""]
        lines += ["Wall time of the robustness benchmark per policy: " + ", ".join(
            f"`{s}` {e.robustness_wall_s:.1f} s ({e.robustness_runs} runs)"
            for s, e in ran.items()) + " (RealAIGym: 1–6 h).", ""]
        lc = data.loop_check
        if lc is not None:
            lines += [f"One run at a time (their `Simulator`'s loop) on {lc.loop_runs} of the {lc.runs} runs of "
                      f"`{lc.policy}` (spread over every category): "
                      + ("the same successes as the batch" if lc.same_success
                         else "**successes differ from the batch**") +
                      f"; {lc.loop_per_run_ms:.0f} ms per run against {lc.batched_per_run_ms:.1f} ms batched: "
                      f"all {lc.runs} runs one at a time would take about {lc.loop_estimate_full_s:.0f} s, "
                      f"{format_value(lc.ratio, 0, 'f')}× the batch.", ""]
    (out / "report.md").write_text("\n".join(lines))
    js = data.with_command(command).to_json()
    (out / "results.json").write_text(json.dumps(js, indent=2, default=lambda o: o.tolist()
                                                 if isinstance(o, np.ndarray) else float(o)) + "\n")
    return out / "report.md"
