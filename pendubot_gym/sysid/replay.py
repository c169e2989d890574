"""Replay: simulate many windows of many recordings in one batched run of the kernel.

Each window starts from a state ``x0`` (paper coordinates, ``(qa, qu, dqa, dqu)``) at its first
sample time and is driven by a piecewise-constant (zero-order hold) torque on both joints: the
command ``torques[w, j]`` (N m, ``(tau_a, tau_u)``) holds from ``torque_times[w, j]`` to the next
one, and reaches the joints ``delay`` seconds late (the actuation delay). The sample times may be
jittered. The windows are integrated side by side with :func:`pendubot_gym.dynamics.kernel.integrate_batch`
(the env's kernel, classical RK4): one call per integration segment, a segment being the time
between two consecutive events of a window (a sample time, or a delayed torque switch), split
into equal RK4 substeps of at most ``sim_dt`` and short enough for the friction's stiffness
(``h * kernel.stiffness_bound(p) <= 2``, the rule of :func:`pendubot_gym.dynamics.kernel.substeps_for`).

    from pendubot_gym.sysid.replay import simulate, window_starts, replay_windows
    sim = simulate(p, x0, times, torque_times, torques, delay=0.004)   # states (W, K, 4)
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pendubot_gym.dynamics import kernel
from pendubot_gym.sysid.recordings import Recording

__all__ = ["Simulation", "Plan", "plan", "run", "simulate", "Windows", "window_starts", "plan_windows",
           "replay_windows"]

#: Events closer than this (s) are one event: a delayed switch that lands on a sample time.
_MERGE = 1e-9
#: ``h * lambda`` bound of the substeps (as :func:`pendubot_gym.dynamics.kernel.substeps_for`'s default).
_MAX_H_LAMBDA = 2.0


def _real(name: str, value: object, minimum: float = 0.0, inclusive: bool = False, allow_inf: bool = False) -> float:
    """``value`` as a Python float (so the compiled kernel sees one argument type whatever the
    caller passed: ``np.float32``, ``np.int32``, ``int``), ``> minimum`` (``>=`` with
    ``inclusive``), finite unless ``allow_inf``; else a ``ValueError`` naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {repr(value)[:40]}")
    try:
        x = float(value)
    except OverflowError:  # an integer beyond float64
        x = math.inf if value > 0 else -math.inf
    if math.isnan(x) or (math.isinf(x) and not allow_inf) or x < minimum or (x == minimum and not inclusive):
        bound = f"{'>=' if inclusive else '>'} {minimum:g}"
        raise ValueError(f"{name} must be a {'' if allow_inf else 'finite '}number {bound}, got {repr(value)[:40]}")
    return x


@dataclass(frozen=True)
class Simulation:
    """``states`` ``(W, K, 4)`` at the windows' sample times (row ``k = 0`` is ``x0``); a window
    whose integration diverged (non-finite or faster than ``v_max``) is flagged in ``diverged``
    ``(W,)`` and holds NaN from the first sample after the divergence on."""

    states: np.ndarray
    diverged: np.ndarray


@dataclass(frozen=True)
class Plan:
    """The integration segments of ``W`` windows, independent of the model: sample ``times``
    ``(W, K)``, segment ``lengths`` ``(W, S)`` (s; padding has length 0) and ``torques``
    ``(W, S, 2)`` (N m, the delayed command acting over each segment), and ``ends`` ``(W, K - 1)``:
    sample ``k >= 1`` is the state after segment ``ends[w, k - 1]``. Built once by :func:`plan`,
    run with any number of models by :func:`run`."""

    times: np.ndarray
    lengths: np.ndarray
    torques: np.ndarray
    ends: np.ndarray

    def tile(self, reps: int) -> Plan:
        """The same windows ``reps`` times over (rows ``r W + w``), e.g. for several models."""
        return Plan(np.tile(self.times, (reps, 1)), np.tile(self.lengths, (reps, 1)),
                    np.tile(self.torques, (reps, 1, 1)), np.tile(self.ends, (reps, 1)))


def _floats(name: str, value: object) -> np.ndarray:
    """``value`` as a C-contiguous float64 array; ``ValueError`` naming ``name`` for what is not
    an array of real numbers (complex, bool, strings, objects)."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):  # ragged nested lists
        raise ValueError(f"{name} must be an array of real numbers, got {type(value).__name__}") from None
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"{name} must be an array of real numbers, got dtype {arr.dtype}")
    return np.array(arr, dtype=np.float64, order="C")


def plan(times: np.ndarray, torque_times: np.ndarray, torques: np.ndarray, delay: float = 0.0) -> Plan:
    """The segments of :func:`simulate`'s windows (see there for the arguments)."""
    times = _floats("times", times)
    torque_times = _floats("torque_times", torque_times)
    torques = _floats("torques", torques)
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(torque_times))):
        raise ValueError("times and torque_times must be finite")
    if times.ndim != 2 or times.shape[1] < 2:
        raise ValueError(f"times must be (W, K) with K >= 2 samples, got {times.shape}")
    w_count, k_count = times.shape
    if torque_times.ndim != 2 or torque_times.shape[0] != w_count or torques.shape != (*torque_times.shape, 2):
        raise ValueError(f"torque_times (W, J) and torques (W, J, 2) must match times' W = {w_count}, got "
                         f"{torque_times.shape} and {torques.shape}")
    if not (np.all(np.diff(times, axis=1) > 0) and np.all(np.diff(torque_times, axis=1) > 0)):
        raise ValueError("times and torque_times must increase strictly along each window")
    if not np.all(np.isfinite(torques)):
        raise ValueError("torques must be finite")
    delay = _real("delay (s)", delay, inclusive=True)
    per_window = []
    for w in range(w_count):
        t = times[w]
        switches = torque_times[w] + delay
        inside = switches[(switches > t[0] + _MERGE) & (switches < t[-1] - _MERGE)]
        if inside.size:  # switches that land on a sample time are no extra events
            i = np.searchsorted(t, inside)
            near = np.minimum(np.abs(inside - t[np.maximum(i - 1, 0)]), np.abs(t[np.minimum(i, t.size - 1)] - inside))
            inside = inside[near > _MERGE]
        events = np.union1d(t, inside) if inside.size else t.copy()
        if inside.size:
            # merge a switch into a sample time it (nearly) lands on
            events = events[np.concatenate([[True], np.diff(events) > _MERGE])]
            events[np.searchsorted(events, t - _MERGE / 2)] = t  # sample times exactly
        j = np.searchsorted(switches, events[:-1] + _MERGE / 2, side="right") - 1
        if j.min() < 0:
            raise ValueError(f"window {w}: no torque command before t = {events[0]!r} s "
                             f"(the first command reaches the joints at {switches[0]!r} s)")
        ends = np.searchsorted(events, t[1:]) - 1 if inside.size else np.arange(k_count - 1)
        per_window.append((np.diff(events), torques[w, j], ends))
    s_count = max(len(seg) for seg, _, _ in per_window)
    lengths = np.zeros((w_count, s_count))
    seg_tau = np.zeros((w_count, s_count, 2))
    ends = np.empty((w_count, k_count - 1), dtype=np.int64)
    for w, (seg, tau, end) in enumerate(per_window):
        lengths[w, :seg.size] = seg
        seg_tau[w, :seg.size] = tau
        ends[w] = end
    return Plan(times, lengths, seg_tau, ends)


def run(segments: Plan, p: np.ndarray, x0: np.ndarray, sim_dt: float = 1e-3, v_max: float = 1e3,
        parallel: bool = False, max_substeps: int = 1000) -> Simulation:
    """Integrate a :class:`Plan`'s windows with the models ``p`` (``(20,)`` or ``(W, 20)``) from
    ``x0`` ``(W, 4)``. A window whose model would need more than ``max_substeps`` RK4 substeps
    in one segment (friction so stiff, or a mass matrix so near singular, that the step shrinks
    without bound) is not integrated and counts as diverged."""
    lengths, ends = segments.lengths, segments.ends
    w_count, s_count = lengths.shape
    k_count = ends.shape[1] + 1
    x = _floats("x0", x0)
    if x.shape != (w_count, 4) or not np.all(np.isfinite(x)):
        raise ValueError(f"x0 must be ({w_count}, 4) finite, got shape {x.shape}")
    sim_dt = _real("sim_dt (s)", sim_dt)
    v_max = _real("v_max (rad/s)", v_max, allow_inf=True)
    if isinstance(max_substeps, (bool, np.bool_)) or not isinstance(max_substeps, numbers.Integral) or max_substeps < 1:
        raise ValueError(f"max_substeps must be an integer >= 1, got {max_substeps!r}")
    longest = float(lengths.max(initial=0.0))
    if longest / sim_dt > max_substeps:
        raise ValueError(f"sim_dt {sim_dt:g} s needs {longest / sim_dt:.3g} RK4 substeps for a segment of "
                         f"{longest:g} s, over max_substeps = {max_substeps}: use a larger sim_dt")
    p = _floats("p", p)
    if p.ndim == 1 and p.shape == (kernel.NP,):
        # a copy: a broadcast view is read-only, and numba compiles read-only arrays separately
        p = np.array(np.broadcast_to(p, (w_count, kernel.NP)), order="C")
    if p.shape != (w_count, kernel.NP) or not np.all(np.isfinite(p)):
        raise ValueError(f"p must be finite, ({kernel.NP},) or ({w_count}, {kernel.NP}), got {p.shape}")
    lam = np.array([kernel.stiffness_bound(row) for row in p])
    n_sub = np.maximum(np.ceil(lengths / sim_dt - 1e-9), np.ceil(lengths * lam[:, None] / _MAX_H_LAMBDA - 1e-9))
    too_stiff = ~(n_sub.max(axis=1) <= max_substeps)  # also NaN
    n_sub[too_stiff] = 0
    n_sub = np.where(lengths > 0, np.maximum(n_sub, 1), 0).astype(np.int64)
    n_sub[too_stiff] = 0
    h = np.where(n_sub > 0, lengths / np.maximum(n_sub, 1), 0.0)
    # (S, W) so that each call's per-row arrays are contiguous
    n_sub_c, h_c = np.ascontiguousarray(n_sub.T), np.ascontiguousarray(h.T)
    ua_c = np.ascontiguousarray(segments.torques[:, :, 0].T)
    uu_c = np.ascontiguousarray(segments.torques[:, :, 1].T)

    states = np.full((w_count, k_count, 4), np.nan)
    states[:, 0] = x
    status = np.empty(w_count, dtype=np.int64)
    # sample k >= 1 is taken after segment ends[w, k - 1]: group the (window, sample) pairs by segment
    flat = ends.ravel()
    order = np.argsort(flat, kind="stable")
    bounds = np.concatenate([[0], np.cumsum(np.bincount(flat, minlength=s_count))])
    w_of, k_of = order // (k_count - 1), order % (k_count - 1) + 1  # window, sample
    diverged_at = np.where(too_stiff, 0, s_count)  # the segment in which a window diverged
    step = kernel.integrate_batch_parallel if bool(parallel) else kernel.integrate_batch
    for s in range(s_count):
        step(x, ua_c[s], uu_c[s], p, h_c[s], n_sub_c[s], v_max, status)
        new = (status != kernel.STATUS_OK) & (diverged_at == s_count)
        if new.any():
            diverged_at[new] = s
            n_sub_c[s + 1:, new] = 0  # the kernel kept its last finite state: stop integrating it
        wi = w_of[bounds[s]:bounds[s + 1]]
        if wi.size:
            states[wi, k_of[bounds[s]:bounds[s + 1]]] = x[wi]
    diverged = diverged_at < s_count
    # from the first sample after a divergence on, a diverged window holds NaN
    states[:, 1:][ends >= diverged_at[:, None]] = np.nan
    return Simulation(states, diverged)


def simulate(
    p: np.ndarray,
    x0: np.ndarray,
    times: np.ndarray,
    torque_times: np.ndarray,
    torques: np.ndarray,
    delay: float = 0.0,
    sim_dt: float = 1e-3,
    v_max: float = 1e3,
    parallel: bool = False,
) -> Simulation:
    """Integrate ``W`` windows side by side.

    ``p``: kernel model vector ``(20,)`` (all windows) or ``(W, 20)``; ``x0`` ``(W, 4)``;
    ``times`` ``(W, K)`` strictly increasing sample times (s) at which the states are returned;
    ``torque_times`` ``(W, J)`` increasing times of the commands and ``torques`` ``(W, J, 2)``
    the commands (N m; column 1 the elbow, zero on a passive one); ``delay`` (s, ``>= 0``): the
    command of ``torque_times[w, j]`` acts from ``torque_times[w, j] + delay``, and some command
    must act at ``times[w, 0]``. ``sim_dt``: largest RK4 substep (s; at most 1,000 substeps a
    segment, else ``ValueError``). ``v_max`` (rad/s, ``> 0``; ``inf``: only non-finite states
    count): a window faster than this has diverged. ``parallel``: numba's threads (the same
    numbers). Numbers of any real type are taken (cast once here, so the kernel compiles once);
    NaN, a non-positive ``sim_dt`` / ``v_max``, complex or boolean arrays raise ``ValueError``
    naming the argument.
    """
    x0 = _floats("x0", x0)
    if x0.ndim != 2 or x0.shape[1] != 4 or np.shape(times)[:1] != x0.shape[:1]:
        raise ValueError(f"x0 must be (W, 4) with one row per window of times, got {x0.shape}")
    return run(plan(times, torque_times, torques, delay), p, x0, sim_dt, v_max, parallel)


@dataclass(frozen=True)
class Windows:
    """Windows of recordings: window ``w`` covers samples ``start[w] .. start[w] + length - 1``
    of recording ``rec[w]``."""

    rec: np.ndarray
    start: np.ndarray
    length: int

    def __len__(self) -> int:
        return int(self.rec.size)


def window_starts(recordings: Sequence[Recording], duration: float, stride: float | None = None,
                  margin: float = 0.0) -> Windows:
    """Windows of ``duration`` seconds (as a sample count at each recording's median period,
    the same for all) every ``stride`` seconds (default: ``duration``, no overlap), each starting
    at least ``margin`` seconds after its recording's start (room for an actuation delay's torque
    history and the filter's edge)."""
    duration = _real("window duration (s)", duration)
    stride = duration if stride is None else _real("window stride (s)", stride)
    margin = _real("window margin (s)", margin, inclusive=True)
    recordings = list(recordings)
    if not recordings or not all(isinstance(r, Recording) for r in recordings):
        raise ValueError("window_starts needs a non-empty sequence of Recording")
    dt = float(np.median(np.concatenate([np.diff(r.t) for r in recordings])))
    if duration < dt / 2:
        raise ValueError(f"window duration {duration:g} s is under half a sample period ({dt:g} s)")
    longest = max(r.duration for r in recordings)
    if duration > longest or margin > longest:
        raise ValueError(f"no window of {duration:g} s (margin {margin:g} s) fits into the recordings "
                         f"(the longest lasts {longest:g} s)")
    length = int(round(duration / dt)) + 1
    step = max(1, int(round(stride / dt)))
    first = int(np.ceil(margin / dt))
    rec, start = [], []
    for i, r in enumerate(recordings):
        s = np.arange(first, r.n - length - first + 1, step)
        rec.append(np.full(s.size, i))
        start.append(s)
    rec_a, start_a = np.concatenate(rec).astype(np.int64), np.concatenate(start).astype(np.int64)
    if rec_a.size == 0:
        raise ValueError(f"no window of {duration} s fits into the recordings")
    return Windows(rec_a, start_a, length)


def plan_windows(recordings: Sequence[Recording], windows: Windows, torque: str = "commanded",
                 delay: float = 0.0) -> Plan:
    """The :class:`Plan` of ``windows`` of ``recordings`` driven by their ``"commanded"`` or
    ``"measured"`` torques, the commands from as far back as the ``delay`` needs. A negative
    ``delay`` (a recorded torque that lags the one acting, e.g. a filtered measurement) takes the
    torques from as far ahead instead."""
    k = windows.length
    dt_min = min(float(np.min(np.diff(r.t))) for r in recordings)
    # commands from before the window start (after its end): enough samples at the shortest period
    back = int(np.ceil(delay / dt_min)) + 1 if delay > 0 else 0
    ahead = int(np.ceil(-delay / dt_min)) + 1 if delay < 0 else 0
    times = np.empty((len(windows), k))
    tt = np.empty((len(windows), k + back + ahead))
    tq = np.empty((len(windows), k + back + ahead, 2))
    for w, (r, s) in enumerate(zip(windows.rec, windows.start, strict=True)):
        rec = recordings[r]
        if s - back < 0 or s + k + ahead > rec.n:
            raise ValueError(f"window {w} (recording {rec.name}, samples {s}..{s + k - 1}) needs samples "
                             f"{s - back}..{s + k + ahead - 1}: keep windows further from the ends (margin)")
        times[w] = rec.t[s:s + k]
        tt[w] = rec.t[s - back:s + k + ahead]
        tq[w] = rec.torque(torque)[s - back:s + k + ahead]
    if delay < 0:  # a lead: the same as commands issued earlier
        return plan(times, tt + delay, tq, 0.0)
    return plan(times, tt, tq, delay)


def replay_windows(p: np.ndarray, recordings: Sequence[Recording], windows: Windows, x0: np.ndarray,
                   torque: str = "commanded", delay: float = 0.0, sim_dt: float = 1e-3,
                   parallel: bool = False) -> Simulation:
    """:func:`run` the :func:`plan_windows` of ``windows`` from start states ``x0`` ``(W, 4)``."""
    return run(plan_windows(recordings, windows, torque, delay), p, x0, sim_dt, parallel=parallel)
