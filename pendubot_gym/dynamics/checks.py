"""Checks of user input shared by the env modules: each raises ``ValueError`` naming the field.

A "real number" here is an ``int``, ``float`` or numpy integer/floating scalar (or a 0-d array of
one), never a ``bool``, a string, a complex number or ``None``: ``torque_limit=True`` or
``torque_noise="0.1"`` is refused rather than read as 1.0 or 0.1. Flags must be real booleans
(``bool`` or ``numpy.bool_``), so ``terminate_on_fall="no"`` is refused rather than read as true.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

__all__ = ["real", "positive", "real_array", "has_bool", "flag", "mapping", "unknown_keys", "seed"]


def real(name: str, value: Any, finite: bool = True) -> float:
    """``value`` as a float; ``ValueError`` naming ``name`` unless it is a real number (finite
    unless ``finite=False``)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating, np.ndarray)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if isinstance(value, np.ndarray):
        if value.ndim != 0 or value.dtype.kind not in "iuf":
            raise ValueError(f"{name} must be a number, got {value!r}")
        value = value[()]
    try:
        v = float(value)
    except OverflowError:  # an int too large for a float
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if finite and not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def positive(name: str, value: Any) -> float:
    """A finite real number ``> 0`` (see :func:`real`)."""
    v = real(name, value)
    if not v > 0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


def real_array(name: str, value: Any, shape: tuple[int, ...], what: str = "") -> np.ndarray:
    """``value`` as a float64 array of ``shape``; ``ValueError`` naming ``name`` unless it holds
    finite real numbers only (no booleans, strings, complex numbers or ``None``).

    ``what`` describes the entries for the message (e.g. ``"(qa, qu, dqa, dqu)"``).
    """
    want = f"{' x '.join(map(str, shape)) or 'a'} finite number{'s' if shape else ''}{' ' + what if what else ''}"
    if isinstance(value, (str, bytes, Mapping)) or has_bool(value):
        raise ValueError(f"{name} must be {want}, got {value!r}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError):  # ragged sequences, ...
        raise ValueError(f"{name} must be {want}, got {value!r}") from None
    if arr.dtype == object:
        # a sequence of Python numbers too large for any numpy type, or of non-numbers
        items = list(arr.reshape(-1))
        if arr.shape == shape and all(
            isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_)) for v in items
        ):
            try:
                arr = np.array([float(v) for v in items]).reshape(shape)
            except OverflowError:
                raise ValueError(f"{name} must be {want}, got {value!r}") from None
        else:
            raise ValueError(f"{name} must be {want}, got {value!r}")
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"{name} must be {want}, got {value!r}")
    if arr.shape != shape:
        raise ValueError(f"{name} must be {want}, got shape {arr.shape}: {value!r}")
    try:
        out = arr.astype(np.float64)
    except OverflowError:  # pragma: no cover - numpy integers always fit a float64
        raise ValueError(f"{name} must be {want}, got {value!r}") from None
    if not np.all(np.isfinite(out)):
        raise ValueError(f"{name} must be {want}, got {value!r}")
    return out


def has_bool(value: Any) -> bool:
    """Whether a (nested) list or tuple holds a boolean, which numpy would turn into 0 or 1."""
    if isinstance(value, (list, tuple)):
        return any(isinstance(v, (bool, np.bool_)) or has_bool(v) for v in value)
    return False


def flag(name: str, value: Any) -> bool:
    """A boolean flag; ``ValueError`` naming ``name`` for anything else (``"no"``, ``0``, ``None``)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def mapping(name: str, value: Any) -> Mapping:
    """``value`` itself if it is a mapping, else ``ValueError`` naming ``name``."""
    if not isinstance(value, Mapping):
        raise ValueError(f"{name} must be a mapping, got {type(value).__name__}: {value!r}")
    return value


def unknown_keys(keys: Iterable[Any], known: Iterable[str]) -> list[Any]:
    """The keys of ``keys`` not in ``known``, sorted by their text (keys of any type)."""
    known = set(known)
    return sorted((k for k in keys if not (isinstance(k, str) and k in known)), key=repr)


def seed(name: str, value: Any) -> int | None:
    """A seed as Gymnasium takes it: ``None`` or an integer ``>= 0`` (not a bool or a float)."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{name} must be None or an integer >= 0, got {value!r}")
    return int(value)
