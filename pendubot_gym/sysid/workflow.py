"""The identification workflow behind ``scripts/identify.py``: fit, cross-validate by recording,
compare with given models, write the model files and ``results.json`` (the report:
:func:`pendubot_gym.reporting.sysid.write_study_report`).

* **final fit**: :func:`pendubot_gym.sysid.identify.identify` on every training recording, per
  torque input, written as ``identified.yaml`` (commanded torque, the env's action) and
  ``identified_measured.yaml``;
* **splits**: with ``--splits``, each recording in turn is held out and the models are fitted on
  the others (leave one recording out), and every model is scored on the held-out one: rollout
  RMS angle error against the horizon and torque residuals
  (:mod:`pendubot_gym.sysid.evaluate`), with the **commanded** and the **measured** torque as the
  input; with ``--test`` the given recordings are the one held-out split;
* **halves**: with ``--halves``, the models are fitted on the first half of every recording and
  scored on the second halves, then the other way round: held-out data from the same runs, for
  a rig with few recordings;
* **compared models**: a frictionless preset (the rigid body only) and any model file or
  RealAIGym ``model_parameters.yml`` given (their friction law mapped to eq. (7)).
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pendubot_gym.dynamics.model_file import ModelFile, load_model, model_from_dfki_yaml, model_path, save_model
from pendubot_gym.dynamics.params import PRESETS, PendubotParams, resolve_params
from pendubot_gym.sysid.derivatives import smooth
from pendubot_gym.sysid.evaluate import HORIZONS, rollout_errors, torque_residuals
from pendubot_gym.sysid.identify import Identified, Options, check_data, identify
from pendubot_gym.sysid.recordings import Recording, load_recording

__all__ = ["Study", "StudyInputs", "StudyOutcome", "load_compare_model", "load_inputs", "load_prior", "run_study"]


def _recording_name(path: Path) -> str:
    return path.parent.name if path.name == "trajectory.csv" else path.stem


def load_compare_model(spec: str) -> ModelFile:
    """A model to compare with: ``preset:NAME`` (frictionless, no rotors), a model file (or a
    shipped model's name, :func:`pendubot_gym.dynamics.model_file.model_path`), or a RealAIGym
    ``model_parameters.yml``."""
    if spec.startswith("preset:"):
        name = spec.split(":", 1)[1]
        return ModelFile(resolve_params(name), np.zeros((2, 6)), 0.0, f"{name} (frictionless)")
    try:
        path = model_path(spec)
    except ValueError:
        path = Path(spec)
    if not path.is_file():
        raise ValueError(f"compare model {spec!r}: no such file (or use preset:NAME)")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        if isinstance(data, Mapping) and "params" not in data and "m1" in data:
            model = model_from_dfki_yaml(path)
            return ModelFile(model.params, model.friction, 0.0, f"{path.stem} (RealAIGym yml)", None,
                             dict(model.identification))
        return load_model(path)
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a UTF-8 text file (a model file or a RealAIGym yml)") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise ValueError(f"{path}: not valid YAML ({problem}{where})") from None


def load_prior(spec: str) -> PendubotParams:
    """The prior's physical parameters: a preset name, a model file or a RealAIGym
    ``model_parameters.yml`` (its geometry, ``g``, rotors and masses; friction is not used)."""
    if spec in PRESETS:
        return resolve_params(spec)
    if not Path(spec).is_file():
        raise ValueError(f"prior {spec!r}: neither a preset ({', '.join(sorted(PRESETS))}) nor a file")
    return load_compare_model(spec).params


@dataclass
class Study:
    """What the workflow does (see the module docstring)."""

    train: list[Path]
    test: list[Path] = field(default_factory=list)
    layout: str = "dfki"
    prior: str | PendubotParams = "dfki_c1_hw"
    torques: tuple[str, ...] = ("commanded", "measured")
    splits: bool = False
    halves: bool = False
    compare: list[str] = field(default_factory=list)
    baseline: str | None = "dfki_c1"
    options: Options = field(default_factory=Options)
    eval_cutoff: float = 8.0
    eval_stride: float = 0.1
    horizons: tuple[float, ...] = HORIZONS
    name: str = "identified"
    command: str = ""


def _describe(rec: Recording) -> dict[str, Any]:
    dt = np.diff(rec.t)
    v = np.abs(np.gradient(rec.q, rec.t, axis=0)).max(axis=0)
    return {"name": rec.name, "n": rec.n, "duration": rec.duration, "dt_median": float(np.median(dt)),
            "dt_max": float(dt.max()), "v_max": v.tolist()}


def _fit(recs: Sequence[Recording], study: Study, torque: str) -> Identified:
    opts = Options(**{**study.options.__dict__, "torque": torque})
    return identify(recs, prior=study.prior, options=opts)


def _score(models: Mapping[str, ModelFile], test: Sequence[Recording], study: Study, torques) -> dict[str, Any]:
    sm = [smooth(r, study.eval_cutoff) for r in test]
    rollout, residuals = {}, {}
    for torque in torques:
        rollout[torque], residuals[torque] = {}, {}
        for name, model in models.items():
            m = model.get(torque) if isinstance(model, Mapping) else model
            e = rollout_errors(m, sm, torque=torque, horizons=study.horizons, stride=study.eval_stride)
            rollout[torque][name] = {"rms": e.rms, "rms_joint": {h: v.tolist() for h, v in e.rms_joint.items()},
                                     "windows": e.n_windows, "diverged": e.diverged,
                                     "curve_t": e.curve_t.tolist(), "curve": e.curve.tolist()}
            residuals[torque][name] = torque_residuals(m, sm, torque=torque).tolist()
    return {"rollout": rollout, "residuals": residuals}


@dataclass
class StudyOutcome:
    """What :func:`run_study` found: ``results`` (as in ``results.json``), the final models per
    torque input, the training recordings, the compared models, the baseline's name (or None)
    and the low-pass cutoff (Hz) of the evaluation's derivatives; what the report is made of."""

    results: dict[str, Any]
    final_models: dict[str, ModelFile]
    train: list[Recording]
    compared: dict[str, ModelFile]
    baseline: str | None
    eval_cutoff: float


@dataclass
class StudyInputs:
    """What a study reads before any fitting: the training and held-out recordings and the
    compared models (by name)."""

    train: list[Recording]
    test: list[Recording]
    compared: dict[str, ModelFile]


def load_inputs(study: Study) -> StudyInputs:
    """Read and check the study's recordings and compared models (``ValueError`` naming the file
    and the problem), in about a second: bad inputs are refused before the fits."""
    if study.splits and len(study.train) < 2:
        raise ValueError("--splits needs at least two recordings")
    train = [load_recording(p, study.layout, name=_recording_name(p)) for p in study.train]
    test = [load_recording(p, study.layout, name=_recording_name(p)) for p in study.test]
    compared = {m.name: m for m in (load_compare_model(s) for s in study.compare)}
    for torque in study.torques:
        check_data(train, Options(**{**study.options.__dict__, "torque": torque}))
    return StudyInputs(train, test, compared)


def run_study(study: Study, out: Path, log=print, inputs: StudyInputs | None = None) -> StudyOutcome:
    """Run the workflow (on ``inputs`` from :func:`load_inputs`, read here if not given); write
    the model files and ``results.json`` into ``out``."""
    inputs = inputs or load_inputs(study)
    train, test, compared = inputs.train, inputs.test, dict(inputs.compared)
    out.mkdir(parents=True, exist_ok=True)
    if study.baseline:
        base = load_compare_model(f"preset:{study.baseline}")
        compared = {base.name: base, **compared}
    results: dict[str, Any] = {"command": study.command, "horizons": list(study.horizons),
                               "recordings": [_describe(r) for r in train + test], "final": {}, "splits": []}

    # the final fit on every training recording, per torque input
    final_models: dict[str, ModelFile] = {}
    for torque in study.torques:
        t0 = time.perf_counter()
        res = _fit(train, study, torque)
        seconds = time.perf_counter() - t0
        name = study.name if torque == "commanded" else f"{study.name}_{torque}"
        model = res.model(name)
        path = save_model(model, out / f"{name}.yaml", header=(
            f"Identified by pendubot_gym.sysid ({torque} torque) from {', '.join(r.name for r in train)}.\n"
            f"Load: gym.make(env_id, model='{name}.yaml')"))
        final_models[torque] = load_model(path)
        results["final"][torque] = {"path": str(path), "train": [r.name for r in train], "seconds": seconds,
                                    "delay": res.delay, "base": res.base,
                                    "std": res.std, "params": res.params.as_dict(), "friction": res.friction.tolist(),
                                    "warnings": res.warnings, "notes": res.diagnostics.get("physical_notes", []),
                                    "diagnostics": res.diagnostics}
        log(f"identified ({torque} torque) on {len(train)} recording(s) in {seconds:.1f} s -> {path}")
        for w in res.warnings:
            log(f"  warning: {w}")

    # held-out scores
    split_sets: list[tuple[list[Recording], list[Recording], str | None]] = []
    if test:
        split_sets.append((train, test, None))
    if study.splits:
        split_sets += [([r for j, r in enumerate(train) if j != i], [train[i]], None) for i in range(len(train))]
    if study.halves:
        halves = [(r.slice(0, r.n // 2), r.slice(r.n // 2, r.n)) for r in train]
        split_sets += [([h[0] for h in halves], [h[1] for h in halves], "second halves (fit on the first)"),
                       ([h[1] for h in halves], [h[0] for h in halves], "first halves (fit on the second)")]
    for fit_on, held, label in split_sets:
        models: dict[str, Any] = {}
        if held is test:
            models["identified"] = final_models
        else:
            models["identified"] = {}
            for torque in study.torques:
                models["identified"][torque] = _fit(fit_on, study, torque).model("identified")
        models.update(compared)
        score = _score(models, held, study, study.torques)
        split = {"test": label or ", ".join(r.name for r in held), "train": [r.name for r in fit_on], **score}
        results["splits"].append(split)
        for torque in study.torques:
            row = "  ".join(f"{n}: " + "/".join(f"{v['rms'][h]:.4f}" for h in study.horizons)
                            for n, v in score["rollout"][torque].items())
            log(f"held out {split['test']} ({torque}): RMS at {'/'.join(f'{h:g}' for h in study.horizons)} s  {row}")

    (out / "results.json").write_text(json.dumps(results, indent=1, default=float) + "\n")
    baseline = base.name if study.baseline else None
    return StudyOutcome(results, final_models, train, compared, baseline, study.eval_cutoff)
