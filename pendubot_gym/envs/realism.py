"""Realism options: sensor noise, the paper's derivative filter, delay, torque effects and pulses.

Every function works on arrays with any leading batch shape, so the single env and a batched env
share them. Randomness always comes from a caller's ``numpy.random.Generator``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from pendubot_gym.dynamics import checks, kernel
from pendubot_gym.dynamics.friction import validate_coefficients

#: Bounds on the discretised derivative filter: every gain at most this (so no product with an
#: angle overflows) ...
_MAX_FILTER_GAIN = 1e50
#: ... ``I - Ad`` (its steady state) not this ill-conditioned, and on a ramp the output's steady
#: state within this relative error of the slope (DF'(0) = 1), which rounding breaks at extremes.
_MAX_FILTER_COND = 1e12
_MAX_RAMP_ERROR = 1e-6


def _ramp_slope(ad: np.ndarray, bd: np.ndarray, cd: np.ndarray, rest: np.ndarray, dt: float) -> float:
    """Steady-state output of the discrete filter on the ramp ``y_k = k dt`` (slope 1).

    With ``v_k = cd z_(k-1) + dd y_k`` and ``z_k = Ad z_(k-1) + Bd y_k``, the state settles on
    ``z_k = alpha k + beta`` with ``alpha = rest dt`` and ``(I - Ad) beta = -Ad alpha``, and the
    output on ``cd (beta - alpha)`` (the ``k`` terms cancel since the output at rest is 0).
    """
    alpha = rest * dt
    beta = np.linalg.solve(np.eye(2) - ad, -ad @ alpha)
    return float(cd @ (beta - alpha))

#: Longest measurement delay (control steps; 10 s at the default 10 ms): the delay line holds
#: ``delay + 1`` samples of every sub-env.
MAX_DELAY = 1000
#: Largest ``torque_limit`` and pulse torque (N m): with the torque response's overshoot (up to
#: three times the limit) and several pulses, every torque stays finite.
MAX_TORQUE = 1e300

__all__ = [
    "MAX_DELAY",
    "MAX_TORQUE",
    "DerivativeFilter",
    "DelayLine",
    "ActuationDelay",
    "respond",
    "noisy_torque",
    "Actuator",
    "validate_pulses",
    "pulse_torques",
    "DEFAULT_COMPENSATION_BOUND",
    "validate_compensation",
    "compensation_torque",
    "compensation_torques",
]


@dataclass(frozen=True)
class DerivativeFilter:
    """Velocity estimation from measured angles, eq. (50): ``DF(s) = wc^2 s / (s^2 + 2 zeta wc s + wc^2)``.

    Discretised at the control period ``dt`` (s) with a first-order hold, which is exact for
    angles that vary linearly between samples and adds no sample of delay. ``wc`` in rad/s.
    The filter state of one angle is a 2-vector; a state array has shape ``(..., n_angles, 2)``.
    """

    dt: float
    wc: float = 10.0
    zeta: float = 0.7

    def __post_init__(self) -> None:
        if not (np.isfinite(self.wc) and self.wc > 0):
            raise ValueError(f"velocity_filter.wc must be > 0 rad/s, got {self.wc!r}")
        if not (np.isfinite(self.zeta) and self.zeta > 0):
            raise ValueError(f"velocity_filter.zeta must be > 0, got {self.zeta!r}")
        # scipy.signal loads in about a second (scipy.stats with it): imported when a filter is
        # discretised, not with every env, so a command checks an env's arguments in well under 2 s
        from scipy import signal

        wc, zeta = self.wc, self.zeta
        problem = None
        with np.errstate(all="ignore"):
            try:
                a = np.array([[0.0, 1.0], [-(wc**2), -2.0 * zeta * wc]])
                b = np.array([[0.0], [wc**2]])
                c = np.array([[0.0, 1.0]])
                ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, np.zeros((1, 1))), self.dt, method="foh")
                # Steady state for a constant angle y: z* = (I - Ad)^-1 Bd y.
                rest = np.linalg.solve(np.eye(2) - ad, bd[:, 0])
            except (np.linalg.LinAlgError, ValueError, OverflowError):
                problem = "its discretisation is singular"
            else:
                gains = np.concatenate([ad.ravel(), bd.ravel(), cd.ravel(), dd.ravel(), rest])
                if not np.all(np.isfinite(gains)):
                    problem = "its discretisation is not finite"
                elif np.max(np.abs(gains)) > _MAX_FILTER_GAIN:
                    problem = f"its discrete gains exceed {_MAX_FILTER_GAIN:g}"
                elif np.max(np.abs(np.linalg.eigvals(ad))) >= 1.0 or np.linalg.cond(np.eye(2) - ad) > _MAX_FILTER_COND:
                    problem = "it has a pole at 1 after discretisation (wc * dt or wc / zeta too small)"
                elif abs(_ramp_slope(ad, bd[:, 0], cd[0], rest, self.dt) - 1.0) > _MAX_RAMP_ERROR:
                    problem = "its discretisation does not reproduce a ramp's slope (rounding)"
        if problem is not None:
            raise ValueError(
                f"velocity_filter.wc ({wc!r} rad/s) and velocity_filter.zeta ({zeta!r}) at dt = {self.dt!r} s: "
                f"{problem}; use wc * dt in about [1e-5, 1e3] and zeta in about [1e-4, 1e3]"
            )
        object.__setattr__(self, "_ad", ad)
        object.__setattr__(self, "_bd", bd[:, 0])
        object.__setattr__(self, "_cd", cd[0])
        object.__setattr__(self, "_dd", float(dd[0, 0]))
        object.__setattr__(self, "_rest", rest)

    @classmethod
    def from_spec(cls, spec: bool | Mapping[str, Any] | None, dt: float) -> DerivativeFilter | None:
        """``None``/``False``: off; ``True``: the paper's ``wc = 10, zeta = 0.7``; a mapping: those keys."""
        if spec is None or isinstance(spec, (bool, np.bool_)):
            return cls(dt=dt) if spec else None
        if isinstance(spec, Mapping):
            unknown = checks.unknown_keys(spec, ("wc", "zeta"))
            if unknown:
                raise ValueError(f"unknown velocity_filter key(s) {unknown}; known: ['wc', 'zeta']")
            return cls(dt=dt, **{k: checks.real(f"velocity_filter.{k}", v) for k, v in spec.items()})
        raise ValueError(f"velocity_filter must be None, a bool or a mapping {{wc, zeta}}, got {spec!r}")

    def rest_state(self, angles: np.ndarray) -> np.ndarray:
        """Filter state at rest on ``angles`` ``(..., n)`` -> ``(..., n, 2)`` (output 0)."""
        return np.asarray(angles, dtype=np.float64)[..., None] * self._rest

    def step(self, z: np.ndarray, angles: np.ndarray) -> np.ndarray:
        """Feed one sample of ``angles`` ``(..., n)``; update ``z`` in place; return velocities ``(..., n)``."""
        velocity = z @ self._cd + self._dd * angles
        z[...] = z @ self._ad.T + angles[..., None] * self._bd
        return velocity


class DelayLine:
    """A delay of ``delay`` samples over arrays of shape ``shape``: :meth:`push` stores the newest
    sample and returns the one ``delay`` pushes ago (the :meth:`fill` value until there is one).

    ``delay`` is one number of samples for the whole array, or one per row (an integer array
    over ``shape[0]``, e.g. one per sub-env or run; set again with :meth:`set_delay`). ``depth``
    (default ``max(delay) + 1``) is the number of samples kept: a row's delay may grow up to
    ``depth - 1``. Rows start afresh one at a time with :meth:`fill_rows`; all rows share one
    write position, so a row's delayed sample depends only on its own pushes since its fill.
    """

    def __init__(self, delay: int | np.ndarray, shape: tuple[int, ...], depth: int | None = None) -> None:
        per_row = isinstance(delay, np.ndarray)
        delays = np.asarray(delay)
        if per_row:
            if delays.dtype.kind not in "iu" or delays.shape != shape[:1] or (delays.size and (
                    delays.min() < 0 or delays.max() > MAX_DELAY)):
                raise ValueError(f"delay must be integers in [0, {MAX_DELAY}], one per row ({shape[:1]}), "
                                 f"got {delay!r}")
            self.delay = delays.astype(np.int64)
            top = int(self.delay.max()) if self.delay.size else 0
        else:
            if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or not 0 <= delay <= MAX_DELAY:
                raise ValueError(f"delay must be an integer number of control steps in [0, {MAX_DELAY}], got {delay!r}")
            self.delay = int(delay)
            top = self.delay
        self.depth = top + 1 if depth is None else int(depth)
        if self.depth < top + 1:
            raise ValueError(f"depth {self.depth} is too small for a delay of {top} samples")
        self._per_row = per_row
        self._buffer = np.zeros((self.depth, *shape))
        self._rows = np.arange(shape[0]) if per_row else None
        self._head = 0  # where the next sample goes

    def fill(self, value: np.ndarray) -> None:
        """Start afresh: every delayed sample equals ``value``."""
        self._buffer[...] = value
        self._head = 0

    def fill_rows(self, rows: np.ndarray, value: np.ndarray) -> None:
        """Rows ``rows`` start afresh: each of their delayed samples equals ``value`` (``(len(rows), ...)``)."""
        self._buffer[:, rows] = value

    def set_delay(self, rows: np.ndarray, delay: np.ndarray) -> None:
        """Per-row delays: rows ``rows`` get ``delay`` (each below :attr:`depth`)."""
        delay = np.asarray(delay, dtype=np.int64)
        if np.any(delay < 0) or np.any(delay >= self.depth):
            raise ValueError(f"delays must be in [0, {self.depth - 1}] samples, got {delay.tolist()}")
        self.delay[rows] = delay

    def write(self, value: np.ndarray) -> None:
        """Store the newest sample."""
        self._buffer[self._head] = value
        self._head = (self._head + 1) % self.depth

    def read(self) -> np.ndarray:
        """The sample ``delay`` writes ago of each row (a view with one delay, else a copy)."""
        if self._per_row:
            return self._buffer[(self._head - 1 - self.delay) % self.depth, self._rows]
        return self._buffer[(self._head - 1 - self.delay) % self.depth]

    def push(self, value: np.ndarray) -> np.ndarray:
        """:meth:`write` the newest sample and :meth:`read` the delayed one (a view, copy to keep)."""
        if not self._per_row and self.delay == 0:
            return value
        self.write(value)
        return self.read()


class ActuationDelay:
    """The torque reaches the joint ``delay`` seconds after the step that computed it (distinct
    from the measurement ``delay``): with ``delay = m dt + r`` (``0 <= r < dt``), each control step
    of ``dt`` acts first for ``r`` s with the torque of ``m + 1`` steps back, then for ``dt - r``
    with the one of ``m`` steps back; before the episode's first command, zero. Over arrays of
    ``shape`` (one value per sub-env)."""

    def __init__(self, delay: float, dt: float, shape: tuple[int, ...]) -> None:
        m = int(np.floor(delay / dt + 1e-9))
        self.steps = m
        self.split = max(delay - m * dt, 0.0) if delay - m * dt > 1e-12 * dt else 0.0  # r (s)
        self.dt = dt
        self._buffer = np.zeros((m + 2, *shape))
        self._head = 0  # where the next torque goes

    def fill(self, rows: Any = None) -> None:
        """Start episodes (``rows`` of the sub-env axis, default all): no torque sent before."""
        if rows is None:
            self._buffer[...] = 0.0
        else:
            self._buffer[:, rows] = 0.0

    def push(self, tau: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Store this step's torque; return ``(early, late)``: the torques acting over the step's
        first ``split`` s and over the rest (copies)."""
        n = self._buffer.shape[0]
        self._buffer[self._head] = tau
        late = self._buffer[(self._head - self.steps) % n].copy()
        early = self._buffer[(self._head - self.steps - 1) % n].copy()
        self._head = (self._head + 1) % n
        return early, late

    def substeps(self, n_substeps: np.ndarray | int) -> tuple[Any, Any, Any, Any]:
        """RK4 substeps and their lengths for the two parts of a step whose plain integration takes
        ``n_substeps`` of ``dt / n_substeps``: ``(n1, h1, n2, h2)``, no longer substeps than that
        (``n1 = 0`` without a split)."""
        n = np.asarray(n_substeps)
        if self.split == 0.0:
            return np.zeros_like(n), np.zeros(n.shape), n, self.dt / n
        n1 = np.maximum(np.ceil(n * self.split / self.dt - 1e-9), 1).astype(np.int64)
        n2 = np.maximum(np.ceil(n * (self.dt - self.split) / self.dt - 1e-9), 1).astype(np.int64)
        return n1, self.split / n1, n2, (self.dt - self.split) / n2


def respond(tau: np.ndarray, command: np.ndarray, k: float | np.ndarray) -> np.ndarray:
    """The motor's first-order torque response over one control step: ``tau + k (command - tau)``
    (N m; ``k`` dimensionless, 1 = the command at once up to rounding)."""
    return tau + k * (command - tau)


def noisy_torque(tau: np.ndarray, noise: np.ndarray | float | None, limit: float | np.ndarray) -> np.ndarray:
    """The applied torque with additive ``noise`` (N m, already scaled by its sigma; ``None``:
    none), clipped to ``+-limit`` (N m): ``clip(tau + noise, -limit, limit)``. Python floats in,
    a float out (the single env's step, where a numpy call would cost more than the formula)."""
    if noise is not None:
        tau = tau + noise
    if isinstance(tau, float):
        return min(max(tau, -limit), limit)
    return np.clip(tau, -limit, limit)


class Actuator:
    """A motor between a command and its joint, per row: the first-order response, additive
    noise and the torque limit, in the order the env applies them (torques in N m).

    * ``k``: the response gain, ``tau <- tau + k (command - tau)`` per control step
      (:func:`respond`), one value or one per row; ``None``: no response, the command itself.
    * ``memory``: what the response starts from, ``"command"`` (the response's own output: noise
      is added after it and forgotten; the env, the comparison) or ``"applied"`` (the torque
      applied last, noise included and whatever the caller adds after :meth:`step` and stores
      with :meth:`applied`: RealAIGym's simulator).
    * ``exact_at_one``: rows with ``k == 1`` get the command exactly (``tau + 1 (command - tau)``
      can be off by one rounding), as with ``k = None``.
    * ``clip``: ``"noise"``: the limit bounds noisy torques only, a response's overshoot passes
      (the env); ``"always"``: every torque is clipped (RealAIGym).

    ``limit`` is one value or one per row; :meth:`reset` starts rows at zero torque.
    """

    def __init__(self, shape: tuple[int, ...], limit: float | np.ndarray, k: float | np.ndarray | None = None,
                 memory: str = "command", exact_at_one: bool = False, clip: str = "noise") -> None:
        if memory not in ("command", "applied"):
            raise ValueError(f"memory must be 'command' or 'applied', got {memory!r}")
        if clip not in ("noise", "always"):
            raise ValueError(f"clip must be 'noise' or 'always', got {clip!r}")
        self.k = k
        self.limit = limit
        self.memory = memory
        self.clip_always = clip == "always"
        self._scalar_limit = np.ndim(limit) == 0
        self._one = None if k is None or not exact_at_one else np.asarray(k) == 1.0
        self.tau = np.zeros(shape)  # the response's state (memory "command") or the last applied torque

    def reset(self, rows: Any = None) -> None:
        """Rows ``rows`` (default all) start at zero torque."""
        if rows is None:
            self.tau[...] = 0.0
        else:
            self.tau[rows] = 0.0

    def step(self, command: np.ndarray, noise: np.ndarray | None = None, rows: Any = None,
             out: np.ndarray | None = None) -> np.ndarray:
        """The torque applied this step for ``command``: response, then ``noise`` (scaled, N m;
        ``None``: none), then the limit; written to ``out`` when given (the batched env's buffer:
        no array beyond the formulas'), else a new array. ``rows`` (``memory="command"`` only):
        the rows that draw noise (default all)."""
        if self.k is None:
            tau = command
        else:
            tau = respond(self.tau, command, self.k)
            if self._one is not None:
                tau = np.where(self._one, command, tau)
        if self.memory == "applied":
            if noise is not None or self.clip_always:
                tau = noisy_torque(tau, noise, self.limit)
            self.tau[...] = tau
            if out is None:
                return np.array(tau, dtype=np.float64) if tau is command else tau
            out[...] = tau
            return out
        self.tau[...] = tau
        if out is None:
            out = self.tau.copy()
        else:
            out[...] = self.tau
        if noise is not None:
            sel = slice(None) if rows is None else rows
            out[sel] = noisy_torque(out[sel], noise, self.limit if self._scalar_limit else self.limit[sel])
        if self.clip_always:
            out[...] = noisy_torque(out, None, self.limit)
        return out

    def applied(self, tau: np.ndarray) -> None:
        """With ``memory="applied"``: the torque that was finally applied (e.g. with a
        perturbation added after :meth:`step`), the next response's start."""
        self.tau[...] = tau


def validate_pulses(pulses: Sequence[Any] | np.ndarray | None) -> np.ndarray:
    """External torque pulses as a ``(K, 4)`` float64 array: ``t_start`` (s), ``duration`` (s),
    ``tau_a`` (N m, on the actuated joint), ``tau_u`` (N m, on the unactuated joint).

    Accepts ``None``, a sequence of 4-sequences, or of mappings with those keys.
    """
    if pulses is None:
        return np.zeros((0, 4))
    if isinstance(pulses, np.ndarray) and pulses.ndim == 2:
        pulses = list(pulses)
    if isinstance(pulses, (str, bytes, Mapping, np.ndarray)) or not isinstance(pulses, Iterable):
        raise ValueError(f"torque_pulses must be a sequence of (t_start, duration, tau_a, tau_u), got {pulses!r}")
    rows = []
    for i, pulse in enumerate(pulses):
        if isinstance(pulse, Mapping):
            unknown = checks.unknown_keys(pulse, ("t_start", "duration", "tau_a", "tau_u"))
            if unknown:
                raise ValueError(f"torque_pulses[{i}]: unknown key(s) {unknown}")
            pulse = (pulse.get("t_start"), pulse.get("duration"), pulse.get("tau_a", 0.0), pulse.get("tau_u", 0.0))
        row = checks.real_array(f"torque_pulses[{i}]", pulse, (4,), "(t_start, duration, tau_a, tau_u)")
        if np.any(np.abs(row[2:]) > MAX_TORQUE):
            raise ValueError(f"torque_pulses[{i}]: torques must be at most {MAX_TORQUE:g} N m, got {row[2:]}")
        if row[0] < 0 or row[1] <= 0:
            raise ValueError(f"torque_pulses[{i}]: t_start must be >= 0 and duration > 0 s, got {row[:2]}")
        rows.append(row)
    return np.array(rows).reshape(-1, 4)


@nb.njit(cache=True, nogil=True)
def _pulse_sums(pulses: np.ndarray, t: np.ndarray, out: np.ndarray) -> None:
    for i in range(t.size):
        ta = 0.0
        tu = 0.0
        ti = t[i] + 1e-9
        for k in range(pulses.shape[1]):
            if pulses[i, k, 0] <= ti < pulses[i, k, 0] + pulses[i, k, 1]:
                ta += pulses[i, k, 2]
                tu += pulses[i, k, 3]
        out[0, i] = ta
        out[1, i] = tu


def pulse_torques(pulses: np.ndarray, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sum of the pulses active at time ``t`` (s): ``pulses`` ``(..., K, 4)``, ``t`` broadcast to
    ``(...)``. A pulse is active for ``t_start <= t < t_start + duration``. Returns ``(tau_a, tau_u)``.
    """
    pulses = np.asarray(pulses, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    lead = np.broadcast_shapes(pulses.shape[:-2], t.shape)
    t = np.broadcast_to(t, lead)
    flat = np.ascontiguousarray(np.broadcast_to(pulses, lead + pulses.shape[-2:]).reshape((-1,) + pulses.shape[-2:]))
    out = np.empty((2, flat.shape[0]))
    _pulse_sums(flat, np.ascontiguousarray(t.reshape(-1)), out)
    return out[0].reshape(lead), out[1].reshape(lead)


# -- the passive joint's motor cancelling its own friction ----------------------------------------------

#: RealAIGym's allowance for the passive motor's friction cancellation on hardware (N m).
DEFAULT_COMPENSATION_BOUND = 0.5


def validate_compensation(spec: Any, elbow_friction: np.ndarray) -> tuple[np.ndarray, bool] | None:
    """The env's ``elbow_compensation`` argument as ``(model_and_bound (7,), per_episode)``:
    the compensator's friction model ``g1..g6`` of the elbow and the bound (N m), and whether the
    model is each episode's own elbow friction instead; ``None`` when off.

    ``None`` or ``False``: off. ``True``: the model is the env's configured elbow friction
    (``elbow_friction``, the identified law, not an episode's draw), bound
    :data:`DEFAULT_COMPENSATION_BOUND`. A mapping may give ``"friction"`` (six eq. (7)
    coefficients, or ``"episode"``: the episode's true elbow friction, a perfectly identified
    motor) and ``"bound"`` (N m, > 0); missing keys take those defaults.
    """

    if spec is None or spec is False or (isinstance(spec, np.bool_) and not spec):
        return None
    model = np.asarray(elbow_friction, dtype=np.float64)
    bound = DEFAULT_COMPENSATION_BOUND
    per_episode = False
    if spec is True or isinstance(spec, np.bool_):
        pass
    elif isinstance(spec, Mapping):
        unknown = checks.unknown_keys(spec, ("friction", "bound"))
        if unknown:
            raise ValueError(f"unknown elbow_compensation key(s) {unknown}; known: ['bound', 'friction']")
        if isinstance(spec.get("friction"), str):
            if spec["friction"] != "episode":
                raise ValueError("elbow_compensation.friction must be six coefficients g1..g6 or 'episode', "
                                 f"got {spec['friction']!r}")
            per_episode = True
        elif "friction" in spec:
            model = validate_coefficients(spec["friction"], "elbow_compensation.friction")
        if "bound" in spec:
            bound = checks.real("elbow_compensation.bound", spec["bound"])
            if not (math.isfinite(bound) and 0.0 < bound <= MAX_TORQUE):
                raise ValueError(f"elbow_compensation.bound must be > 0 N m (finite), got {spec['bound']!r}")
    else:
        raise ValueError("elbow_compensation must be None, a boolean or a mapping {'friction': g1..g6 or 'episode', "
                         f"'bound': N m}}, got {spec!r}")
    out = np.empty(7)
    out[:6] = model
    out[6] = bound
    out.flags.writeable = False
    return out, per_episode


@nb.njit(cache=True, nogil=True)
def compensation_torque(v: float, spec: np.ndarray) -> float:
    """The elbow motor's torque (N m) for a measured elbow speed ``v`` (rad/s): its friction model
    eq. (7) at ``v`` (``spec[:6]``, evaluated by the kernel), clipped at ``+-spec[6]``."""
    f = kernel.friction_torque(v, spec, 0)
    return min(max(f, -spec[6]), spec[6])


@nb.njit(cache=True, nogil=True)
def compensation_torques(v: np.ndarray, spec: np.ndarray, out: np.ndarray) -> None:
    """:func:`compensation_torque` of each entry of ``v`` ``(N,)`` with its row of ``spec``
    ``(N, 7)`` into ``out`` ``(N,)``."""
    for i in range(v.shape[0]):
        out[i] = compensation_torque(v[i], spec[i])
