"""Recordings of a pendubot: load a CSV layout into the paper's coordinates, and write one back.

A :class:`Recording` holds one run in this package's conventions: time ``t`` (s, strictly
increasing, jitter allowed, no interval over :data:`MAX_GAP` median intervals), angles ``q = (qa,
qu)`` (rad; ``qa`` the shoulder link from the horizontal, ``qu`` the elbow relative to link 1,
counter-clockwise positive), optionally the rig's own velocities ``dq`` (rad/s), the **commanded**
joint torques ``tau_cmd = (tau_a, tau_u)`` (N m; zero on a passive elbow) and optionally the
**measured** ones ``tau_meas``. Row ``k`` holds the state sampled at ``t[k]`` and the torque
commanded from ``t[k]`` on (held until ``t[k + 1]``).

A :class:`Layout` says how a CSV file stores these: which column holds which quantity, where the
shoulder angle's zero is (``"hanging"`` straight down, as RealAIGym's rigs, or ``"horizontal"``,
the paper's), the angle unit (``"rad"`` or ``"deg"``), whether the elbow angle is relative to
link 1 or absolute, and the time unit. Named layouts: ``"dfki"`` (RealAIGym's ``double_pendulum``
``trajectory.csv``: ``time, pos_meas1/2, vel_meas1/2, tau_con1/2, tau_meas1/2``, from hanging, rad)
and ``"pendubot_gym"`` (this package's own, the paper's coordinates)::

    from pendubot_gym.sysid import load_recording, write_recording
    rec = load_recording("trajectory.csv", layout="dfki")
    write_recording(rec, "copy.csv", layout="dfki")       # the same file layout back
    rec = load_recording("mine.csv", layout={"columns": {"time": "t", "qa": "theta1", ...},
                                             "zero": "horizontal", "unit": "deg"})

:func:`record_episode` runs a policy or an action sequence in an env and returns what its
sensors reported as a :class:`Recording`, so simulated rollouts are data in the same layout.
"""

from __future__ import annotations

import csv
import dataclasses
import gzip
import math
import re
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Layout", "LAYOUTS", "MAX_GAP", "ROUND_TRIP_ULPS", "Recording", "check_times", "find_recordings",
           "resolve_layout", "load_recording", "write_recording", "record_episode"]

#: The quantities a layout maps to columns; the first three are required.
QUANTITIES: tuple[str, ...] = (
    "time", "qa", "qu", "dqa", "dqu", "tau_cmd_a", "tau_cmd_u", "tau_meas_a", "tau_meas_u",
)
_REQUIRED = ("time", "qa", "qu")
_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
#: A sample interval longer than this many median intervals is a gap, not jitter: refused (split
#: the recording there), since replaying across it would integrate the whole gap.
MAX_GAP = 100.0
#: Round-trip bound of a converting layout (see :func:`write_recording`): units in the last place.
ROUND_TRIP_ULPS = 4.0
#: A field of a recording CSV: a decimal number in ASCII (``nan`` / ``inf`` too, refused later as
#: non-finite with the row); Python's ``float`` would also take ``1_0``, non-ASCII digits and more.
_NUMBER = re.compile(r"\s*[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|nan|inf|infinity)\s*",
                     re.IGNORECASE | re.ASCII)


def check_times(t: np.ndarray, where: str, rows: np.ndarray | None = None) -> None:
    """Refuse sample times ``t`` (s, ``(n,)``) that are non-finite, do not increase strictly, or
    have an interval over :data:`MAX_GAP` median intervals; ``ValueError`` starting with ``where``
    and naming the row (``rows[k]``, e.g. the file's line numbers, else the sample index ``k``)."""
    def row(k: int) -> str:
        return f"line {int(rows[k])}" if rows is not None else f"row {k}"

    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ValueError(f"{where}: time is not finite at {row(bad[0])} ({float(t[bad[0]])!r})")
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        word = "repeats" if dt[k - 1] == 0 else "goes back from"
        raise ValueError(f"{where}: time must increase strictly; at {row(k)} it {word} {float(t[k - 1])!r} s "
                         f"(to {float(t[k])!r} s)")
    if dt.size:
        median = float(np.median(dt))
        bad = np.flatnonzero(dt > MAX_GAP * median)
        if bad.size:
            k = int(bad[0]) + 1
            raise ValueError(f"{where}: time stamps too irregular: {row(k)} comes {float(dt[k - 1]):.6g} s after "
                             f"the one before, over {MAX_GAP:g} times the median interval {median:.6g} s "
                             "(a gap: split the recording there)")


@dataclass(frozen=True)
class Layout:
    """How a CSV file stores a recording.

    ``columns`` maps quantities (:data:`QUANTITIES`) to column names; ``time``, ``qa``, ``qu``
    are required, at least one of ``tau_cmd_a`` / ``tau_meas_a`` is needed to identify anything.
    ``zero``: ``"hanging"`` (file angle 0 = shoulder link straight down, ``qa = q1 - pi/2``) or
    ``"horizontal"`` (the paper's). ``unit``: ``"rad"`` or ``"deg"`` (angles and velocities).
    ``elbow``: ``"relative"`` (to link 1, the paper's) or ``"absolute"`` (link 2 from the same zero
    as link 1). ``time_unit``: ``"s"``, ``"ms"`` or ``"us"``. Angles are counter-clockwise positive.
    ``optional``: quantities whose column a file may lack (read as absent, a missing torque column
    as zeros beside a present one); every other column named must be in the file. The named
    layouts make all but ``time``, ``qa``, ``qu`` optional; columns a mapping names itself are not.
    """

    columns: Mapping[str, str]
    zero: str = "horizontal"
    unit: str = "rad"
    elbow: str = "relative"
    time_unit: str = "s"
    optional: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.columns, Mapping):
            raise ValueError(f"layout.columns must be a mapping of quantities to columns, got {self.columns!r}")
        columns = dict(self.columns)
        unknown = sorted(set(columns) - set(QUANTITIES))
        if unknown:
            raise ValueError(f"layout.columns: unknown quantities {unknown}; known: {list(QUANTITIES)}")
        missing = [q for q in _REQUIRED if q not in columns]
        if missing:
            raise ValueError(f"layout.columns must name the columns of {missing}")
        for q, name in columns.items():
            if not isinstance(name, str) or not name:
                raise ValueError(f"layout.columns.{q} must be a column name, got {name!r}")
        if len(set(columns.values())) != len(columns):
            raise ValueError(f"layout.columns: one column mapped to two quantities: {columns}")
        if isinstance(self.optional, str) or not all(isinstance(q, str) for q in self.optional):
            raise ValueError(f"layout.optional must be a list of quantities, got {self.optional!r}")
        optional = tuple(self.optional)
        bad = sorted(set(optional) - (set(columns) - set(_REQUIRED)))
        if bad:
            raise ValueError(f"layout.optional: {bad} are not optional columns of this layout")
        object.__setattr__(self, "optional", optional)
        choices = (("zero", self.zero, ("hanging", "horizontal")), ("unit", self.unit, ("rad", "deg")),
                   ("elbow", self.elbow, ("relative", "absolute")), ("time_unit", self.time_unit, tuple(_TIME_UNITS)))
        for name, value, allowed in choices:
            if value not in allowed:
                raise ValueError(f"layout.{name} must be one of {list(allowed)}, got {value!r}")
        object.__setattr__(self, "columns", columns)

    @property
    def angle_scale(self) -> float:
        """File angle unit to rad."""
        return math.pi / 180.0 if self.unit == "deg" else 1.0

    @property
    def offset(self) -> float:
        """``qa = file_q1 * angle_scale - offset`` (rad)."""
        return math.pi / 2 if self.zero == "hanging" else 0.0


LAYOUTS: dict[str, Layout] = {
    # RealAIGym double_pendulum trajectory.csv (data/experiment_records/...): their q1 is from hanging
    "dfki": Layout(
        columns={"time": "time", "qa": "pos_meas1", "qu": "pos_meas2", "dqa": "vel_meas1", "dqu": "vel_meas2",
                 "tau_cmd_a": "tau_con1", "tau_cmd_u": "tau_con2", "tau_meas_a": "tau_meas1",
                 "tau_meas_u": "tau_meas2"},
        zero="hanging", optional=QUANTITIES[3:],
    ),
    "pendubot_gym": Layout(columns={q: q for q in QUANTITIES}, optional=QUANTITIES[3:]),
}


def resolve_layout(layout: str | Mapping[str, Any] | Layout) -> Layout:
    """A layout name (:data:`LAYOUTS`), a mapping of :class:`Layout`'s fields (optionally with
    ``"preset"`` naming a layout to start from), or a :class:`Layout`."""
    if isinstance(layout, Layout):
        return layout
    if isinstance(layout, str):
        try:
            return LAYOUTS[layout]
        except KeyError:
            raise ValueError(f"unknown layout {layout!r}; known: {sorted(LAYOUTS)}") from None
    if isinstance(layout, Mapping):
        spec = dict(layout)
        base = resolve_layout(spec.pop("preset")) if "preset" in spec else None
        unknown = sorted(set(spec) - {f.name for f in dataclasses.fields(Layout)})
        if unknown:
            raise ValueError(f"unknown layout key(s) {unknown}; known: {[f.name for f in dataclasses.fields(Layout)]}")
        if base is not None:
            if "columns" in spec:
                if not isinstance(spec["columns"], Mapping):
                    raise ValueError(f"layout.columns must be a mapping of quantities to columns, "
                                     f"got {spec['columns']!r}")
                given = dict(spec["columns"])
                spec["columns"] = {**base.columns, **given}
                # a column the mapping names itself must be in the file
                spec.setdefault("optional", tuple(q for q in base.optional if q not in given))
            return dataclasses.replace(base, **spec)
        if "columns" not in spec:
            raise ValueError("layout mapping needs 'columns' (or 'preset')")
        return Layout(**spec)
    raise ValueError(f"layout must be a name, a mapping or a Layout, got {type(layout).__name__}")


@dataclass(frozen=True)
class Recording:
    """One run in the paper's coordinates (see the module docstring). Arrays are float64:
    ``t`` ``(n,)``, ``q``, ``dq``, ``tau_cmd``, ``tau_meas`` ``(n, 2)`` (columns: shoulder, elbow)."""

    t: np.ndarray
    q: np.ndarray
    tau_cmd: np.ndarray | None = None
    tau_meas: np.ndarray | None = None
    dq: np.ndarray | None = None
    name: str = "recording"
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=np.float64)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"{self.name}: t must be 1-D with at least 2 samples, got shape {t.shape}")
        check_times(t, self.name)
        object.__setattr__(self, "t", t)
        for name in ("q", "tau_cmd", "tau_meas", "dq"):
            value = getattr(self, name)
            if value is None:
                if name == "q":
                    raise ValueError(f"{self.name}: q is required")
                continue
            arr = np.array(value, dtype=np.float64)
            if arr.shape != (t.size, 2):
                raise ValueError(f"{self.name}: {name} must have shape ({t.size}, 2), got {arr.shape}")
            rows = np.flatnonzero(~np.isfinite(arr).all(axis=1))
            if rows.size:
                raise ValueError(f"{self.name}: {name} has non-finite values (row {rows[0]})")
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        if self.tau_cmd is None and self.tau_meas is None:
            raise ValueError(f"{self.name}: needs tau_cmd or tau_meas (the torques applied)")
        t.flags.writeable = False

    @property
    def n(self) -> int:
        return int(self.t.size)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def torque(self, which: str) -> np.ndarray:
        """``"commanded"`` or ``"measured"`` torques ``(n, 2)``; ``ValueError`` if not recorded."""
        if which not in ("commanded", "measured"):
            raise ValueError(f"torque input must be 'commanded' or 'measured', got {which!r}")
        tau = self.tau_cmd if which == "commanded" else self.tau_meas
        if tau is None:
            raise ValueError(f"{self.name}: no {which} torque recorded")
        return tau

    def slice(self, start: int, stop: int) -> Recording:
        """Rows ``start:stop`` as a recording of their own (time not shifted)."""
        def cut(a):
            return None if a is None else a[start:stop]
        return Recording(self.t[start:stop], self.q[start:stop], cut(self.tau_cmd), cut(self.tau_meas),
                         cut(self.dq), f"{self.name}[{start}:{stop}]", dict(self.meta))


def _open(path: Path, mode: str):
    """``path`` as a UTF-8 text file (a byte-order mark skipped when reading); a ``.gz`` file
    through gzip (RealAIGym ships recordings compressed)."""
    encoding = "utf-8-sig" if mode == "r" else "utf-8"
    if path.suffix == ".gz":
        return gzip.open(path, mode + "t", newline="", encoding=encoding)
    return open(path, mode, newline="", encoding=encoding)


def _read_csv(path: Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """The header, the numbers ``(n, columns)`` and each data row's line number in the file;
    ``ValueError`` naming the file (and the line) for anything that is not such a CSV."""
    try:
        with _open(path, "r") as fh:
            reader = csv.reader(fh)
            header: list[str] = []
            for row in reader:  # blank lines before the header are skipped, as between rows
                if row and any(c.strip() for c in row):
                    header = [h.strip() for h in row]
                    break
            if not header:
                raise ValueError(f"{path}: empty file (no header line)")
            seen: set[str] = set()
            for h in header:
                if h in seen:
                    raise ValueError(f"{path}: column {h!r} appears twice in the header")
                seen.add(h)
            rows, lines = [], []
            for row in reader:
                if not row or all(not c.strip() for c in row):
                    continue
                k = reader.line_num
                if len(row) != len(header):
                    raise ValueError(f"{path}: line {k} has {len(row)} fields, the header {len(header)}")
                for c, h in zip(row, header, strict=True):
                    if not _NUMBER.fullmatch(c):
                        raise ValueError(f"{path}: line {k}, column {h!r}: {c[:40]!r} is not a number")
                rows.append([float(c) for c in row])
                lines.append(k)
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a UTF-8 text file (byte {exc.object[exc.start]:#04x} at offset "
                         f"{exc.start} cannot be decoded)") from None
    except csv.Error as exc:
        raise ValueError(f"{path}: not a readable CSV ({exc})") from None
    except (gzip.BadGzipFile, EOFError, zlib.error) as exc:
        raise ValueError(f"{path}: not a gzip file ({exc or type(exc).__name__})") from None
    if not rows:
        raise ValueError(f"{path}: no data rows after the header")
    return header, np.array(rows, dtype=np.float64), np.array(lines, dtype=np.int64)


def find_recordings(paths: Sequence[str | Path]) -> list[Path]:
    """CSV files from paths that are files, or folders holding ``trajectory.csv`` (RealAIGym's
    ``experiment_records`` layout, named after the folder) or ``*.csv`` files."""
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_file():
            out.append(p)
        elif p.is_dir():
            found = sorted(p.rglob("trajectory.csv")) or sorted(p.glob("*.csv"))
            if not found:
                raise ValueError(f"{p}: no trajectory.csv or *.csv inside")
            out.extend(found)
        else:
            raise ValueError(f"{p}: no such file or folder")
    return out


def load_recording(path: str | Path, layout: str | Mapping[str, Any] | Layout = "dfki",
                   name: str | None = None) -> Recording:
    """Read a CSV file written in ``layout`` into a :class:`Recording` in the paper's coordinates.

    Raises ``ValueError`` naming the file (and the line and column where there is one) for
    a file that is not UTF-8 text (a byte-order mark is skipped) or not gzip though ``.gz``, no
    header or no rows, a repeated header column, a column the layout names that the file lacks
    (unless in ``layout.optional``), a field that is not a decimal number, a non-finite value,
    and time stamps that are not finite, do not increase strictly or leave a gap
    (:func:`check_times`).
    """
    path = Path(path)
    lay = resolve_layout(layout)
    if path.is_dir():
        raise ValueError(f"{path}: a folder, not a recording file")
    header, data, lines = _read_csv(path)
    missing = [f"{q} ({c!r})" for q, c in lay.columns.items() if c not in header and q not in lay.optional]
    if missing:
        raise ValueError(f"{path}: missing column(s) {missing}; the file has {header}")
    for i, h in enumerate(header):
        bad = np.flatnonzero(~np.isfinite(data[:, i]))
        if bad.size and h in lay.columns.values():
            raise ValueError(f"{path}: line {int(lines[bad[0]])}, column {h!r}: "
                             f"not finite ({float(data[bad[0], i])!r})")

    columns = {q: data[:, header.index(c)] for q, c in lay.columns.items() if c in header}
    t, q, dq, tau_cmd, tau_meas = _from_file(columns, lay)
    check_times(t, str(path), rows=lines)
    return Recording(t, q, tau_cmd, tau_meas, dq, name=name or path.stem,
                     meta={"source": str(path), "layout": dataclasses.asdict(lay)})


def _from_file(columns: Mapping[str, np.ndarray], lay: Layout) -> tuple[np.ndarray, ...]:
    """``(t, q, dq, tau_cmd, tau_meas)`` in the paper's coordinates from a file's columns
    (``{quantity: (n,) values}`` in ``lay``'s units; ``dq`` and the torques ``None`` when absent,
    a missing torque column beside a present one zeros)."""
    n = len(columns["time"])

    def pair(a: str, b: str) -> np.ndarray | None:
        xa, xb = columns.get(a), columns.get(b)
        if xa is None and xb is None:
            return None
        return np.column_stack([np.zeros(n) if xa is None else xa, np.zeros(n) if xb is None else xb])

    s = lay.angle_scale
    q1, q2 = s * columns["qa"], s * columns["qu"]
    if lay.elbow == "absolute":
        q2 = q2 - q1
    q = np.column_stack([q1 - lay.offset, q2])
    dq = None
    if "dqa" in columns and "dqu" in columns:
        dq = s * np.column_stack([columns["dqa"], columns["dqu"]])
        if lay.elbow == "absolute":
            dq[:, 1] -= dq[:, 0]
    t = columns["time"] * _TIME_UNITS[lay.time_unit]
    return t, q, dq, pair("tau_cmd_a", "tau_cmd_u"), pair("tau_meas_a", "tau_meas_u")


def _file_values(rec: Recording, lay: Layout) -> dict[str, np.ndarray]:
    """``rec``'s quantities in ``lay``'s units and conventions (the columns to write)."""
    s = lay.angle_scale
    q1 = rec.q[:, 0] + lay.offset if lay.offset else rec.q[:, 0]  # (-0.0 + 0.0 would lose a sign)
    # an absolute elbow angle is link 2's from the same zero as link 1's
    absolute = lay.elbow == "absolute"
    q2 = rec.q[:, 1] + q1 if absolute else rec.q[:, 1]
    values: dict[str, np.ndarray] = {"time": rec.t / _TIME_UNITS[lay.time_unit], "qa": q1 / s, "qu": q2 / s}
    if rec.dq is not None:
        values["dqa"] = rec.dq[:, 0] / s
        values["dqu"] = (rec.dq[:, 1] + rec.dq[:, 0] if absolute else rec.dq[:, 1]) / s
    for key, tau in (("tau_cmd", rec.tau_cmd), ("tau_meas", rec.tau_meas)):
        if tau is not None:
            values[f"{key}_a"], values[f"{key}_u"] = tau[:, 0], tau[:, 1]
    return values


def write_recording(rec: Recording, path: str | Path, layout: str | Mapping[str, Any] | Layout = "dfki") -> Path:
    """Write ``rec`` as a CSV file in ``layout`` (the inverse of :func:`load_recording`); quantities
    the recording lacks are left out. Numbers are written as the shortest decimal that reads back
    as the same float64, so a layout in this package's conventions (rad, s, ``"horizontal"`` zero,
    ``"relative"`` elbow, e.g. ``"pendubot_gym"``) round-trips to the bit. A conversion (deg,
    ms, us, the ``"hanging"`` zero, the ``"absolute"`` elbow) is one rounded floating-point
    operation each way: a value comes back within :data:`ROUND_TRIP_ULPS` units in the last place
    of the largest magnitude it is computed from (``|t|``; ``|qa| + pi/2`` for a hanging zero;
    ``|q_link1| + |q_link2|`` for an absolute elbow), e.g. 2e-15 rad for angles under 2 pi.
    ``ValueError`` for a value the file cannot hold (non-finite after the conversion), naming
    the quantity and row."""
    path = Path(path)
    lay = resolve_layout(layout)
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused below, naming the row
        values = _file_values(rec, lay)
    names = [q for q in QUANTITIES if q in values and q in lay.columns]
    # a passive elbow's zero torque may go without a column: the loader reads it back as zeros
    lost = sorted(q for q in set(values) - set(names) if not (q.endswith("_u") and q.startswith("tau")
                                                              and not np.any(values[q])))
    if lost:
        raise ValueError(f"layout has no column for {lost}; add them to layout.columns")
    for q in names:
        bad = np.flatnonzero(~np.isfinite(values[q]))
        if bad.size:
            raise ValueError(f"{rec.name}: {q} at row {int(bad[0])} is not finite in layout column "
                             f"{lay.columns[q]!r} (a value too large for its conversion)")
    # what the loader will make of the file: refused here rather than written unreadable
    with np.errstate(over="ignore", invalid="ignore"):
        back = _from_file({q: values[q] for q in names}, lay)
    check_times(back[0], f"{rec.name}: written in this layout")
    for q, arr in zip(("q", "dq"), back[1:3], strict=True):
        if arr is not None and not np.all(np.isfinite(arr)):
            row = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
            raise ValueError(f"{rec.name}: {q} at row {row} would read back non-finite in this layout")
    path.parent.mkdir(parents=True, exist_ok=True)
    with _open(path, "w") as fh:
        w = csv.writer(fh)
        w.writerow([lay.columns[q] for q in names])
        for row in np.column_stack([values[q] for q in names]):
            w.writerow([repr(float(v)) for v in row])
    return path


def record_episode(env: Any, actions: Sequence[Any] | np.ndarray | Callable[[np.ndarray], Any],
                   n_steps: int | None = None, seed: int | None = None, options: Mapping[str, Any] | None = None,
                   name: str = "episode") -> Recording:
    """Run one episode of a pendubot env (any wrapper) and return it as a :class:`Recording`.

    ``actions`` is a sequence of actions or a callable ``obs -> action`` (e.g. a policy's
    ``lambda o: policy.predict(o)[0]``); ``n_steps`` defaults to the sequence's length. Row ``k``
    holds what the sensors reported before step ``k`` (angles from the observation's cos/sin,
    unwrapped, and its velocities: noise, filter and delay included), the commanded torque of
    step ``k`` (action times the torque limit, plus external torques) in ``tau_cmd`` and the
    torque the plant received (after torque response and noise) in ``tau_meas``. The episode
    stops early when it ends; the true states are in ``meta["true_state"]``.
    """
    base = env.unwrapped
    limit = float(base.config.torque_limit)
    dt = float(base.config.control_dt)
    if callable(actions):
        if n_steps is None:
            raise ValueError("record_episode: n_steps is required with a policy")
        policy = actions
    else:
        seq = list(actions)
        n_steps = len(seq) if n_steps is None else int(n_steps)
        if n_steps > len(seq):
            raise ValueError(f"record_episode: {n_steps} steps asked, {len(seq)} actions given")
        it = iter(seq)

        def policy(obs):
            return next(it)
    obs, info = env.reset(seed=seed, options=options)
    t, q, dq, cmd, applied, true = [], [], [], [], [], []
    for k in range(n_steps):
        a = np.asarray(policy(obs), dtype=np.float32).reshape(1)
        q.append((math.atan2(obs[1], obs[0]), math.atan2(obs[3], obs[2])))
        dq.append((float(obs[4]), float(obs[5])))
        true.append(info["state"])
        t.append(k * dt)
        obs, _, terminated, truncated, info = env.step(a)
        ext = info["external_torque"]
        cmd.append((float(np.clip(a[0], -1, 1)) * limit + ext[0], ext[1]))
        applied.append((info["torque"] + ext[0], ext[1]))
        if terminated or truncated:
            break
    q = np.unwrap(np.array(q), axis=0)
    return Recording(np.array(t), q, np.array(cmd), np.array(applied), np.array(dq, dtype=np.float64), name=name,
                     meta={"source": "env", "env": getattr(env.spec, "id", None) if env.spec else None,
                           "control_dt": dt, "true_state": np.array(true)})
