"""The one compiled implementation of the pendubot's dynamics, eq. (3) with friction eq. (7).

Everything that needs the physics calls into this module: the single env, the batched env, the
controllers' nominal model and the benchmarks. Nothing else writes ``M``, ``C`` or ``G``.

Conventions
-----------
* State ``x = (qa, qu, dqa, dqu)`` (rad, rad/s), paper coordinates: ``qa`` from the horizontal,
  ``qu`` relative to link 1. Angles are not wrapped.
* Model vector ``p`` (float64, shape ``(NP,) = (17,)``): ``p[0:5] = th1..th5``, ``p[5:11]`` the
  actuated joint's friction ``g1..g6``, ``p[11:17]`` the unactuated joint's. A batch of models is
  ``(N, 17)``.
* Joint torques ``ua`` (actuated: motor plus external) and ``uu`` (unactuated: external only),
  N m, held constant over an integration call.

Equations: ``M(q) ddq + C(q, dq) dq + G(q) + f(dq) = (ua, uu)`` with
``M = [[th1 + th2 + 2 th3 cos qu, th2 + th3 cos qu], [th2 + th3 cos qu, th2]]``,
``C dq = (-th3 sin qu (2 dqa dqu + dqu^2), th3 sin qu dqa^2)``,
``G = (th4 cos qa + th5 cos(qa + qu), th5 cos(qa + qu))``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = [
    "NP",
    "STATUS_OK",
    "STATUS_NONFINITE",
    "STATUS_VELOCITY_LIMIT",
    "model_vector",
    "friction_torque",
    "accelerations",
    "rk4_step",
    "integrate",
    "integrate_batch",
    "integrate_batch_parallel",
    "stiffness_bound",
    "substeps_for",
    "rhs",
    "model_terms_batch",
    "energy_batch",
]

NP = 17
STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_VELOCITY_LIMIT = 2

_jit = nb.njit(cache=True, fastmath=False, nogil=True)


def model_vector(theta: np.ndarray, friction: np.ndarray) -> np.ndarray:
    """Pack lumped parameters ``(5,)`` and friction ``(2, 6)`` into the kernel's ``(17,)`` vector."""
    p = np.empty(NP, dtype=np.float64)
    p[0:5] = theta
    p[5:17] = np.asarray(friction, dtype=np.float64).reshape(12)
    return p


@_jit
def _tanh(x: float) -> float:
    """``math.tanh`` with its saturation made explicit: for ``|x| >= 20`` the double-precision
    result is exactly ``+-1`` (it is from ``|x| > 19.0616``), so the call is skipped there."""
    if x >= 20.0:
        return 1.0
    if x <= -20.0:
        return -1.0
    return math.tanh(x)


@_jit
def friction_torque(v: float, p: np.ndarray, offset: int) -> float:
    """Eq. (7) with coefficients ``p[offset:offset + 6]``; ``v`` in rad/s, result in N m.

    Two shortcuts that leave every result bit-identical (finite ``v``, coefficients not ``-0.0``):
    a frictionless joint (all six coefficients zero, where the formula gives exactly ``+0.0``)
    costs no ``tanh``, and equal rates ``g2 == g5`` (as in the paper-like default) share one.
    """
    g1 = p[offset]
    g2 = p[offset + 1]
    g3 = p[offset + 2]
    g4 = p[offset + 3]
    g5 = p[offset + 4]
    g6 = p[offset + 5]
    if g1 == 0.0 and g2 == 0.0 and g3 == 0.0 and g4 == 0.0 and g5 == 0.0 and g6 == 0.0:
        return 0.0
    t2 = _tanh(g2 * v)
    t5 = t2 if g5 == g2 else _tanh(g5 * v)
    return g1 * (t2 - _tanh(g3 * v)) + g4 * t5 + g6 * v


@_jit
def _mass_matrix(qu: float, p: np.ndarray):
    """Entries ``(m11, m12, m22)`` of ``M(q)`` and ``Xi = det M = th1 th2 - th3^2 cos^2 qu``."""
    return _mass_matrix_cs(math.cos(qu), p)


@_jit
def _mass_matrix_cs(cu: float, p: np.ndarray):
    """:func:`_mass_matrix` from ``cu = cos qu``."""
    m12 = p[1] + p[2] * cu
    return p[0] + p[1] + 2.0 * p[2] * cu, m12, p[1], p[0] * p[1] - p[2] * p[2] * cu * cu


@_jit
def _minv_and_bias(qa: float, qu: float, dqa: float, dqu: float, p: np.ndarray):
    """Inverse mass matrix entries ``(iaa, iau, iuu)`` and bias ``h = C dq + G`` (frictionless)."""
    th3 = p[2]
    th4 = p[3]
    th5 = p[4]
    su = math.sin(qu)
    cu = math.cos(qu)
    sa = math.sin(qa)
    ca = math.cos(qa)
    m11, m12, m22, xi = _mass_matrix_cs(cu, p)
    # cos(qa + qu) from the two angles' sines and cosines: two sincos pairs instead of four calls
    g12 = th5 * (ca * cu - sa * su)
    ha = -th3 * su * (2.0 * dqa * dqu + dqu * dqu) + th4 * ca + g12
    hu = th3 * su * dqa * dqa + g12
    return m22 / xi, -m12 / xi, m11 / xi, ha, hu


@_jit
def accelerations(qa: float, qu: float, dqa: float, dqu: float, ua: float, uu: float, p: np.ndarray):
    """``(ddqa, ddqu) = M^-1 ((ua, uu) - C dq - G - f(dq))`` in rad/s^2."""
    iaa, iau, iuu, ha, hu = _minv_and_bias(qa, qu, dqa, dqu, p)
    ra = ua - ha - friction_torque(dqa, p, 5)
    ru = uu - hu - friction_torque(dqu, p, 11)
    return iaa * ra + iau * ru, iau * ra + iuu * ru


@_jit
def rk4_step(qa: float, qu: float, dqa: float, dqu: float, ua: float, uu: float, p: np.ndarray, h: float):
    """One classical RK4 step of length ``h`` (s) with the torques held; returns the new state."""
    a1, b1 = accelerations(qa, qu, dqa, dqu, ua, uu, p)
    hh = 0.5 * h
    qa2 = qa + hh * dqa
    qu2 = qu + hh * dqu
    va2 = dqa + hh * a1
    vu2 = dqu + hh * b1
    a2, b2 = accelerations(qa2, qu2, va2, vu2, ua, uu, p)
    qa3 = qa + hh * va2
    qu3 = qu + hh * vu2
    va3 = dqa + hh * a2
    vu3 = dqu + hh * b2
    a3, b3 = accelerations(qa3, qu3, va3, vu3, ua, uu, p)
    qa4 = qa + h * va3
    qu4 = qu + h * vu3
    va4 = dqa + h * a3
    vu4 = dqu + h * b3
    a4, b4 = accelerations(qa4, qu4, va4, vu4, ua, uu, p)
    s = h / 6.0
    return (
        qa + s * (dqa + 2.0 * va2 + 2.0 * va3 + va4),
        qu + s * (dqu + 2.0 * vu2 + 2.0 * vu3 + vu4),
        dqa + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
        dqu + s * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
    )


@_jit
def integrate(x: np.ndarray, ua: float, uu: float, p: np.ndarray, h: float, n_substeps: int, v_max: float) -> int:
    """Advance ``x`` (``(4,)``, in place) by ``n_substeps`` RK4 steps of ``h`` with torques held.

    Returns :data:`STATUS_OK`, or :data:`STATUS_NONFINITE` / :data:`STATUS_VELOCITY_LIMIT` when the
    result is not finite or a speed exceeds ``v_max`` (rad/s); then ``x`` is left unchanged.
    """
    qa = x[0]
    qu = x[1]
    dqa = x[2]
    dqu = x[3]
    for _ in range(n_substeps):
        qa, qu, dqa, dqu = rk4_step(qa, qu, dqa, dqu, ua, uu, p, h)
    if not (math.isfinite(qa) and math.isfinite(qu) and math.isfinite(dqa) and math.isfinite(dqu)):
        return STATUS_NONFINITE
    if abs(dqa) > v_max or abs(dqu) > v_max:
        return STATUS_VELOCITY_LIMIT
    x[0] = qa
    x[1] = qu
    x[2] = dqa
    x[3] = dqu
    return STATUS_OK


@_jit
def integrate_batch(
    x: np.ndarray,
    ua: np.ndarray,
    uu: np.ndarray,
    p: np.ndarray,
    h: np.ndarray,
    n_substeps: np.ndarray,
    v_max: float,
    status: np.ndarray,
) -> None:
    """:func:`integrate` for each row: ``x`` ``(N, 4)``, ``ua, uu, h, n_substeps`` ``(N,)``,
    ``p`` ``(N, 17)``; ``status`` ``(N,)`` int receives each row's status.
    """
    for i in range(x.shape[0]):
        status[i] = integrate(x[i], ua[i], uu[i], p[i], h[i], n_substeps[i], v_max)


@nb.njit(cache=True, fastmath=False, nogil=True, parallel=True)
def integrate_batch_parallel(
    x: np.ndarray,
    ua: np.ndarray,
    uu: np.ndarray,
    p: np.ndarray,
    h: np.ndarray,
    n_substeps: np.ndarray,
    v_max: float,
    status: np.ndarray,
) -> None:
    """:func:`integrate_batch` with the rows shared out over numba's threads (``prange``).

    Each row runs the same scalar :func:`integrate`, so the results equal the serial loop's bit
    for bit. Launching the threads costs a few microseconds, which the rows repay from about
    eight on (10 substeps each, idle cores).
    """
    for i in nb.prange(x.shape[0]):
        status[i] = integrate(x[i], ua[i], uu[i], p[i], h[i], n_substeps[i], v_max)


@_jit
def stiffness_bound(p: np.ndarray) -> float:
    """Upper bound (1/s) on the friction's eigenvalue magnitude ``|eig(M^-1 df/d(dq))|``.

    The eigenvalues of ``M^-1 diag(fa', fu')`` are real and non-negative and sum to its trace,
    which is largest at ``qu = 0``; with ``f' <= g1 g2 + g4 g5 + g6`` this bounds them all.
    Explicit RK4 stays stable on a decaying mode while ``h * lambda`` is below about 2.78.
    """
    m11, m12, m22, xi = _mass_matrix(0.0, p)
    slope_a = p[5] * p[6] + p[8] * p[9] + p[10]
    slope_u = p[11] * p[12] + p[14] * p[15] + p[16]
    return (m22 * slope_a + m11 * slope_u) / xi


@_jit
def rhs(x: np.ndarray, ua: float, uu: float, p: np.ndarray) -> np.ndarray:
    """State derivative ``dx/dt`` ``(4,)`` for tests, Jacobians and reference integrators."""
    ddqa, ddqu = accelerations(x[0], x[1], x[2], x[3], ua, uu, p)
    return np.array([x[2], x[3], ddqa, ddqu])


@_jit
def model_terms_batch(x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Frictionless affine form ``ddqa = Fa + Ga tau``, ``ddqu = Fu + Gu tau`` for each row.

    ``x`` ``(N, 4)``, ``p`` ``(17,)`` (one nominal model; friction entries ignored). Returns
    ``(N, 4)`` with columns ``Fa, Ga, Fu, Gu`` (rad/s^2, rad/(s^2 N m)). These are the terms the
    controllers of section III use; ``Ga = th2 / Xi > 0``.
    """
    n = x.shape[0]
    out = np.empty((n, 4))
    for i in range(n):
        iaa, iau, iuu, ha, hu = _minv_and_bias(x[i, 0], x[i, 1], x[i, 2], x[i, 3], p)
        out[i, 0] = -(iaa * ha + iau * hu)
        out[i, 1] = iaa
        out[i, 2] = -(iau * ha + iuu * hu)
        out[i, 3] = iau
    return out


@_jit
def energy_batch(x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Total energy ``E = 1/2 dq^T M dq + th4 sin qa + th5 sin(qa + qu)`` (J) of each row of ``x``."""
    n = x.shape[0]
    out = np.empty(n)
    for i in range(n):
        qa = x[i, 0]
        qu = x[i, 1]
        dqa = x[i, 2]
        dqu = x[i, 3]
        m11, m12, m22, _ = _mass_matrix(qu, p)
        kinetic = 0.5 * (m11 * dqa * dqa + 2.0 * m12 * dqa * dqu + m22 * dqu * dqu)
        out[i] = kinetic + p[3] * math.sin(qa) + p[4] * math.sin(qa + qu)
    return out


def substeps_for(p: np.ndarray, control_dt: float, sim_dt: float, max_h_lambda: float = 2.0) -> int:
    """Number of equal RK4 substeps per control period: at least ``control_dt / sim_dt``, more when
    the friction is stiff enough that ``h * stiffness_bound(p)`` would exceed ``max_h_lambda``."""
    n = math.ceil(control_dt / sim_dt - 1e-9)
    lam = stiffness_bound(np.asarray(p, dtype=np.float64))
    if lam > 0.0:
        n = max(n, math.ceil(control_dt * lam / max_h_lambda - 1e-9))
    return int(n)
