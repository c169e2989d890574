"""Energy-based swing-up, eq. (18) (after Fantoni, Lozano & Spong 2000, the paper's ref. [11]).

With ``Et = E - E_top``, ``qt = wrap(qa - pi/2)`` and the nominal model terms ``Fa``, ``Ga``::

    tau = (-KD Fa - KP qt - dqa - Dhat sat(dqa / dw)) / (KE Et + KD Ga)            (18a)

from the Lyapunov candidate ``V = KE/2 Et^2 + KD/2 dqa^2 + KP/2 qt^2``. Because
``Et >= -2 E_top`` and ``Ga >= 1/th1``, the denominator stays positive when
``KD / KE > 2 th1 (th4 + th5)``; the constructor checks it.

With friction ``fa`` on the actuated joint (``Omega_a = -Ga fa``) the law gives
``dV/dt = -dqa^2 - Dhat dqa sat(dqa/dw) - (KE Et + KD Ga) fa dqa``: the adaptive term adds
``-Dhat |dqa|`` outside the dead zone. The adaptation (18b) with dead zone ``dw`` is implemented as
``Dhat' = delta (|e_w| + dw) = delta |dqa|`` while ``|dqa| > dw`` (``e_w = dqa - dw sat(dqa/dw)``
is the dead-zone error, zero inside it), and ``Dhat' = 0`` inside; the paper's definition of
``e_w`` in (19)-(28) is not legible in the text followed here, so this reading is ours. ``Dhat`` is capped at
``Dhat_max``.

``robust=False`` is the plain law of [11]: ``Dhat = 0``, no adaptation.

``qt`` is wrapped, so the law steers to the nearest upright. ``qt^2`` (hence ``V``) is
continuous across the wrap at the hanging position, and the torque there pushes away from it on
both sides, so the wrap is a repelling switching surface, not a source of chattering.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.model import HALF_PI, NominalModel
from pendubot_gym.dynamics.angles import wrap

__all__ = ["EnergySwingUp"]


@dataclass(frozen=True)
class EnergySwingUp:
    model: NominalModel
    KE: float = 1.0
    KD: float = 0.2
    KP: float = 1.0
    dw: float = 0.1
    delta: float = 0.05
    Dhat0: float = 0.0
    Dhat_max: float = 10.0
    robust: bool = True

    def __post_init__(self) -> None:
        for name in ("KE", "KD", "KP", "dw"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"swing-up gain {name} must be > 0, got {value!r}")
        for name in ("delta", "Dhat0", "Dhat_max"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"swing-up parameter {name} must be >= 0, got {value!r}")
        bound = self.kd_ke_bound(self.model)
        if not self.KD / self.KE > bound:
            raise ValueError(
                f"swing-up gains need KD / KE > 2 th1 (th4 + th5) = {bound:.4g} so that KE Et + KD Ga > 0; "
                f"got KD / KE = {self.KD / self.KE:.4g}"
            )

    @staticmethod
    def kd_ke_bound(model: NominalModel) -> float:
        """``2 th1 (th4 + th5)``: ``KD / KE`` must exceed it."""
        return 2.0 * float(model.theta[0]) * model.e_top

    @property
    def initial_dhat(self) -> float:
        return self.Dhat0 if self.robust else 0.0

    def torque(self, x: np.ndarray, terms: np.ndarray, energy: np.ndarray, dhat: np.ndarray) -> np.ndarray:
        """Eq. (18a) for each row: ``x`` ``(N, 4)`` (angles may be wrapped), ``terms`` the model's
        ``(N, 4)`` ``Fa, Ga, Fu, Gu``, ``energy`` ``(N,)`` nominal ``E``, ``dhat`` ``(N,)``. Unsaturated, N m."""
        dqa = x[:, 2]
        qt = wrap(x[:, 0] - HALF_PI)
        num = -self.KD * terms[:, 0] - self.KP * qt - dqa
        if self.robust:
            num = num - dhat * np.clip(dqa / self.dw, -1.0, 1.0)
        den = self.KE * (energy - self.model.e_top) + self.KD * terms[:, 1]
        return num / den

    def sampled_torque(self, x: np.ndarray, dhat: np.ndarray, omega_hat: np.ndarray | None = None,
                       lead: float = 0.0, energy_offset: np.ndarray | None = None) -> np.ndarray:
        """(18a) for a torque held over a control period, evaluated at the state predicted ``lead``
        seconds ahead (``lead = dt/2``: the midpoint of the hold, which removes the zero-order hold's
        average delay of ``dt/2``). The prediction is one Euler step of the nominal model with the
        law's own torque at ``x`` and the disturbance estimate ``omega_hat`` (matched: it enters
        ``ddqu`` as ``(Gu / Ga) omega_hat``). ``omega_hat`` also cancels the disturbance, ``- omega_hat / Ga``,
        when given. ``energy_offset`` ``(N,)`` (J), when given, raises the energy the law aims at
        to ``E_top + energy_offset`` (the extended reference's allowance for the elbow's losses; the
        paper's law is ``None``). Unsaturated, N m."""
        lim = self.model.torque_limit
        tau = self._full(x, dhat, omega_hat, energy_offset)
        if lead > 0.0:
            terms = self.model.terms(x)
            tau_h = np.clip(tau, -lim, lim)
            acc_a = terms[:, 0] + terms[:, 1] * tau_h
            acc_u = terms[:, 2] + terms[:, 3] * tau_h
            if omega_hat is not None:
                acc_a = acc_a + omega_hat
                acc_u = acc_u + terms[:, 3] / terms[:, 1] * omega_hat
            xm = np.empty_like(x)
            xm[:, 0] = x[:, 0] + lead * x[:, 2]
            xm[:, 1] = x[:, 1] + lead * x[:, 3]
            xm[:, 2] = x[:, 2] + lead * acc_a
            xm[:, 3] = x[:, 3] + lead * acc_u
            tau = self._full(xm, dhat, omega_hat, energy_offset)
        return tau

    def _full(self, x: np.ndarray, dhat: np.ndarray, omega_hat: np.ndarray | None,
              energy_offset: np.ndarray | None = None) -> np.ndarray:
        terms = self.model.terms(x)
        energy = self.model.energy(x)
        if energy_offset is not None:
            energy = energy - energy_offset
        tau = self.torque(x, terms, energy, dhat)
        if omega_hat is not None:
            tau = tau - omega_hat / terms[:, 1]
        return tau

    def adapt(self, dhat: np.ndarray, dqa: np.ndarray, dt: float) -> np.ndarray:
        """``Dhat`` after one period of (18b) (unchanged for the plain law)."""
        if not self.robust or self.delta == 0.0:
            return dhat
        rate = np.where(np.abs(dqa) > self.dw, self.delta * np.abs(dqa), 0.0)
        return np.minimum(dhat + dt * rate, self.Dhat_max)
