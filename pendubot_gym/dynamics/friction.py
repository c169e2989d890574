"""Joint friction, eq. (7) of Eom & Chwa (2015).

``f(v) = g1 (tanh(g2 v) - tanh(g3 v)) + g4 tanh(g5 v) + g6 v``  (N m, ``v`` in rad/s)

``g1`` is the height of the Stribeck hump (N m), ``g2 > g3`` its shape (s/rad), ``g4`` the smooth
Coulomb level (N m), ``g5`` its sharpness (s/rad) and ``g6`` the viscous coefficient (N m s/rad).
A coefficient of zero switches its term off. With ``g2 >= g3`` the law is odd, C1 and
dissipative (``v f(v) >= 0``).

The compiled kernel evaluates the same formula (:func:`pendubot_gym.dynamics.kernel.friction_torque`);
this module validates coefficients and evaluates them with numpy for tests and plots.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from pendubot_gym.dynamics.checks import has_bool

__all__ = [
    "COEFFICIENT_NAMES",
    "PAPER_LIKE",
    "JOINTS",
    "validate_coefficients",
    "resolve_friction",
    "friction_torque",
    "friction_slope_at_zero",
    "atan_law_torque",
    "atan_law_coefficients",
    "signed_atan_law_coefficients",
]

COEFFICIENT_NAMES: tuple[str, ...] = ("g1", "g2", "g3", "g4", "g5", "g6")
JOINTS: tuple[str, ...] = ("actuated", "unactuated")

#: Coefficients that reproduce the paper's qualitative result on the actuated joint (Table I is
#: missing from the extracted text): the LQR alone limit-cycles at the top, the observer removes it.
PAPER_LIKE: tuple[float, ...] = (0.02, 200.0, 20.0, 0.05, 200.0, 0.005)


def validate_coefficients(coefficients: Sequence[float] | np.ndarray, name: str = "friction") -> np.ndarray:
    """Check one joint's six coefficients; return them as float64 ``(6,)``.

    Raises ``ValueError`` naming ``name`` and the coefficient when a value is not finite, is
    negative, or when a Stribeck hump (``g1 > 0``) has ``g2 < g3`` (which would make the law
    non-dissipative at low speed).
    """
    if has_bool(coefficients):  # numpy would read [True, 0, ...] as 1.0, 0.0, ...
        raise ValueError(f"{name} must be numbers g1..g6, not booleans: {coefficients!r}")
    try:
        raw = np.asarray(coefficients)
    except (TypeError, ValueError):  # ragged
        raise ValueError(f"{name} must be a sequence of 6 numbers g1..g6, got {coefficients!r}") from None
    if raw.dtype.kind == "b" or any(isinstance(c, (bool, np.bool_)) for c in np.ravel(raw.astype(object))):
        raise ValueError(f"{name} must be numbers g1..g6, not booleans: {coefficients!r}")
    if isinstance(coefficients, (str, bytes)) or raw.dtype.kind not in "iufO" or (
            raw.dtype.kind == "O" and not all(isinstance(c, (int, float, np.integer, np.floating))
                                              for c in np.ravel(raw))):
        raise ValueError(f"{name} must be a sequence of 6 numbers g1..g6, got {coefficients!r}")
    try:
        arr = raw.astype(np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a sequence of 6 finite numbers g1..g6, got {coefficients!r}") from None
    if arr.shape != (6,):
        raise ValueError(f"{name} must have 6 coefficients g1..g6, got shape {arr.shape}")
    for i, value in enumerate(arr):
        if not np.isfinite(value):
            raise ValueError(f"{name}.{COEFFICIENT_NAMES[i]} must be finite, got {value!r}")
        if value < 0.0:
            raise ValueError(f"{name}.{COEFFICIENT_NAMES[i]} must be >= 0, got {value!r}")
    if arr[0] > 0.0 and arr[1] < arr[2]:
        raise ValueError(
            f"{name}: the Stribeck hump needs g2 >= g3 (got g2={arr[1]}, g3={arr[2]}); "
            "otherwise friction pushes the joint at low speed"
        )
    return arr


def resolve_friction(friction: Mapping[str, Any] | None | str) -> np.ndarray:
    """Turn the env's ``friction`` argument into a ``(2, 6)`` float64 array (rows: joints).

    ``friction`` is a mapping with keys ``"actuated"`` and/or ``"unactuated"``, each a 6-sequence
    ``g1..g6`` or ``None`` (frictionless joint). A missing key means the default for that joint:
    :data:`PAPER_LIKE` on the actuated joint, none on the unactuated one. ``None`` or
    ``"default"`` gives the default for both; ``"none"`` makes both joints frictionless.
    """
    out = np.zeros((2, 6), dtype=np.float64)
    out[0] = PAPER_LIKE
    if friction is None or (isinstance(friction, str) and friction == "default"):
        return out
    if isinstance(friction, str) and friction == "none":
        return np.zeros((2, 6), dtype=np.float64)
    if not isinstance(friction, Mapping):
        raise ValueError(
            "friction must be a mapping {'actuated': g1..g6 or None, 'unactuated': g1..g6 or None}, "
            f"got {friction!r}"
        )
    unknown = sorted((k for k in friction if not (isinstance(k, str) and k in JOINTS)), key=repr)
    if unknown:
        raise ValueError(f"unknown friction key(s) {unknown}; known: {list(JOINTS)}")
    for row, joint in enumerate(JOINTS):
        if joint in friction:
            value = friction[joint]
            out[row] = 0.0 if value is None else validate_coefficients(value, f"friction.{joint}")
    return out


def friction_torque(v: np.ndarray | float, coefficients: Sequence[float] | np.ndarray) -> np.ndarray:
    """Eq. (7) evaluated with numpy; ``v`` in rad/s of any shape, result in N m."""
    g1, g2, g3, g4, g5, g6 = np.asarray(coefficients, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    return g1 * (np.tanh(g2 * v) - np.tanh(g3 * v)) + g4 * np.tanh(g5 * v) + g6 * v


def friction_slope_at_zero(coefficients: Sequence[float] | np.ndarray) -> float:
    """``f'(0) = g1 (g2 - g3) + g4 g5 + g6`` (N m s/rad): the stiffness the integrator must resolve."""
    g1, g2, g3, g4, g5, g6 = np.asarray(coefficients, dtype=np.float64)
    return float(g1 * (g2 - g3) + g4 * g5 + g6)


# -- RealAIGym's friction law in eq. (7)'s terms ----------------------------------------------------


def atan_law_torque(v: np.ndarray | float, b: float, cf: float, k: float = 100.0) -> np.ndarray:
    """RealAIGym's (DFKI ``double_pendulum``) joint friction ``b v + cf atan(k v)`` (N m, ``v`` in rad/s)."""
    v = np.asarray(v, dtype=np.float64)
    return b * v + cf * np.arctan(k * v)


@functools.lru_cache(maxsize=16)
def _atan_shape(u_max: float) -> tuple[float, float, float, float, float, float]:
    """Eq. (7)'s non-negative terms fitted to ``atan(u)`` over ``0 <= u <= u_max``:
    ``(g1, g2, g3, g4, g5, max error)`` for ``cf = k = 1`` (the law scales: ``g1, g4`` with
    ``cf``, ``g2, g3, g5`` with ``k``). Least squares on a grid dense near 0, the nonlinear
    ``g2, g3, g5`` in log space, ``g1, g4 >= 0`` by NNLS; the max error on a fine uniform grid."""
    # scipy.optimize costs a second at import and this module loads with every `import pendubot_gym`
    # (the registry's friction): only the fit needs it
    from scipy.optimize import least_squares, nnls

    u = np.concatenate([[0.0], np.geomspace(1e-3, u_max, 600)])
    target = np.arctan(u)

    def linear(z):
        g2, g3, g5 = np.exp(z)
        basis = np.column_stack([np.tanh(g2 * u) - np.tanh(g3 * u), np.tanh(g5 * u)])
        return nnls(basis, target)[0], basis

    def residual(z):
        x, basis = linear(z)
        return basis @ x - target

    best = None
    for start in ((2.0, 0.05, 0.02), (1.0, 0.1, 0.05), (3.0, 0.02, 0.01), (1.5, 0.3, 0.1)):
        sol = least_squares(residual, np.log(start))
        g2, g3, g5 = np.exp(sol.x)
        if g2 < g3:
            continue
        (g1, g4), _ = linear(sol.x)
        fine = np.linspace(0.0, u_max, 200_001)
        err = float(np.abs(g1 * (np.tanh(g2 * fine) - np.tanh(g3 * fine)) + g4 * np.tanh(g5 * fine)
                           - np.arctan(fine)).max())
        if best is None or err < best[-1]:
            best = (float(g1), float(g2), float(g3), float(g4), float(g5), err)
    return best


def atan_law_coefficients(b: float, cf: float, k: float = 100.0, v_max: float = 20.0) -> np.ndarray:
    """Eq. (7) coefficients ``(6,)``, all ``>= 0``, for RealAIGym's law ``b v + cf atan(k v)``.

    ``g6 = b``; ``cf atan(k v)`` is fitted over ``|v| <= v_max`` rad/s with the Stribeck pair and
    the Coulomb term: ``atan`` rises fast (slope ``cf k`` at 0) and approaches its level
    ``cf pi / 2`` slowly (as ``1 / (k v)``), which one ``tanh`` cannot follow; the fit comes out as
    two ``tanh`` (``g3 = g5``: ``g1 tanh(g2 v) + (g4 - g1) tanh(g5 v)``, ``g4 >= g1``). Its largest
    error is **3.2 % of cf** over ``|v| <= 20`` rad/s at ``k = 100`` (at ``v`` near 0.17 rad/s; one
    ``tanh`` alone: 18 %); beyond ``v_max`` the error stays below ``cf / (k v)``. ``b, cf >= 0``,
    ``k, v_max > 0`` (``ValueError`` otherwise).
    """
    for name, value in (("b", b), ("cf", cf)):
        if not (np.isfinite(value) and value >= 0):
            raise ValueError(f"atan law: {name} must be finite and >= 0, got {value!r}")
    for name, value in (("k", k), ("v_max", v_max)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"atan law: {name} must be finite and > 0, got {value!r}")
    if cf == 0:
        return np.array([0.0, 0.0, 0.0, 0.0, 0.0, float(b)])
    g1, g2, g3, g4, g5, _ = _atan_shape(float(k * v_max))
    return np.array([cf * g1, k * g2, k * g3, cf * g4, k * g5, float(b)])


def signed_atan_law_coefficients(b: float, cf: float, k: float = 100.0, v_max: float = 20.0) -> np.ndarray:
    """Eq. (7) coefficients ``(6,)`` for ``b v + cf atan(k v)`` with **signed** ``b`` and ``cf``:
    :func:`atan_law_coefficients` of ``|cf|`` with ``cf``'s sign on the two levels ``g1, g4`` and
    ``g6 = b`` (the same fit, the same error bound: 3.2 % of ``|cf|`` at ``k = 100``).

    Only for RealAIGym's robustness benchmark (``pendubot_gym.benchmarks.realaigym``), whose model sweeps run
    ``b`` and ``cf`` through negative values (friction that feeds energy in): the kernel evaluates
    such coefficients as given, while the env refuses them (:func:`validate_coefficients`:
    friction dissipates). On the benchmark's 42 Coulomb runs the outcomes with these coefficients
    equal those under the exact ``atan`` law (tested). ``ValueError`` for non-finite ``b, cf`` or
    ``k, v_max <= 0``."""
    for name, value in (("b", b), ("cf", cf)):
        if not np.isfinite(value):
            raise ValueError(f"atan law: {name} must be finite, got {value!r}")
    out = atan_law_coefficients(0.0, abs(float(cf)), k, v_max)
    out[[0, 3]] *= np.sign(cf)
    out[5] = float(b)
    return out
