"""A run saved: its recording in the DFKI CSV layout (``identify`` and the RealAIGym scorer read
it) and its metadata beside it (``<name>.json``: policy, settings, limits, timing, stop)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from pendubot_gym.hardware.joints import Joints
from pendubot_gym.hardware.loop import LoopSettings, RunResult, timing_stats
from pendubot_gym.sysid.recordings import write_recording

__all__ = ["run_metadata", "save_run"]


def run_metadata(result: RunResult, settings: LoopSettings, joints: Joints, extra: dict[str, Any]) -> dict[str, Any]:
    """The metadata of a run: ``extra`` (the policy spec, the rig, the command) and the loop's
    settings, motors, limits, timing statistics (:func:`timing_stats`) and stop."""
    comp = settings.compensation
    return {
        **extra,
        "settings": {"dt": settings.dt, "duration": settings.duration, "torque_limit": settings.torque_limit,
                     "max_velocity": settings.max_velocity, "dry_run": settings.dry_run, "force": settings.force,
                     "zero": settings.zero,
                     "elbow_compensation": None if comp is None else {"friction": [float(v) for v in comp[:6]],
                                                                       "bound": float(comp[6])}},
        "gains": {"control": {"kp": 0.0, "kd": 0.0}, "damping": {"kp": 0.0, "kd": settings.limits.damping}},
        "limits": settings.limits.as_dict(),
        "joints": {name: {"motor_id": j.motor_id, "motor_type": j.motor.name, "direction": j.direction}
                   for name, j in (("shoulder", joints.shoulder), ("elbow", joints.elbow))},
        "timing": timing_stats(result, settings.dt),
        "stop": {"reason": result.reason, "completed": result.completed, "time_s": result.stop_time,
                 "disable_time_s": result.disable_time,
                 "events": [[float(t), e] for t, e in result.events]},
        "rows": 0 if result.recording is None else result.recording.n,
        "stop_rows": 0 if result.stop_recording is None else result.stop_recording.n,
    }


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value):
        return dataclasses.asdict(value)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def save_run(result: RunResult, path: str | Path, meta: dict[str, Any]) -> list[Path]:
    """Write the control's recording to ``path`` (a ``.csv``), the stop's to ``<stem>_stop.csv``
    (each only with two rows or more) and ``meta`` to ``<stem>.json``; the paths written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for rec, target in ((result.recording, path), (result.stop_recording, path.with_name(f"{path.stem}_stop.csv"))):
        if rec is not None:
            written.append(write_recording(rec, target, layout="dfki"))
    meta_path = path.with_suffix(".json")
    meta_path.write_text(json.dumps(meta, indent=1, default=_plain) + "\n")
    return [*written, meta_path]
