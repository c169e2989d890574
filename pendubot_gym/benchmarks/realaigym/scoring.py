"""RealAIGym's leaderboard criteria and scores, computed as their code computes them.

Source: ``double_pendulum/analysis/leaderboard.py`` (``leaderboard_scores``, ``get_swingup_time``,
``get_energy``, ...) and the leaderboard scripts that call it (weights and normalisers below);
read, not copied. Every function takes RealAIGym's trajectory layout, with optional leading batch
axes (all rows of a batch share one time grid):

* ``t`` -- ``(N,)`` or ``(..., N)`` sample times (s);
* ``x`` -- ``(..., N, 4)`` states ``(q1, q2, dq1, dq2)`` in **their** coordinates: ``q1`` the
  shoulder from hanging straight down, ``q2`` the elbow relative to link 1 (rad, rad/s); in the
  paper's coordinates ``qa = q1 - pi/2``, ``qu = q2``;
* ``u`` -- ``(..., N, 2)`` torques of both joints (N m), ``u[k]`` held from ``t[k]`` to ``t[k+1]``.

What their code does, and therefore this module (where a published description says otherwise,
the code wins; docs/realaigym.md lists these):

* The criteria use **both** joints' torques. In simulation the passive joint's recorded torque is
  0 (their simulator clips it to its torque limit 0); on the real rig the elbow motor's commanded
  friction compensation (up to about 0.5 N m) counts in every torque criterion.
* Swing-up time (``method="height"``, ``has_to_stay=True``): the end effector is "up" where
  ``-l1 cos q1 - l2 cos(q1 + q2) > 0.9 (l1 + l2)``; scanning back from the second-to-last sample
  to index 1, the time is that of the first sample of the final uninterrupted "up" stretch. The
  last sample is never tested and index 0 is never chosen; when the second-to-last sample is not
  up, the time is ``t[-1]``.
* Success: ``swingup_time < t[-1]`` (strictly).
* Energy ``sum_j sum_k |(q_j[k+1] - q_j[k]) u_j[k]|``; maximum torque ``max |u|`` over both
  joints; integrated torque ``sum_j sum_k |u_j[k]| dt_k``; torque cost ``sum_k u[k]^T u[k] dt_k``;
  smoothness ``sum_j std(diff u_j)`` (population standard deviation); velocity cost
  ``sum_k dq[k]^T dq[k] dt_k``. Sums run over ``k = 0 .. N-2``.
* Score v2: ``success * (1 - 1/5 sum_i tanh(pi w_i c_i / n_i))`` over swing-up time, energy,
  torque cost, smoothness and velocity cost, ``w_i = 1`` (the published formula omits the pi; their
  code has it). Score v1: ``success * (1 - sum_i w_i c_i / n_i)`` over all seven criteria.

Normalisers: :data:`V2_SIMULATION` (the simulation leaderboard) and :data:`V2_REAL_HARDWARE`
(the real-hardware leaderboards: 20 / 60 / 100 / 4 / 400 in their scripts, which reproduce the
published real-hardware scores; the 10 / 60 / 20 / 1 / 400 some summaries quote do not), and
:data:`V1_WEIGHTS` / :data:`V1_NORMALISERS` for v1.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pendubot_gym.sysid.recordings import Recording, load_recording, write_recording

__all__ = [
    "CRITERIA",
    "V2_CRITERIA",
    "V2_SIMULATION",
    "V2_REAL_HARDWARE",
    "V2_NORMALISERS",
    "V1_WEIGHTS",
    "V1_NORMALISERS",
    "LINK_LENGTHS",
    "MAX_STATE",
    "MAX_TIME",
    "MAX_TORQUE",
    "end_effector_height",
    "swingup_time",
    "criteria",
    "score_v2",
    "score_v1",
    "score_trajectory",
    "score_csv",
    "read_trajectory_csv",
    "write_trajectory_csv",
]

#: Every criterion, in the order of their v1 table.
CRITERIA = ("swingup_time", "energy", "max_tau", "integ_tau", "tau_cost", "tau_smoothness", "velocity_cost")
#: The five criteria of score v2 (weights 1, the rest 0).
V2_CRITERIA = ("swingup_time", "energy", "tau_cost", "tau_smoothness", "velocity_cost")

#: v2 normalisers of the simulation leaderboard (``simulation_v2/create_leaderboard.py``).
V2_SIMULATION: dict[str, float] = {
    "swingup_time": 20.0, "energy": 60.0, "tau_cost": 20.0, "tau_smoothness": 0.1, "velocity_cost": 400.0,
}
#: v2 normalisers of the real-hardware leaderboards (``real_hardware_*_v2/create_leaderboard.py``).
V2_REAL_HARDWARE: dict[str, float] = {
    "swingup_time": 20.0, "energy": 60.0, "tau_cost": 100.0, "tau_smoothness": 4.0, "velocity_cost": 400.0,
}
V2_NORMALISERS: dict[str, dict[str, float]] = {"simulation": V2_SIMULATION, "real_hardware": V2_REAL_HARDWARE}

#: v1 weights and normalisers (``simulation_v1`` and ``real_hardware_v1`` leaderboards).
V1_WEIGHTS: dict[str, float] = {
    "swingup_time": 0.2, "max_tau": 0.1, "energy": 0.1, "integ_tau": 0.1, "tau_cost": 0.1,
    "tau_smoothness": 0.2, "velocity_cost": 0.2,
}
V1_NORMALISERS: dict[str, float] = {
    "swingup_time": 10.0, "max_tau": 6.0, "energy": 100.0, "integ_tau": 60.0, "tau_cost": 360.0,
    "tau_smoothness": 12.0, "velocity_cost": 1000.0,
}

#: Bounds of the inputs (s, rad or rad/s, N m), orders of magnitude beyond any rig's, so that
#: every criterion (sums of squares over up to 10^9 samples) stays finite: larger values are refused.
MAX_TIME = 1e9
MAX_STATE = 1e30
MAX_TORQUE = 1e30

#: Link lengths ``(l1, l2)`` (m) of design C.1, for the end-effector height.
LINK_LENGTHS = (0.2, 0.3)

#: Columns of their CSV layout (``utils/csv_trajectory.py``) the criteria use (the recordings
#: loader's ``"dfki"`` layout).
_CSV_COLUMNS = ("time", "pos_meas1", "pos_meas2", "vel_meas1", "vel_meas2", "tau_con1", "tau_con2")


def _checked(t: Any, x: Any, u: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, x, u)`` as float64 arrays of consistent shapes; ``ValueError`` naming the field."""
    arrays = {}
    for name, value in (("t", t), ("x", x), ("u", u)):
        try:
            raw = np.asarray(value)
        except (TypeError, ValueError):
            raw = np.asarray(None)
        # complex parts would be dropped and booleans read as 0/1 torques: neither is a trajectory
        if raw.dtype.kind not in "fiu":
            raise ValueError(f"{name} must be an array of real numbers, got "
                             f"{'dtype ' + str(raw.dtype) if raw.dtype.kind != 'O' else type(value).__name__}")
        arrays[name] = np.asarray(raw, dtype=np.float64)
    t, x, u = arrays["t"], arrays["x"], arrays["u"]
    if x.ndim < 2 or x.shape[-1] != 4:
        raise ValueError(f"x must have shape (..., N, 4) (q1, q2, dq1, dq2), got {x.shape}")
    if u.ndim < 2 or u.shape[-1] != 2:
        raise ValueError(f"u must have shape (..., N, 2) (torques of both joints), got {u.shape}")
    n = x.shape[-2]
    if n < 2:
        raise ValueError(f"a trajectory needs at least 2 samples, got {n}")
    if u.shape[:-1] != x.shape[:-1]:
        raise ValueError(f"u has shape {u.shape}, x has {x.shape}: they need the same leading axes and samples")
    if t.shape[-1:] != (n,) or (t.ndim > 1 and t.shape != x.shape[:-1]):
        raise ValueError(f"t must have shape ({n},) or {x.shape[:-1]}, got {t.shape}")
    for name, arr in (("t", t), ("x", x), ("u", u)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains non-finite values")
    if np.any(np.diff(t, axis=-1) < 0.0):
        raise ValueError("t must be non-decreasing")
    for name, arr, limit in (("t", t, MAX_TIME), ("x", x, MAX_STATE), ("u", u, MAX_TORQUE)):
        big = np.abs(arr).max(initial=0.0)
        if big > limit:
            raise ValueError(f"{name} holds {big:.3g}, over the {limit:g} a trajectory's criteria are computed "
                             f"for (|{name}| <= {limit:g})")
    return t, x, u


def end_effector_height(x: np.ndarray, lengths: tuple[float, float] = LINK_LENGTHS) -> np.ndarray:
    """Height of link 2's tip above the shoulder (m), their forward kinematics: ``(..., N)``."""
    x = np.asarray(x, dtype=np.float64)
    return -lengths[0] * np.cos(x[..., 0]) - lengths[1] * np.cos(x[..., 0] + x[..., 1])


def swingup_time(t: np.ndarray, x: np.ndarray, lengths: tuple[float, float] = LINK_LENGTHS,
                 height: float = 0.9) -> np.ndarray:
    """Their ``get_swingup_time(method="height", has_to_stay=True)``, batched: ``(...)`` in s.

    The index is the first of the final run of "up" samples among indices ``1 .. N-2``; ``N-1``
    when sample ``N-2`` is not up (so the time is ``t[-1]`` and the run does not count as a
    success)."""
    x = np.asarray(x, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    n = x.shape[-2]
    up = end_effector_height(x, lengths) > height * (lengths[0] + lengths[1])
    scan = up[..., 1:n - 1]  # the samples their loop visits (indices 1 .. N-2)
    if scan.shape[-1] == 0:
        index = np.full(up.shape[:-1], n - 1)
    else:
        # last "not up" among the scanned samples; the stretch starts right after it
        not_up = ~scan
        last_not_up = scan.shape[-1] - 1 - np.argmax(not_up[..., ::-1], axis=-1)
        start = np.where(not_up.any(axis=-1), last_not_up + 1, 0) + 1  # back to full indices
        index = np.where(scan[..., -1], start, n - 1)
    return np.take_along_axis(np.broadcast_to(t, up.shape), index[..., None], axis=-1)[..., 0]


def criteria(t: Any, x: Any, u: Any, lengths: tuple[float, float] = LINK_LENGTHS) -> dict[str, np.ndarray]:
    """Every criterion of :data:`CRITERIA` and ``success`` (float 0/1), batched over leading axes.

    Units: s, J, N m, N m s, N^2 m^2 s, N m, rad^2/s."""
    t, x, u = _checked(t, x, u)
    dt = np.diff(t, axis=-1)
    u0 = u[..., :-1, :]
    v0 = x[..., :-1, 2:]
    su = swingup_time(t, x, lengths)
    out = {
        "swingup_time": su,
        "energy": np.abs(np.diff(x[..., :2], axis=-2) * u0).sum(axis=-2).sum(axis=-1),
        "max_tau": np.abs(u).max(axis=(-2, -1)),
        "integ_tau": (np.abs(u0) * dt[..., None]).sum(axis=-2).sum(axis=-1),
        "tau_cost": ((u0 ** 2).sum(axis=-1) * dt).sum(axis=-1),
        "tau_smoothness": np.std(np.diff(u, axis=-2), axis=-2).sum(axis=-1),
        "velocity_cost": ((v0 ** 2).sum(axis=-1) * dt).sum(axis=-1),
    }
    out["success"] = (su < t[..., -1]).astype(np.float64)
    return out


def _normalisers(normalisers: str | Mapping[str, float]) -> Mapping[str, float]:
    if isinstance(normalisers, str):
        try:
            return V2_NORMALISERS[normalisers]
        except KeyError:
            raise ValueError(f"unknown normalisers {normalisers!r}; known: {sorted(V2_NORMALISERS)}") from None
    missing = sorted(set(V2_CRITERIA) - set(normalisers))
    if missing:
        raise ValueError(f"normalisers miss {missing}")
    return normalisers


def score_v2(crit: Mapping[str, Any], normalisers: str | Mapping[str, float] = "simulation") -> np.ndarray:
    """``success * (1 - 1/5 sum tanh(pi c / n))`` over :data:`V2_CRITERIA` (``crit`` from
    :func:`criteria`); ``normalisers`` a name of :data:`V2_NORMALISERS` or a mapping."""
    norm = _normalisers(normalisers)
    total = sum(np.tanh(np.pi * np.asarray(crit[k], dtype=np.float64) / norm[k]) for k in V2_CRITERIA)
    return np.asarray(crit["success"], dtype=np.float64) * (1.0 - total / len(V2_CRITERIA))


def score_v1(crit: Mapping[str, Any]) -> np.ndarray:
    """``success * (1 - sum w c / n)`` over all seven criteria (:data:`V1_WEIGHTS`)."""
    total = sum(V1_WEIGHTS[k] * np.asarray(crit[k], dtype=np.float64) / V1_NORMALISERS[k] for k in CRITERIA)
    return np.asarray(crit["success"], dtype=np.float64) * (1.0 - total)


def score_trajectory(t: Any, x: Any, u: Any, lengths: tuple[float, float] = LINK_LENGTHS) -> dict[str, Any]:
    """Every criterion, ``success``, ``score_v2_simulation``, ``score_v2_real_hardware`` and
    ``score_v1`` of a trajectory (or a batch) in their layout; scalars become Python floats."""
    crit = criteria(t, x, u, lengths)
    out: dict[str, Any] = dict(crit)
    out["score_v2_simulation"] = score_v2(crit, "simulation")
    out["score_v2_real_hardware"] = score_v2(crit, "real_hardware")
    out["score_v1"] = score_v1(crit)
    return {k: (float(v) if np.ndim(v) == 0 else v) for k, v in out.items()}


def read_trajectory_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t (N,), x (N, 4), u (N, 2))`` from a CSV in their layout (``time``, ``pos_meas1/2``,
    ``vel_meas1/2``, ``tau_con1/2``; other columns ignored; ``.gz`` read transparently): the
    measured states (their coordinates) and commanded torques, as their ``leaderboard_scores``
    reads them. Read by the project's one recordings loader
    (:func:`pendubot_gym.sysid.recordings.load_recording`, layout ``"dfki"``); ``ValueError``
    naming the file and the problem."""

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"trajectory file not found: {path}")
    try:
        rec = load_recording(path, layout="dfki")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path.name}: not a CSV in RealAIGym's layout ({exc.reason})") from None
    except (OSError, EOFError) as exc:  # e.g. a .gz that is not gzip
        raise ValueError(f"{path.name}: not a CSV in RealAIGym's layout ({exc})") from None
    if rec.dq is None or rec.tau_cmd is None:
        raise ValueError(f"{path.name}: needs the columns {list(_CSV_COLUMNS)} of RealAIGym's layout")
    x = np.column_stack([rec.q[:, 0] + 0.5 * np.pi, rec.q[:, 1], rec.dq])  # back to their coordinates
    return np.array(rec.t), x, np.array(rec.tau_cmd)


def write_trajectory_csv(path: str | Path, t: Any, x: Any, u: Any) -> Path:
    """Write a trajectory in their layout (their ``sim_swingup.csv``, what :func:`score_csv` and
    their ``leaderboard_scores`` read): ``time, pos_meas1, pos_meas2, vel_meas1, vel_meas2,
    tau_con1, tau_con2``; ``t (N,)`` strictly increasing, ``x (N, 4)`` in their coordinates,
    ``u (N, 2)``; by the project's one recordings writer
    (:func:`pendubot_gym.sysid.recordings.write_recording`, layout ``"dfki"``, 17 significant
    digits; ``.gz`` compressed). ``ValueError`` naming the field for bad shapes or values."""

    t, x, u = _checked(t, x, u)
    if x.ndim != 2:
        raise ValueError(f"one trajectory per file: x must have shape (N, 4), got {x.shape}")
    q = np.column_stack([x[:, 0] - 0.5 * np.pi, x[:, 1]])  # the loader's paper coordinates
    rec = Recording(t, q, tau_cmd=u, dq=x[:, 2:], name=Path(path).name)
    return write_recording(rec, path, layout="dfki")


def score_csv(path: str | Path, lengths: tuple[float, float] = LINK_LENGTHS) -> dict[str, Any]:
    """:func:`score_trajectory` of a CSV file in their layout."""
    return score_trajectory(*read_trajectory_csv(path), lengths=lengths)
