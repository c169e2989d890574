"""The real-time control loop: read both joints, run a policy, send the torques, at a fixed rate,
with the safety of :mod:`pendubot_gym.hardware.safety`.

Each iteration ``k`` is due at ``k dt`` on the clock: it sends the command computed in the
iteration before to both motors (the shoulder's torque; the elbow's friction compensation, the
env's ``elbow_compensation``, or zero), takes their replies (the state at ``k dt``, up to the bus
latency; with a reply missing, the last state serves until the watchdog stops the run), checks
them, records the row (the state sampled at ``t[k]`` and the torque commanded
from ``t[k]`` on: the layout :mod:`pendubot_gym.sysid.recordings` reads), and computes the next
command from that state. Its latency is the time from its due time to the next command's being
ready; it misses its deadline when that is past ``dt``, and then the deadlines it overran are
skipped (the schedule is kept: a run lasts ``duration`` however late its iterations, with fewer
rows). The policy sees the env's observation of
the measured state (``pendubot_gym.envs.env.observe``), its action times ``torque_limit`` (N m)
is the shoulder torque before the limits.

Before: the motors zeroed (``zero``: the pendubot must hang at rest), the state read with the
motors disabled and refused unless near hanging and at rest (``force`` skips this), the motors
enabled. A stop (the run's end, a limit, the watchdog, the policy raising, SIGINT or SIGTERM)
damps both motors for ``damp_time`` s, then disables them; the recording of the control is kept
either way (:attr:`RunResult.recording`), that of the damping apart
(:attr:`RunResult.stop_recording`). ``dry_run``: the motors stay disabled (their disable frame reads
them) and the commands are computed and recorded but never sent.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pendubot_gym.envs.env import observe
from pendubot_gym.envs.realism import compensation_torque
from pendubot_gym.hardware import codec
from pendubot_gym.hardware.exchange import MotorPair
from pendubot_gym.hardware.joints import Joints
from pendubot_gym.hardware.safety import Limits, Watchdog, limit_torque, start_violation, state_violation
from pendubot_gym.hardware.transport import MotorBus
from pendubot_gym.sysid.recordings import Recording

__all__ = ["LoopSettings", "RunResult", "NotReadyError", "run_loop", "timing_stats"]


class NotReadyError(RuntimeError):
    """The rig is not in a state to start from (not hanging at rest, a motor not answering)."""


@dataclass(frozen=True)
class LoopSettings:
    """``dt`` (s), ``duration`` (s of control), the policy's ``torque_limit`` (N m per unit of
    action), ``max_velocity`` (rad/s: the observation's clip, the env's), ``limits``, the elbow's
    ``compensation`` (``pendubot_gym.envs.realism.validate_compensation``'s ``(7,)`` model and
    bound, or ``None``), ``dry_run``, ``force``, ``zero`` (see the module docstring)."""

    dt: float = 0.002
    duration: float = 10.0
    torque_limit: float = 6.0
    max_velocity: float = 50.0
    limits: Limits = field(default_factory=Limits)
    compensation: np.ndarray | None = None
    dry_run: bool = False
    force: bool = False
    zero: bool = False

    def __post_init__(self) -> None:
        for name in ("dt", "duration", "torque_limit", "max_velocity"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


@dataclass
class RunResult:
    """A run: why it stopped (``reason``; ``"completed"`` at its end), when (s from the start of
    control) the stop began and the motors were disabled, the :class:`Recording` of its control
    and that of its stop (the damping; ``None`` with fewer than two rows), the iterations'
    latency and jitter (s), its deadline misses, its events ``(clock s, what)`` and the process's
    CPU time per iteration (s; with a software rig in the process, the rig's included)."""

    reason: str
    stop_time: float
    disable_time: float | None
    recording: Recording | None
    stop_recording: Recording | None
    latency: np.ndarray
    jitter: np.ndarray
    missed_deadlines: int
    events: list[tuple[float, str]]
    cpu_per_iteration: float = 0.0

    @property
    def completed(self) -> bool:
        return self.reason == "completed"


def timing_stats(result: RunResult, dt: float) -> dict[str, float]:
    """Median, 99th and 99.9th percentile and largest latency and jitter (ms), deadline misses
    (an iteration that ends past its deadline; the deadlines it overran are skipped, not run
    late), CPU time per iteration (ms)."""
    out: dict[str, float] = {"iterations": int(result.latency.size), "missed_deadlines": int(result.missed_deadlines),
                             "period_ms": dt * 1e3, "cpu_ms_per_iteration": result.cpu_per_iteration * 1e3}
    for name, values in (("latency", result.latency), ("jitter", result.jitter)):
        if values.size:
            q = np.percentile(values, [50, 99, 99.9]) * 1e3
            out.update({f"{name}_median_ms": float(q[0]), f"{name}_p99_ms": float(q[1]),
                        f"{name}_p999_ms": float(q[2]), f"{name}_max_ms": float(values.max() * 1e3)})
    return out


class _Signals:
    """SIGINT and SIGTERM noted instead of raised while the loop runs (main thread only)."""

    def __init__(self) -> None:
        self.caught: str | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _Signals:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._note)
        return self

    def _note(self, signum: int, frame: Any) -> None:
        self.caught = signal.Signals(signum).name

    def __exit__(self, *exc: Any) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


class _Rows:
    """The recording's rows as they come."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.x: list[tuple[float, ...]] = []
        self.cmd: list[tuple[float, float]] = []
        self.meas: list[tuple[float, float]] = []

    def add(self, t: float, x: tuple[float, ...], cmd: tuple[float, float], meas: tuple[float, float]) -> None:
        if self.t and t <= self.t[-1]:
            return  # two reads in one clock tick (a stop right after a row): the first kept
        self.t.append(t)
        self.x.append(x)
        self.cmd.append(cmd)
        self.meas.append(meas)

    def recording(self, name: str, meta: dict[str, Any]) -> Recording | None:
        if len(self.t) < 2:
            return None
        x = np.array(self.x)
        return Recording(np.array(self.t), x[:, :2], np.array(self.cmd), np.array(self.meas), x[:, 2:], name=name,
                         meta=meta)


def _observation(x: tuple[float, ...], max_velocity: float, out: np.ndarray) -> np.ndarray:
    observe(np.asarray(x, dtype=np.float64), max_velocity, out)
    return out


def run_loop(bus: MotorBus, clock: Any, policy: Any, settings: LoopSettings, joints: Joints | None = None,
             name: str = "run") -> RunResult:
    """Run ``policy`` on the rig behind ``bus`` in ``clock``'s time (see the module docstring).
    Raises :class:`NotReadyError` before enabling anything when the rig cannot start."""
    joints = joints or Joints()
    lim, dt = settings.limits, settings.dt
    # the compiled helpers compiled (or loaded) before the first deadline
    _observation((0.0, 0.0, 0.0, 0.0), settings.max_velocity, np.zeros(6, dtype=np.float32))
    if settings.compensation is not None:
        compensation_torque(0.0, settings.compensation)
    rig = MotorPair(bus, joints, lim.reply_timeout)
    events: list[tuple[float, str]] = []
    if settings.zero:
        rig.exchange(rig.same(codec.ZERO))
        events.append((clock.now(), "zeroed"))
    raw, x, tau_meas = rig.exchange(rig.same(codec.DISABLE))
    if x is None:
        raise NotReadyError("a motor does not answer (no reply within "
                           f"{lim.reply_timeout:g} s to the disable frame): check the ids and the bus")
    why = start_violation(x, lim)
    if why and not settings.force:
        raise NotReadyError(f"{why}; hang the pendubot at rest, or force the start")
    if not settings.dry_run:
        raw, x, tau_meas = rig.exchange(rig.same(codec.ENABLE))
        events.append((clock.now(), "enabled"))
        if x is None:
            rig.exchange(rig.same(codec.DISABLE))
            raise NotReadyError("a motor did not answer the enable frame; disabled again")
    obs = np.zeros(6, dtype=np.float32)
    # a first prediction outside the deadlines: a policy may compile or allocate on its first call
    policy.predict(_observation(x, settings.max_velocity, obs), deterministic=True)
    policy.reset()
    rows, watchdog = _Rows(), Watchdog(lim)
    latency: list[float] = []
    jitter: list[float] = []
    missed = 0
    n_steps = int(round(settings.duration / dt))
    reason = "completed"
    tau_a = tau_u = 0.0
    last_x = x
    t0 = clock.now()
    cpu0 = time.process_time()
    k = 0
    with _Signals() as signals:
        try:
            while k < n_steps:
                due = t0 + k * dt
                clock.wait_until(due)
                start = clock.now()
                frames = rig.same(codec.DISABLE) if settings.dry_run else rig.commands(tau_a, tau_u)
                raw, x, tau_meas = rig.exchange(frames)
                why = watchdog.replies(raw, 0.0 if settings.dry_run else tau_a)  # dry: nothing pushes
                if x is not None:
                    last_x = x
                    rows.add(start - t0, x, (tau_a, tau_u), tau_meas)
                    why = why or state_violation(x, lim)
                why = why or signals.caught
                if why:
                    reason = why
                    break
                a, _ = policy.predict(_observation(last_x, settings.max_velocity, obs), deterministic=True)
                tau_a = limit_torque(float(np.asarray(a, dtype=np.float64).reshape(-1)[0]) * settings.torque_limit,
                                     tau_a, lim, dt)
                if settings.compensation is not None:
                    tau_u = compensation_torque(float(last_x[3]), settings.compensation)
                done = clock.now()
                latency.append(done - due)
                jitter.append(start - due)
                over = done > due + dt
                missed += over
                why = watchdog.deadline(over)
                if why:
                    reason = why
                    break
                # past the next deadline: the deadlines passed are skipped (the schedule is kept)
                k = max(k + 1, int((clock.now() - t0) / dt) + 1) if over else k + 1
        except Exception as exc:  # the policy or a limit raised: stop safely, report it
            reason = f"{type(exc).__name__}: {exc}"
        cpu = time.process_time() - cpu0
        stop_time = clock.now()
        events.append((stop_time, f"stop: {reason}"))
        stop_rows = _Rows()
        disable_time = _damp_and_disable(rig, clock, stop_rows, t0, lim, dt, settings.dry_run, events)
    meta = {"stop_reason": reason}
    return RunResult(reason, stop_time - t0, None if disable_time is None else disable_time - t0,
                     rows.recording(name, meta), stop_rows.recording(f"{name}_stop", meta), np.array(latency),
                     np.array(jitter), missed, events, cpu / max(len(latency), 1))


def _damp_and_disable(rig: MotorPair, clock: Any, rows: _Rows, t0: float, lim: Limits, dt: float, dry_run: bool,
                      events: list[tuple[float, str]]) -> float | None:
    """Damp for ``lim.damp_time`` s at the loop's rate (each reply waited for at most ``dt / 2``),
    recording (the damping torque each motor applies, ``-kd v``, as the command), then disable; the
    clock time of the disable, ``None`` in a dry run (nothing was enabled)."""
    if dry_run:
        return None
    events.append((clock.now(), "damping"))
    start = clock.now()
    n = max(int(math.ceil(lim.damp_time / dt)), 1 if lim.damp_time > 0 else 0)
    for i in range(n):
        clock.wait_until(start + i * dt)
        now = clock.now()
        # a silent motor does not slow the damping of the other: at most half a period per reply
        _, x, tau_meas = rig.exchange(rig.damping(lim.damping), min(lim.reply_timeout, dt / 2))
        if x is not None:
            rows.add(now - t0, x, (-lim.damping * x[2], -lim.damping * x[3]), tau_meas)
    # twice: a late damping reply may pass for the first disable's
    for _ in range(2):
        rig.exchange(rig.same(codec.DISABLE))
    disabled = clock.now()
    events.append((disabled, "disabled"))
    return disabled
