"""Domain randomisation: ranges for friction and physical parameters, sampled once per episode.

A specification (the env's ``randomize`` argument) is a mapping::

    {
        "friction": {
            "actuated": (0.5, 2.0),                 # every coefficient scaled independently
            "unactuated": {"g6": (1e-5, 1e-3)},     # absolute range for g6, others nominal
        },
        "params": {"m2": (0.9, 1.1), "I1": (0.8, 1.2)},   # scale factors
        "distribution": "log-uniform",              # or "uniform"
    }

Per joint, a pair ``(lo, hi)`` scales each of ``g1..g6`` by its own factor drawn from
``[lo, hi]``; a mapping may hold ``"scale": (lo, hi)`` and absolute ranges ``"g1".."g6": (lo, hi)``
(an absolute range replaces the coefficient, so it can switch on friction a joint does not have).
``"params"`` scales physical parameters by factors from their ranges. Log-uniform sampling needs
``lo > 0``; a range with ``lo == 0`` is sampled uniformly. ``True`` means :data:`DEFAULT_RANDOMIZATION`.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pendubot_gym.dynamics import checks
from pendubot_gym.dynamics.friction import COEFFICIENT_NAMES, JOINTS, validate_coefficients
from pendubot_gym.dynamics.params import PendubotParams

__all__ = ["Randomization", "DEFAULT_RANDOMIZATION"]

#: The ``…Randomized`` ids: each actuated-joint coefficient scaled log-uniformly in [0.5, 2];
#: the unactuated joint stays frictionless, as in the paper's model.
DEFAULT_RANDOMIZATION: dict[str, Any] = {"friction": {"actuated": (0.5, 2.0)}, "distribution": "log-uniform"}

_PARAM_NAMES = ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g", "l2")


def _range(value: Any, name: str) -> tuple[float, float]:
    if not isinstance(value, (Sequence, np.ndarray)) or isinstance(value, (str, bytes)) or len(value) != 2:
        raise ValueError(f"randomize.{name} must be a pair (lo, hi), got {value!r}")
    lo, hi = (checks.real(f"randomize.{name}", v) for v in value)
    if lo < 0 or hi < lo:
        raise ValueError(f"randomize.{name} must satisfy 0 <= lo <= hi (finite), got {(lo, hi)}")
    return lo, hi


@dataclass(frozen=True)
class Randomization:
    """Parsed ranges. ``friction_scale[j]`` and ``friction_absolute[j]`` are ``(6, 2)`` arrays of
    ``(lo, hi)`` per coefficient of joint ``j`` (NaN rows: not randomised that way)."""

    friction_scale: np.ndarray = field(default_factory=lambda: np.full((2, 6, 2), np.nan))
    friction_absolute: np.ndarray = field(default_factory=lambda: np.full((2, 6, 2), np.nan))
    params: dict[str, tuple[float, float]] = field(default_factory=dict)
    log_uniform: bool = True

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any] | bool | None) -> Randomization | None:
        """Parse the env's ``randomize`` argument; ``None``/``False`` means no randomisation."""
        if isinstance(spec, (bool, np.bool_)):
            spec = DEFAULT_RANDOMIZATION if spec else None
        if spec is None:
            return None
        if not isinstance(spec, Mapping):
            raise ValueError(f"randomize must be a mapping, True or None, got {spec!r}")
        unknown = checks.unknown_keys(spec, ("friction", "params", "distribution"))
        if unknown:
            raise ValueError(f"unknown randomize key(s) {unknown}; known: ['distribution', 'friction', 'params']")
        distribution = spec.get("distribution", "log-uniform")
        if not isinstance(distribution, str) or distribution not in ("log-uniform", "uniform"):
            raise ValueError(f"randomize.distribution must be 'log-uniform' or 'uniform', got {distribution!r}")
        scale = np.full((2, 6, 2), np.nan)
        absolute = np.full((2, 6, 2), np.nan)
        friction = spec.get("friction")
        friction = {} if friction is None else friction
        if not isinstance(friction, Mapping):
            raise ValueError(f"randomize.friction must be a mapping of joints, got {friction!r}")
        unknown = checks.unknown_keys(friction, JOINTS)
        if unknown:
            raise ValueError(f"unknown randomize.friction key(s) {unknown}; known: {list(JOINTS)}")
        for j, joint in enumerate(JOINTS):
            joint_spec = friction.get(joint)
            if joint_spec is None:
                continue
            if not isinstance(joint_spec, Mapping):
                joint_spec = {"scale": joint_spec}
            unknown = checks.unknown_keys(joint_spec, ("scale", *COEFFICIENT_NAMES))
            if unknown:
                raise ValueError(f"unknown randomize.friction.{joint} key(s) {unknown}")
            if "scale" in joint_spec:
                scale[j, :] = _range(joint_spec["scale"], f"friction.{joint}.scale")
            for c, name in enumerate(COEFFICIENT_NAMES):
                if name in joint_spec:
                    absolute[j, c] = _range(joint_spec[name], f"friction.{joint}.{name}")
        params = {}
        param_spec = spec.get("params")
        param_spec = {} if param_spec is None else param_spec
        if not isinstance(param_spec, Mapping):
            raise ValueError(f"randomize.params must be a mapping of parameter names to (lo, hi), got {param_spec!r}")
        for name, value in param_spec.items():
            if not isinstance(name, str) or name not in _PARAM_NAMES:
                raise ValueError(f"unknown randomize.params key {name!r}; known: {list(_PARAM_NAMES)}")
            lo, hi = _range(value, f"params.{name}")
            if lo <= 0:
                raise ValueError(f"randomize.params.{name}: scale factors must be > 0, got {(lo, hi)}")
            params[name] = (lo, hi)
        return cls(scale, absolute, params, distribution == "log-uniform")

    def _plan(self) -> tuple[np.ndarray, ...]:
        """The draws of :meth:`sample` in their order: ``(kind, index, low, high, log, lo, hi)``
        arrays (kind 0: absolute friction, 1: friction scale, 2: parameter scale; ``index`` into
        the flattened ``(2, 6)`` friction or :data:`_PARAM_NAMES`), ``low, high`` already in log
        space where the draw is log-uniform (``np.log`` of each bound, then ``np.exp`` of each
        draw), ``lo, hi`` the ranges themselves."""
        cached = self.__dict__.get("_plan_cache")
        if cached is not None:
            return cached
        kind, index, low, high, log, lin_lo, lin_hi = [], [], [], [], [], [], []

        def add(k: int, i: int, lo: float, hi: float) -> None:
            is_log = self.log_uniform and lo > 0
            kind.append(k)
            index.append(i)
            low.append(float(np.log(lo)) if is_log else lo)
            high.append(float(np.log(hi)) if is_log else hi)
            log.append(is_log)
            lin_lo.append(lo)
            lin_hi.append(hi)

        for j in range(2):
            for c in range(6):
                lo, hi = self.friction_absolute[j, c]
                if not np.isnan(lo):
                    add(0, 6 * j + c, lo, hi)
                    continue
                lo, hi = self.friction_scale[j, c]
                if not np.isnan(lo):
                    add(1, 6 * j + c, lo, hi)
        for i, name in enumerate(_PARAM_NAMES):
            if name in self.params:
                add(2, i, *self.params[name])
        cached = tuple(np.array(a) for a in (kind, index, low, high, log, lin_lo, lin_hi))
        object.__setattr__(self, "_plan_cache", cached)  # frozen dataclass: a derived cache only
        return cached

    def check(self, params: PendubotParams, friction: np.ndarray) -> list[tuple[PendubotParams, np.ndarray]]:
        """Check that every draw around ``params`` and ``friction`` ``(2, 6)`` is a valid plant;
        return the plants at the ends of the ranges where the friction is stiffest.

        Raises ``ValueError`` naming the range when some draw would not be valid, so that a bad
        range fails at construction, never at a later reset. Every condition of a valid plant is
        monotone in each drawn factor (``0 <= lc1 <= l1``, ``g2 >= g3`` under a hump, finiteness),
        so it holds for every draw when it holds at every corner of the ranges (draws are clipped
        to them). The friction's stiffness bound grows with each coefficient, so the returned
        plants are the top friction with each corner of the parameter ranges (``2^k`` plants for
        ``k`` randomised parameters): the worst cases for :func:`pendubot_gym.dynamics.kernel.substeps_for`.
        """
        kind, index, _, _, _, lo, hi = self._plan()
        f_lo = np.array(friction, dtype=np.float64).reshape(12)
        f_hi = f_lo.copy()
        for k, i, a, b in zip(kind, index, lo, hi, strict=True):
            if k == 0:
                f_lo[i], f_hi[i] = a, b
            elif k == 1:
                f_lo[i], f_hi[i] = f_lo[i] * a, f_hi[i] * b
        f_lo, f_hi = f_lo.reshape(2, 6), f_hi.reshape(2, 6)
        for j, joint in enumerate(JOINTS):
            if not np.all(np.isfinite(f_hi[j])):
                raise ValueError(
                    f"randomize.friction.{joint}: the top of the ranges, {f_hi[j].tolist()}, is not finite")
            if f_hi[j, 0] > 0.0 and f_lo[j, 1] < f_hi[j, 2]:
                raise ValueError(
                    f"randomize.friction.{joint}: draws can give g2 < g3 with g1 > 0 (g2 from {f_lo[j, 1]!r}, "
                    f"g3 up to {f_hi[j, 2]!r}); the Stribeck hump needs g2 >= g3"
                )
        names = [n for n in _PARAM_NAMES if n in self.params]
        plants = []
        for corner in itertools.product(*(self.params[n] for n in names)):
            changes = {n: getattr(params, n) * f for n, f in zip(names, corner, strict=True)}
            try:
                plant = params.replace(**changes) if changes else params
            except ValueError as exc:
                raise ValueError(
                    f"randomize.params: at the corner {dict(zip(names, corner, strict=True))} of the ranges the "
                    f"plant is not valid: {exc}"
                ) from None
            plants.append((plant, f_hi))
        return plants

    def sample(
        self, rng: np.random.Generator, params: PendubotParams, friction: np.ndarray
    ) -> tuple[PendubotParams, np.ndarray]:
        """Draw one episode's parameters and friction ``(2, 6)`` around the nominal ones.

        The draws are made in a fixed order (joints, coefficients, then parameters in the order of
        ``PendubotParams``), so the same generator state gives the same episode. All of them come
        from one ``rng.uniform`` call over the ranges, which consumes the stream exactly as one
        call per draw would.
        """
        kind, index, low, high, log, lo, hi = self._plan()
        out = np.array(friction, dtype=np.float64, copy=True).reshape(12)
        if kind.size:
            u = rng.uniform(low, high)
            # exp element by element, as the one-draw-at-a-time form did; then within [lo, hi]
            # exactly (exp(log hi) or a rounded uniform can pass an end by an ulp), so that the
            # ends checked by `check` bound every draw
            v = np.array([float(np.exp(x)) if lg else float(x) for x, lg in zip(u, log, strict=True)])
            np.maximum(v, lo, out=v)  # (two ufuncs: a third of np.clip's overhead)
            np.minimum(v, hi, out=v)
            ab = kind == 0
            out[index[ab]] = v[ab]
            sc = kind == 1
            out[index[sc]] *= v[sc]
        out = out.reshape(2, 6)
        stribeck_ok = not ((out[:, 0] > 0) & (out[:, 1] < out[:, 2])).any()
        if not (np.isfinite(out).all() and (out >= 0.0).all() and stribeck_ok):
            for j, joint in enumerate(JOINTS):  # the checked path, for its message
                validate_coefficients(out[j], f"randomized friction.{joint}")
        if kind.size and (kind == 2).any():
            pk = kind == 2
            changes = {_PARAM_NAMES[i]: getattr(params, _PARAM_NAMES[i]) * f
                       for i, f in zip(index[pk], v[pk], strict=True)}
            params = params.replace(**changes)
        return params, out
