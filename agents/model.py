"""The controllers' nominal model: the rigid-body pendubot the controllers believe in.

Every term here is computed by :mod:`pendubot_gym.dynamics.kernel` (the one implementation of ``M``, ``C``,
``G``) called with the *nominal* lumped parameters and **zero friction**. A controller built from
an env reads only the env's configured preset, torque limit and control period
(``env.unwrapped.config``), never the friction or parameters drawn for an episode.

Terms (paper, eq. (4)): ``ddqa = Fa + Ga tau``, ``ddqu = Fu + Gu tau`` (frictionless), the total
energy ``E`` with ``E_top = th4 + th5``, and the linearisation at the top, eq. (35). A plant with
motor rotors (``PendubotParams.rotor``, constant additions ``dM11, dM12, dM22`` to the mass
matrix) gives the nominal model the same mass matrix; eq. (35) is then the general form below,
which reduces to the paper's exactly (bit for bit) when the rotor terms are zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.dynamics.params import PendubotParams, resolve_params

__all__ = ["NominalModel", "wrap"]

HALF_PI = 0.5 * math.pi


@dataclass(frozen=True)
class NominalModel:
    """Nominal lumped parameters ``th1..th5``, the actuator's limit, the control period and the
    rotors' mass-matrix terms ``rotor = (dM11, dM12, dM22)`` (kg m^2, default none).

    ``p`` is the kernel's model vector with all friction coefficients zero.
    """

    theta: np.ndarray
    torque_limit: float = 5.0
    control_dt: float = 0.001
    rotor: np.ndarray = field(default_factory=lambda: np.zeros(3))
    p: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        theta = np.array(self.theta, dtype=np.float64)
        if theta.shape != (5,) or not np.all(np.isfinite(theta)) or np.any(theta <= 0):
            raise ValueError(f"theta must be 5 positive finite numbers, got {self.theta!r}")
        theta.flags.writeable = False
        object.__setattr__(self, "theta", theta)
        rotor = np.array(self.rotor, dtype=np.float64)
        if rotor.shape != (3,) or not np.all(np.isfinite(rotor)):
            raise ValueError(f"rotor must be 3 finite numbers (dM11, dM12, dM22), got {self.rotor!r}")
        rotor.flags.writeable = False
        object.__setattr__(self, "rotor", rotor)
        p = kernel.model_vector(theta, np.zeros((2, 6)), rotor)
        p.flags.writeable = False
        object.__setattr__(self, "p", p)
        if not (math.isfinite(self.torque_limit) and self.torque_limit > 0):
            raise ValueError(f"torque_limit must be > 0, got {self.torque_limit!r}")
        if not (math.isfinite(self.control_dt) and self.control_dt > 0):
            raise ValueError(f"control_dt must be > 0, got {self.control_dt!r}")

    # -- construction ----------------------------------------------------------------------------

    @classmethod
    def from_params(cls, params: str | PendubotParams | None = "eom2015", torque_limit: float = 5.0,
                    control_dt: float = 0.001) -> NominalModel:
        params = resolve_params(params)
        return cls(params.theta, float(torque_limit), float(control_dt), params.rotor)

    @classmethod
    def from_env(cls, env) -> NominalModel:
        """The nominal model of ``env`` (any wrapper of a ``PendubotEnv``): its configured preset,
        torque limit and control period. The friction and any per-episode draw are not read."""
        config = env.unwrapped.config
        return cls(config.params.theta, float(config.torque_limit), float(config.control_dt), config.params.rotor)

    # -- terms -----------------------------------------------------------------------------------

    @property
    def e_top(self) -> float:
        """Energy at the upright equilibrium, ``th4 + th5`` (J)."""
        return float(self.theta[3] + self.theta[4])

    def terms(self, x: np.ndarray) -> np.ndarray:
        """``(N, 4)`` columns ``Fa, Ga, Fu, Gu`` of the frictionless model at the states ``x`` ``(N, 4)``."""
        return kernel.model_terms_batch(np.ascontiguousarray(x, dtype=np.float64), self.p)

    @property
    def m22(self) -> float:
        """``M22 = th2`` plus the rotors' constant ``dM22`` (kg m^2)."""
        return float(self.theta[1] + self.rotor[2])

    def inertia_and_bias(self, terms: np.ndarray) -> tuple[np.ndarray, ...]:
        """``m11, m12, ha, hu`` ``(N,)`` each from the kernel's ``terms`` ``(N, 4)`` (:meth:`terms`).

        ``M = [[m11, m12], [m12, m22]]`` (``m22`` constant, :attr:`m22`) and the bias
        ``h = C dq + G`` of eq. (3), recovered from the affine form without a second copy of the
        model: ``(Ga, Gu)`` is the first column of ``M^-1``, so ``m12 = -m22 Gu / Ga`` and
        ``det M = m22 / Ga`` give ``m11``; and ``(Fa, Fu) = -M^-1 h`` gives ``h = -M (Fa, Fu)``.
        Units: kg m^2 and N m.
        """
        m22 = self.m22
        fa, ga, fu, gu = terms[:, 0], terms[:, 1], terms[:, 2], terms[:, 3]
        m12 = -m22 * gu / ga
        m11 = 1.0 / ga + m12 * m12 / m22
        ha = -(m11 * fa + m12 * fu)
        hu = -(m12 * fa + m22 * fu)
        return m11, m12, ha, hu

    def energy(self, x: np.ndarray) -> np.ndarray:
        """Total energy ``E`` (J) of each row of ``x`` ``(N, 4)``."""
        return kernel.energy_batch(np.ascontiguousarray(x, dtype=np.float64), self.p)

    # -- linearisation at the top, eq. (35) -------------------------------------------------------

    def linearization(self) -> tuple[np.ndarray, np.ndarray]:
        """``A`` ``(4, 4)``, ``B`` ``(4, 1)`` of eq. (35): ``de/dt = A e + B tau`` about ``(pi/2, 0, 0, 0)``
        with ``e = (qa - pi/2, qu, dqa, dqu)`` and ``Y = th1 th2 - th3^2``.

        With rotors, ``M0 dde = K e + (tau, 0)`` with ``M0 = M(qu = 0)``,
        ``K = [[th4 + th5, th5], [th5, th5]]``, so ``Y = det M0`` and each entry of ``M0^-1 K`` is
        the paper's plus a rotor part (bracketed below) that is an exact zero without rotors."""
        th1, th2, th3, th4, th5 = self.theta
        r11, r12, r22 = self.rotor
        y = th1 * th2 - th3**2 + (r11 * (th2 + r22) + r22 * (th1 + th2) - r12 * (2.0 * th2 + r12)
                                  + 2.0 * th3 * (r22 - r12))
        a = np.zeros((4, 4))
        a[0, 2] = a[1, 3] = 1.0
        a[2, 0] = (th2 * th4 - th3 * th5 + (r22 * th4 + (r22 - r12) * th5)) / y
        a[2, 1] = (-th3 * th5 + (r22 - r12) * th5) / y
        a[3, 0] = ((th1 + th3) * th5 - (th2 + th3) * th4 + (r11 * th5 - r12 * (th4 + th5))) / y
        a[3, 1] = ((th1 + th3) * th5 + (r11 - r12) * th5) / y
        b = np.array([[0.0], [0.0], [(th2 + r22) / y], [-(th2 + th3 + r12) / y]])
        return a, b

    def numerical_linearization(self, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
        """``A``, ``B`` at the top by central differences of the kernel's :func:`~pendubot_gym.dynamics.kernel.rhs`."""
        x0 = np.array([HALF_PI, 0.0, 0.0, 0.0])
        a = np.empty((4, 4))
        for j in range(4):
            d = np.zeros(4)
            d[j] = eps
            a[:, j] = (kernel.rhs(x0 + d, 0.0, 0.0, self.p) - kernel.rhs(x0 - d, 0.0, 0.0, self.p)) / (2 * eps)
        b = ((kernel.rhs(x0, eps, 0.0, self.p) - kernel.rhs(x0, -eps, 0.0, self.p)) / (2 * eps))[:, None]
        return a, b

    def discrete_linearization(self, dt: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Exact zero-order-hold discretisation of eq. (35) at ``dt`` (default: the control period)."""
        dt = self.control_dt if dt is None else float(dt)
        a, b = self.linearization()
        m = np.zeros((5, 5))
        m[:4, :4] = a
        m[:4, 4:] = b
        em = expm(m * dt)
        return em[:4, :4], em[:4, 4:]
