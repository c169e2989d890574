"""Balancing at the top: LQR (36)-(39) and the observer-based law (40).

``tau = -K e`` with ``e = (wrap(qa - pi/2), wrap(qu), dqa, dqu)`` and ``K`` from python-control:
``control.lqr(A, B, Q, R)`` on the linearisation (35), or, with ``discrete=True``,
``control.dlqr(Ad, Bd, Q dt, R dt)`` on its exact zero-order-hold discretisation at the control
period (the cost weights scaled by ``dt`` so both designs weigh the same continuous cost).

The observer-based law (40) adds ``-Omega_a_hat / Ga``: it cancels the matched disturbance on the
actuated channel (and so, through ``Omega_u = (Gu / Ga) Omega_a``, on the unactuated one too).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from agents.model import HALF_PI, NominalModel
from pendubot_gym.dynamics.angles import wrap

__all__ = ["LQRBalancer", "balance_error"]


def balance_error(x: np.ndarray) -> np.ndarray:
    """``(N, 4)`` error from the upright ``(pi/2, 0, 0, 0)`` with wrapped angles."""
    e = np.array(x, dtype=np.float64, copy=True)
    e[:, 0] = wrap(e[:, 0] - HALF_PI)
    e[:, 1] = wrap(e[:, 1])
    return e


@dataclass(frozen=True)
class LQRBalancer:
    model: NominalModel
    Q: tuple[float, ...] = (10.0, 10.0, 1.0, 1.0)
    R: float = 1.0
    discrete: bool = False
    K: np.ndarray = field(init=False, repr=False)
    P: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        q = np.asarray(self.Q, dtype=np.float64)
        q = np.diag(q) if q.ndim == 1 else q
        if q.shape != (4, 4):
            raise ValueError(f"LQR Q must be 4 diagonal weights or a 4x4 matrix, got shape {q.shape}")
        r = np.atleast_2d(np.asarray(self.R, dtype=np.float64))
        if self.discrete:
            dt = self.model.control_dt
            ad, bd = self.model.discrete_linearization()
            k, p, _ = control.dlqr(ad, bd, q * dt, r * dt)
        else:
            a, b = self.model.linearization()
            k, p, _ = control.lqr(a, b, q, r)
        k = np.asarray(k, dtype=np.float64).reshape(4)
        k.flags.writeable = False
        p = np.asarray(p, dtype=np.float64)
        p.flags.writeable = False
        object.__setattr__(self, "K", k)
        object.__setattr__(self, "P", p)

    def torque(self, x: np.ndarray) -> np.ndarray:
        """``-K e`` for each row of ``x`` ``(N, 4)`` (unsaturated, N m)."""
        return -(balance_error(x) @ self.K)

    def lyapunov(self, e: np.ndarray) -> np.ndarray:
        """``e^T P e`` for each row of the error ``e`` ``(N, 4)`` (``P`` the Riccati solution)."""
        return np.einsum("ni,ij,nj->n", e, self.P, e)

    @staticmethod
    def compensation(omega_hat: np.ndarray, ga: np.ndarray) -> np.ndarray:
        """The observer term of (40), ``-Omega_a_hat / Ga`` (N m)."""
        return -omega_hat / ga
