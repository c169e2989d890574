"""Nonlinear disturbance observer for the actuated channel (Chen et al., IEEE TIE 2000).

The paper's observer equations (29)-(30) are not legible in the text this implementation follows;
this is the standard observer that fits its description (``docs/model.md``). With the nominal model
``ddqa = Fa + Ga tau + Omega_a`` and gain ``L > 0`` (1/s)::

    Omega_a_hat = z + L dqa,      z' = -L z - L (L dqa + Fa + Ga tau)

so that the estimation error obeys ``d/dt (Omega_a - Omega_a_hat) = -L (Omega_a - Omega_a_hat) +
dOmega_a/dt``: a constant disturbance is estimated exactly, a slowly varying one with a lag of
about ``1/L``.

Sampled at the control period ``dt`` with everything held over the period, the observer is a
first-order filter of the disturbance sample ``w_k = (dqa_{k+1} - dqa_k)/dt - Fa_k - Ga_k tau_k``::

    Omega_hat_{k+1} = Omega_hat_k + beta (w_k - Omega_hat_k)

written in the ``z`` form with ``Omega_hat = z + (beta/dt) dqa``, which needs only the current
step's quantities. ``discretization="euler"`` gives ``beta = L dt`` (the explicit Euler step of the
continuous observer, needs ``L dt < 2``); ``"exact"`` gives ``beta = 1 - exp(-L dt)``, the exact
discretisation of the error dynamics, stable and unbiased for any ``L dt``.

All methods work on arrays of rows (one pendubot per row); the observer holds no state itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DisturbanceObserver"]


@dataclass(frozen=True)
class DisturbanceObserver:
    """Gains of the observer; the state ``z`` (one number per row) lives with the caller."""

    gain: float
    dt: float
    discretization: str = "euler"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gain) and self.gain > 0):
            raise ValueError(f"observer gain L must be > 0 (1/s), got {self.gain!r}")
        if self.discretization not in ("euler", "exact"):
            raise ValueError(f"observer discretization must be 'euler' or 'exact', got {self.discretization!r}")
        if self.discretization == "euler" and self.gain * self.dt >= 2.0:
            raise ValueError(
                f"the Euler observer is unstable for L dt >= 2 (L = {self.gain}, dt = {self.dt}); "
                "lower L or use discretization='exact'"
            )

    @property
    def beta(self) -> float:
        """Fraction of the disturbance error closed per control period."""
        ld = self.gain * self.dt
        return ld if self.discretization == "euler" else -math.expm1(-ld)

    @property
    def velocity_gain(self) -> float:
        """``beta / dt`` (equals ``L`` for the Euler form)."""
        return self.beta / self.dt

    def initial_z(self, dqa: np.ndarray, omega0: np.ndarray | float = 0.0) -> np.ndarray:
        """The ``z`` that makes the estimate equal ``omega0`` at velocity ``dqa``."""
        return np.asarray(omega0, dtype=np.float64) - self.velocity_gain * np.asarray(dqa, dtype=np.float64)

    def estimate(self, z: np.ndarray, dqa: np.ndarray) -> np.ndarray:
        """``Omega_a_hat`` (rad/s^2) from the state ``z`` and the current velocity ``dqa``."""
        return z + self.velocity_gain * dqa

    def update(self, z: np.ndarray, dqa: np.ndarray, fa: np.ndarray, ga: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``z`` after one control period in which ``tau`` (the torque actually applied) was held,
        from this step's ``dqa``, ``Fa``, ``Ga``."""
        beta = self.beta
        return (1.0 - beta) * z - beta * (self.velocity_gain * dqa + fa + ga * tau)
