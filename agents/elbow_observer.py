"""Disturbances on both joints, in torque, and the elbow's Coulomb level estimated online.

The paper's observer (:mod:`agents.observer`) estimates the actuated channel only, which is enough
for friction at the motor (a matched disturbance). Friction at the elbow is not matched, so the
extended reference estimates the elbow row of eq. (3) too. With the nominal frictionless model
``ddq = F(x) + G(x) tau + Omega`` (``F = (Fa, Fu)``, ``G = (Ga, Gu)``), the same Chen et al.
nonlinear disturbance observer runs on each row with measured velocities::

    Omega_hat_i = z_i + L dq_i,      z_i' = -L z_i - L (L dq_i + F_i + G_i tau)      (i = a, u)

(sampled exactly as :class:`agents.observer.DisturbanceObserver`, which each row reuses), so that
``d/dt (Omega_i - Omega_hat_i) = -L (Omega_i - Omega_hat_i) + dOmega_i/dt``: a constant elbow
torque is estimated without error. The disturbance *torques* follow from ``Omega = M^-1 d``::

    (d_a, d_u) = M(q) Omega_hat                                                        (E1)

``d_a`` is what acts at the shoulder (its friction, an external torque), ``d_u`` what acts at the
elbow (``-f_u(dqu)`` plus any external torque). These are the quantities the extended controller
uses: ``-d_a`` cancels the shoulder's share exactly, ``d_u`` shifts the balancing equilibrium.

:class:`CoulombEstimator` fits ``-d_u = c sign(dqu) + b dqu`` by least squares over the samples
in which the elbow slides (``|dqu| > v_min``), which the swing-up provides within a second; the
Coulomb level ``c`` (N m) sets how much torque the elbow can hold when it sticks. The sums live
in the caller's per-row state, five numbers per row.

All methods work on rows (one pendubot per row) and hold no state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.model import NominalModel
from agents.observer import DisturbanceObserver

__all__ = ["JointObserver", "CoulombEstimator", "N_SUMS"]

#: Least-squares sums kept per row: S00, S01, S11, r0, r1 (see :class:`CoulombEstimator`).
N_SUMS = 5


@dataclass(frozen=True)
class JointObserver:
    """Chen et al.'s observer on both rows of eq. (3); ``z`` is ``(N, 2)`` (actuated, unactuated)."""

    model: NominalModel
    gain: float
    discretization: str = "euler"

    def __post_init__(self) -> None:
        object.__setattr__(self, "_row", DisturbanceObserver(self.gain, self.model.control_dt, self.discretization))

    @property
    def row(self) -> DisturbanceObserver:
        """The one-row observer both channels use (same gain and sampling)."""
        return self._row  # type: ignore[attr-defined]

    def initial_z(self, dq: np.ndarray) -> np.ndarray:
        """``z`` ``(N, 2)`` that starts the estimate at zero for velocities ``dq`` ``(N, 2)``."""
        return self.row.initial_z(dq)

    def estimate(self, z: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``(Omega_a_hat, Omega_u_hat)`` ``(N, 2)`` (rad/s^2)."""
        return self.row.estimate(z, dq)

    def update(self, z: np.ndarray, dq: np.ndarray, terms: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``z`` after one control period with ``tau`` (the torque applied, ``(N,)``) held."""
        f = terms[:, [0, 2]]
        g = terms[:, [1, 3]]
        return self.row.update(z, dq, f, g, tau[:, None])

    def torques(self, omega: np.ndarray, terms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(d_a, d_u)`` (N m) of (E1) from the estimate ``omega`` ``(N, 2)``."""
        m11, m12, _, _ = self.model.inertia_and_bias(terms)
        return m11 * omega[:, 0] + m12 * omega[:, 1], m12 * omega[:, 0] + self.model.m22 * omega[:, 1]


@dataclass(frozen=True)
class CoulombEstimator:
    """Least squares of ``-d_u = c sign(dqu) + b dqu`` over sliding samples (``|dqu| > v_min`` rad/s).

    ``sums`` ``(N, 5)``: ``S = sum phi phi^T`` (S00, S01, S11) and ``r = sum phi (-d_u)`` (r0, r1)
    with ``phi = (sign dqu, dqu)``. An estimate exists once ``n_min`` samples are in, i.e. when
    ``S00 >= n_min`` (each sliding sample adds 1 to it).
    """

    v_min: float = 0.1
    n_min: int = 50

    def __post_init__(self) -> None:
        if not (math.isfinite(self.v_min) and self.v_min > 0):
            raise ValueError(f"estimator.v_min must be > 0 (rad/s), got {self.v_min!r}")
        if int(self.n_min) != self.n_min or self.n_min < 2:
            raise ValueError(f"estimator.n_min must be an integer >= 2, got {self.n_min!r}")

    def update(self, sums: np.ndarray, dqu: np.ndarray, d_u: np.ndarray) -> np.ndarray:
        """The sums after one sample per row (rows not sliding are unchanged)."""
        sliding = np.abs(dqu) > self.v_min
        s = np.where(sliding, np.sign(dqu), 0.0)
        v = np.where(sliding, dqu, 0.0)
        y = np.where(sliding, -d_u, 0.0)
        out = sums.copy()
        out[:, 0] += s * s
        out[:, 1] += s * v
        out[:, 2] += v * v
        out[:, 3] += s * y
        out[:, 4] += v * y
        return out

    def estimate(self, sums: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(c, b, known)`` per row: Coulomb level (N m, clipped at 0), viscous coefficient
        (N m s/rad) and whether enough samples are in (``c = b = 0`` where not)."""
        s00, s01, s11, r0, r1 = sums.T
        det = s00 * s11 - s01 * s01
        known = (s00 >= self.n_min) & (det > 1e-12 * np.maximum(s00 * s11, 1e-300))
        safe = np.where(known, det, 1.0)
        c = np.where(known, (s11 * r0 - s01 * r1) / safe, 0.0)
        b = np.where(known, (s00 * r1 - s01 * r0) / safe, 0.0)
        return np.maximum(c, 0.0), b, known
