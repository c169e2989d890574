"""RealAIGym's pendubot plant as a model vector of the project's one kernel.

Their plant (``double_pendulum/model/plant.py``, "UnderactuatedLecture" formulas), in their
coordinates (``q1`` from hanging, ``q2`` relative; inertias ``I1, I2`` about the joints)::

    M q'' + C(q, q') q' - G(q) + F(q') = B u,    F_i = b_i q_i' + cf_i atan(100 q_i')
    M11 = I1 + I2 + m2 l1^2 + 2 m2 l1 r2 cos q2 (+ (gr^2 + 1) Ir),  M12 = I2 + m2 l1 r2 cos q2 (- gr Ir),
    M22 = I2 (+ gr^2 Ir),  G = -(m1 r1 + m2 l1) g sin q1 - m2 r2 g sin(q1 + q2), ...

maps exactly onto the kernel's lumped form (``qa = q1 - pi/2``, ``qu = q2``)::

    th1 = I1 + m2 l1^2,  th2 = I2,  th3 = m2 l1 r2,  th4 = (m1 r1 + m2 l1) g,  th5 = m2 r2 g

because ``I_joint = I_com + m r^2``; the motor inertia ``Ir`` (geared ``gr``, one motor type at
both joints) is the kernel's rotor terms (:attr:`RealAIGymParams.rotor`).

Friction is their law exactly: the kernel's ``atan`` Coulomb form with the coefficients
``(0, 0, 0, cf, 100, b)`` per joint (:func:`pendubot_gym.dynamics.friction.atan_law`; ``100`` is
their sharpness :data:`~pendubot_gym.dynamics.friction.ATAN_K`), so ``F_i = b_i q_i' + cf_i
atan(100 q_i')`` to within an ulp of their ``np.arctan``. The benchmark varies ``b`` and ``cf``
through negative values, which the env refuses (``friction.validate_coefficients``: the
coefficients are >= 0, friction dissipates). This module builds kernel vectors directly, without
that check: signed friction exists only in this benchmark path, as in their benchmark.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.friction import ATAN_K, atan_law

__all__ = [
    "DT",
    "RealAIGymParams",
    "C1_MODEL_1_0",
    "LEADERBOARD",
    "to_theirs",
    "to_ours",
]

@dataclass(frozen=True)
class RealAIGymParams:
    """A ``double_pendulum`` model-parameter set (their ``model_parameters.yml``; SI units).

    ``I1, I2`` are about the joints, ``r1, r2`` the centres of mass' distances from them, ``Ir``
    the motor (rotor) inertia with gear ratio ``gr``, ``b`` viscous (N m s) and ``cf`` Coulomb
    (N m, times ``atan(100 q')``) friction per joint, ``tl`` the torque limits (0: passive).
    """

    m1: float
    m2: float
    l1: float
    l2: float
    r1: float
    r2: float
    I1: float
    I2: float
    Ir: float = 0.0
    gr: float = 6.0
    b1: float = 0.0
    b2: float = 0.0
    cf1: float = 0.0
    cf2: float = 0.0
    g: float = 9.81
    tl1: float = 6.0
    tl2: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ValueError(f"params.{f.name} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"params.{f.name} must be finite, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        for name in ("m1", "m2", "l1", "l2", "r1", "r2", "I1", "I2", "g"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"params.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("Ir", "gr", "tl1", "tl2"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"params.{name} must be >= 0, got {getattr(self, name)!r}")
        th = self._theta()
        if th[0] * th[1] - th[2] ** 2 <= 0.0:
            raise ValueError("params give a mass matrix that is not positive definite (I1 I2 + m2 l1^2 I2 <= "
                             "(m2 l1 r2)^2)")

    def replace(self, **changes: float) -> RealAIGymParams:
        return dataclasses.replace(self, **changes)

    def _theta(self) -> np.ndarray:
        return np.array([
            self.I1 + self.m2 * self.l1 ** 2,
            self.I2,
            self.m2 * self.l1 * self.r2,
            (self.m1 * self.r1 + self.m2 * self.l1) * self.g,
            self.m2 * self.r2 * self.g,
        ])

    @property
    def theta(self) -> np.ndarray:
        """The kernel's ``th1..th5`` ``(5,)`` (see the module docstring)."""
        return self._theta()

    @property
    def rotor(self) -> np.ndarray:
        """The kernel's rotor terms ``(dM11, dM12, dM22)`` ``(3,)`` (kg m^2): one motor type at both
        joints (``Ir``, ``gr``), as :attr:`pendubot_gym.dynamics.params.PendubotParams.rotor` with ``Ir1 = Ir2 =
        Ir``, ``gr1 = gr2 = gr``: ``((gr^2 + 1) Ir, -gr Ir, gr^2 Ir)``, their mass matrix's terms."""
        return np.array([(self.gr ** 2 + 1.0) * self.Ir, -self.gr * self.Ir, self.gr ** 2 * self.Ir])

    #: The Coulomb form of :attr:`friction` (the kernel's ``p[20]``).
    coulomb = "atan"

    @property
    def friction(self) -> np.ndarray:
        """The ``atan``-form coefficients ``(2, 6)`` of ``b q' + cf atan(100 q')`` per joint,
        ``(0, 0, 0, cf, 100, b)``, signed (:func:`pendubot_gym.dynamics.friction.atan_law`)."""
        return np.stack([atan_law(self.b1, self.cf1, ATAN_K), atan_law(self.b2, self.cf2, ATAN_K)])

    def model_vector(self) -> np.ndarray:
        """The kernel's model vector ``(NP,)``: their plant, their friction law exactly."""
        return kernel.model_vector(self.theta, self.friction, self.rotor, self.coulomb)


#: RealAIGym's pendubot design C.1, model 1.0, identified parameters as published
#: (``data/system_identification/identified_parameters/design_C.1/model_1.0/model_parameters.yml``),
#: with the pendubot's torque limits (6, 0) N m.
C1_MODEL_1_0 = RealAIGymParams(
    m1=0.5234602302310271, m2=0.6255677234174437, l1=0.2, l2=0.3, r1=0.2, r2=0.25569305436052964,
    I1=0.031887199591513114, I2=0.05086984812807257, Ir=6.287203962819607e-05, gr=6.0,
    b1=0.001, b2=0.001, cf1=0.16, cf2=0.12, g=9.81, tl1=6.0, tl2=0.0,
)

#: What their simulation and robustness leaderboards simulate: C.1 model 1.0 with motor inertia,
#: damping and Coulomb friction set to zero (``sim_parameters.py``), torque limits (6, 0).
#: RealAIGym's control and integration period on their pendubot C.1 leaderboards (s).
DT = 0.002

LEADERBOARD = C1_MODEL_1_0.replace(Ir=0.0, b1=0.0, b2=0.0, cf1=0.0, cf2=0.0)


def to_theirs(x: np.ndarray) -> np.ndarray:
    """States ``(..., 4)`` from the paper's ``(qa, qu, dqa, dqu)`` to their ``(q1, q2, dq1, dq2)``."""
    out = np.array(x, dtype=np.float64, copy=True)
    out[..., 0] = out[..., 0] + 0.5 * np.pi
    return out


def to_ours(x: np.ndarray) -> np.ndarray:
    """States ``(..., 4)`` from their ``(q1, q2, dq1, dq2)`` to the paper's ``(qa, qu, dqa, dqu)``."""
    out = np.array(x, dtype=np.float64, copy=True)
    out[..., 0] = out[..., 0] - 0.5 * np.pi
    return out
