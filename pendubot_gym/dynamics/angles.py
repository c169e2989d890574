"""The one angle wrap of the project: angles to ``[-pi, pi)`` (rad), for arrays of any shape."""

from __future__ import annotations

import numpy as np

__all__ = ["wrap"]


def wrap(angle: np.ndarray) -> np.ndarray:
    """``angle`` (rad, any shape) wrapped to ``[-pi, pi)``."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi
