"""Swinging up and balancing with the elbow's friction holding link 2 to link 1.

A Coulomb elbow (level ``c``, N m) holds link 2 to link 1 while the torque it must transmit,
from the elbow row of eq. (3) with ``ddqu = dqu = 0``,

    tau_e = m12 ddqa + hu,      hu = th3 sin(qu) dqa^2 + th5 cos(qa + qu)               (K1)

stays within ``[-c, c]``. The arm is then one rigid body driven by the shoulder, and every
``ddqa`` in the *stick interval* ``v_nat +- c / m12``, ``v_nat = -hu / m12``, keeps it so. Write
``phi = qa + qu`` (link 2 from the horizontal), ``psi = wrap(phi - pi/2)``, ``delta = ddqa - v_nat``.
With the elbow stuck at ``qu``, ``ddphi = -w cos phi - kappa dphi^2 + delta`` with
``w = th5 / m12`` and ``kappa = th3 sin(qu) / m12``, and

    H = exp(2 kappa psi_r) (dphi^2 / 2 + w (sin phi + 2 kappa cos phi) / (1 + 4 kappa^2))    (K2)

obeys ``dH/dt = exp(2 kappa psi_r) dphi delta``: ``H`` is constant along the natural motion and
equals ``H_top = w / (1 + 4 kappa^2)`` on the orbits that end at rest with link 2 vertical
(``psi_r`` is the signed angle still to go to the upright ahead: ``psi`` when moving towards it,
``psi -+ 2 pi`` when moving away). This module has two laws built on (K1)-(K2):

* :meth:`StuckElbow.rigid_torque` (swing-up, the elbow may slide): link 1's acceleration
  ``v = (-hu + m22 (kq qu + kdq dqu)) / m12 + u_p`` drives the relative angle to zero by
  non-collocated feedback (the elbow row with ``d_u`` estimated gives
  ``ddqu = (d_u - hu - m12 v) / m22 = -kq qu - kdq dqu + (d_u - m12 u_p) / m22``; ``m22 = th2``
  plus any rotor's constant), so the
  elbow slides little and dissipates little (its loss is ``-d_u dqu``); ``u_p = U sat(ke (H_top -
  H) dphi)`` pumps ``H`` towards ``H_top``. The shoulder torque is the inverse dynamics with the
  observer's disturbance torques: ``tau = m11 v + m12 ddqu + ha - d_a``. Through a sticking
  elbow this pumps at most ``c / m12`` per radian, which is why the extended reference first
  pumps the total energy with (18a) and hands over to this law near ``E_top``.
* :meth:`StuckElbow.stuck_torque` (the elbow stuck): ``v`` is kept inside the stick interval of
  a held torque ``c_hold < c`` (so the elbow does not slip); far from the top
  ``delta = ke (H_top - H) dphi`` (``(H - H_top)^2`` decreases), within ``near`` of it the PD
  ``v = -kp psi - kd dphi``. The arm comes to rest with link 2 vertical (``psi = 0``), link 1 at
  ``pi/2 - qu`` and no torque across the elbow (``tau_e = 0`` in (K1)), so nothing creeps: a
  balanced equilibrium of the sticking elbow. Near the top ``ddpsi = w psi + delta``,
  ``|delta| <= c_hold / m12``, so the arm can be caught while
  ``|psi + dpsi / sqrt(w)| < c_hold / (m12 w) = c_hold / th5``.

:meth:`StuckElbow.reachable` is the hand-over test: ``|H_top - H| <= margin (c_hold / m12) |psi_r|``
(the clipped law can still close the gap on the way to the top).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.model import HALF_PI, NominalModel
from pendubot_gym.dynamics.angles import wrap

__all__ = ["StuckElbow", "Link2State"]


@dataclass(frozen=True)
class Link2State:
    """Per-row quantities of (K1)-(K2), each ``(N,)``."""

    qu: np.ndarray  # wrapped elbow angle (rad)
    phi: np.ndarray  # link 2 from the horizontal (rad, unwrapped as qa + qu)
    dphi: np.ndarray  # (rad/s)
    psi: np.ndarray  # wrap(phi - pi/2) (rad)
    psi_r: np.ndarray  # signed angle to the upright ahead (rad)
    m11: np.ndarray
    m12: np.ndarray
    ha: np.ndarray
    hu: np.ndarray
    H: np.ndarray  # (K2) (1/s^2)
    H_top: np.ndarray  # (1/s^2)


@dataclass(frozen=True)
class StuckElbow:
    """Gains of the two laws (see the module docstring); units SI."""

    model: NominalModel
    U: float = 20.0  # rad/s^2, pumping authority of the rigid swing-up
    ke: float = 1.0  # s^3, its energy gain
    kq: float = 200.0  # 1/s^2, relative-angle loop
    kdq: float = 28.0  # 1/s
    kick_speed: float = 0.05  # rad/s: below it (with H far below H_top) pump at +U to get moving
    kick_gap: float = 1.0  # 1/s^2
    kp: float = 40.0  # 1/s^2, stuck balance near the top
    kd: float = 12.0  # 1/s
    ke_stuck: float = 20.0  # s^3, stuck energy regulation
    near: float = 0.2  # rad, |psi| below which the PD acts
    margin: float = 0.6  # share of the clipped authority the hand-over may count on

    def __post_init__(self) -> None:
        for name in ("U", "ke", "kq", "kdq", "kick_speed", "kick_gap", "kp", "kd", "ke_stuck", "near"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"stuck-elbow gain {name} must be > 0, got {value!r}")
        if not (0.0 < self.margin <= 1.0):
            raise ValueError(f"stuck-elbow margin must be in (0, 1], got {self.margin!r}")

    def state(self, x: np.ndarray, terms: np.ndarray) -> Link2State:
        """(K1)-(K2) quantities of each row of ``x`` ``(N, 4)`` with the model's ``terms``."""
        th3, th5 = float(self.model.theta[2]), float(self.model.theta[4])
        m11, m12, ha, hu = self.model.inertia_and_bias(terms)
        qu = wrap(x[:, 1])
        phi = x[:, 0] + x[:, 1]
        dphi = x[:, 2] + x[:, 3]
        psi = wrap(phi - HALF_PI)
        away = psi * dphi > 0.0
        psi_r = np.where(away, psi - 2.0 * np.pi * np.sign(psi), psi)
        w = th5 / m12
        kappa = th3 * np.sin(qu) / m12
        norm = 1.0 + 4.0 * kappa * kappa
        s, c = np.sin(phi), np.cos(phi)
        h = np.exp(2.0 * kappa * psi_r) * (0.5 * dphi * dphi + w * (s + 2.0 * kappa * c) / norm)
        return Link2State(qu, phi, dphi, psi, psi_r, m11, m12, ha, hu, h, w / norm)

    def reachable(self, s: Link2State, c_hold: np.ndarray) -> np.ndarray:
        """The hand-over test ``|H_top - H| <= margin (c_hold / m12) |psi_r|`` per row."""
        return np.abs(s.H_top - s.H) <= self.margin * (c_hold / s.m12) * np.abs(s.psi_r)

    def rigid_torque(self, x: np.ndarray, s: Link2State, d_a: np.ndarray, d_u: np.ndarray) -> np.ndarray:
        """The rigid swing-up's shoulder torque (N m, unsaturated)."""
        m22 = self.model.m22
        gap = s.H_top - s.H
        kick = (np.abs(s.dphi) < self.kick_speed) & (gap > self.kick_gap)
        u_p = np.where(kick, self.U, self.U * np.clip(self.ke * gap * s.dphi, -1.0, 1.0))
        v = (-s.hu + m22 * (self.kq * s.qu + self.kdq * x[:, 3])) / s.m12 + u_p
        ddqu = (d_u - s.hu - s.m12 * v) / m22
        return s.m11 * v + s.m12 * ddqu + s.ha - d_a

    def stuck_torque(self, s: Link2State, d_a: np.ndarray, c_hold: np.ndarray) -> np.ndarray:
        """The stuck balance's shoulder torque (N m, unsaturated) holding at most ``c_hold`` (N m)
        across the elbow."""
        v_nat = -s.hu / s.m12
        far = v_nat + self.ke_stuck * (s.H_top - s.H) * s.dphi
        near = -self.kp * s.psi - self.kd * s.dphi
        half = c_hold / s.m12
        v = np.clip(np.where(np.abs(s.psi) < self.near, near, far), v_nat - half, v_nat + half)
        return s.m11 * v + s.ha - d_a

    def elbow_torque(self, s: Link2State, ddqa: np.ndarray) -> np.ndarray:
        """(K1): the torque the elbow must hold (N m) for link 1's acceleration ``ddqa`` with the
        elbow stuck."""
        return s.m12 * ddqa + s.hu
