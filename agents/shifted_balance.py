"""Balancing about the disturbance-shifted equilibrium (a constant elbow torque leaves no offset).

With constant disturbance torques ``d = (d_a, d_u)`` (shoulder, elbow; e.g. from
:class:`agents.elbow_observer.JointObserver`), an equilibrium of eq. (3) held by the shoulder
torque alone satisfies ``G(q) = (tau + d_a, d_u)``::

    th4 cos qa + th5 cos(qa + qu) = tau + d_a,        th5 cos(qa + qu) = d_u

Two equations in ``(qa, qu, tau)``: a one-parameter family. Keeping link 1 at its set-point
``qa = pi/2`` gives ``cos(pi/2 + qu) = -sin qu``, so::

    qu_ss = -asin(d_u / th5),        tau_ss = d_u - d_a                               (S1)

Link 2 leans by ``qu_ss`` until its gravity torque about the elbow balances ``d_u``; it exists
while ``|d_u| < th5`` (1.57 N m on ``dfki_c1``). The law is the LQR of (36)-(39) about that point::

    tau = tau_ss - K (e - e_ss),    e_ss = (0, qu_ss, 0, 0)                            (S2)

which is the paper's ``-K e`` when ``d = 0``. For the matched part it does what (40) does
(``-d_a`` cancels it); for the elbow, where (40) cannot help, it moves the set-point instead, so the
steady state has no offset from the true equilibrium and the integrators of the observer remove
any bias (``K`` was designed at the upright; at ``|qu_ss| <= 0.1`` the linearisation changes by
``1 - cos qu_ss < 0.5 %``). ``|d_u| / th5`` is capped at ``max_ratio`` so that a transient of
the estimate never asks for a set-point far from upright.

A Coulomb elbow is not a constant torque: it flips with ``dqu`` and, in the band where
``|dqu| < 1/g5``, acts as a stiff damper. No static linear state feedback balances the pendubot
both with a free and with a locked elbow (see ``docs/extended-reference.md``), so (S2) leaves a limit cycle
whose size grows with the Coulomb level; the extended reference balances a sticking elbow with
:mod:`agents.stuck_elbow` instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.balance import LQRBalancer, balance_error

__all__ = ["ShiftedBalancer"]


@dataclass(frozen=True)
class ShiftedBalancer:
    """(S1)-(S2) around an :class:`agents.balance.LQRBalancer` (its ``K``)."""

    lqr: LQRBalancer
    max_ratio: float = 0.5

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_ratio) and 0.0 < self.max_ratio < 1.0):
            raise ValueError(f"shifted balance: max_ratio must be in (0, 1), got {self.max_ratio!r}")

    def equilibrium(self, d_a: np.ndarray, d_u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(qu_ss, tau_ss)`` of (S1) (rad, N m) for disturbance torques ``d_a, d_u`` (N m)."""
        th5 = float(self.lqr.model.theta[4])
        ratio = np.clip(np.asarray(d_u, dtype=np.float64) / th5, -self.max_ratio, self.max_ratio)
        return -np.arcsin(ratio), th5 * ratio - np.asarray(d_a, dtype=np.float64)

    def torque(self, x: np.ndarray, d_a: np.ndarray, d_u: np.ndarray) -> np.ndarray:
        """(S2) for each row of ``x`` ``(N, 4)`` (unsaturated, N m)."""
        qu_ss, tau_ss = self.equilibrium(d_a, d_u)
        e = balance_error(x)
        e[:, 1] -= qu_ss
        return tau_ss - e @ self.lqr.K
