"""The one compiled implementation of the pendubot's dynamics, eq. (3) with friction eq. (7).

Everything that needs the physics calls into this module: the single env, the batched env, the
controllers' nominal model and the benchmarks. Nothing else writes ``M``, ``C`` or ``G``.

Conventions
-----------
* State ``x = (qa, qu, dqa, dqu)`` (rad, rad/s), paper coordinates: ``qa`` from the horizontal,
  ``qu`` relative to link 1. Angles are not wrapped.
* Model vector ``p`` (float64, shape ``(NP,) = (21,)``): ``p[0:5] = th1..th5``, ``p[5:11]`` the
  actuated joint's friction ``g1..g6``, ``p[11:17]`` the unactuated joint's, ``p[17:20]`` the
  motor rotors' constant additions to the mass matrix ``(dM11, dM12, dM22)``
  (:attr:`pendubot_gym.dynamics.params.PendubotParams.rotor`; zero without rotors), ``p[20]`` the
  Coulomb form of both joints' friction: :data:`COULOMB_TANH` (0, eq. (7) as written) or
  :data:`COULOMB_ATAN` (1, the term ``g4 tanh(g5 v)`` becomes ``g4 atan(g5 v)``: RealAIGym's
  ``b v + cf atan(100 v)`` is ``(0, 0, 0, cf, 100, b)`` exactly). A batch of models is ``(N, 21)``.
* Joint torques ``ua`` (actuated: motor plus external) and ``uu`` (unactuated: external only),
  N m, held constant over an integration call.

Equations: ``M(q) ddq + C(q, dq) dq + G(q) + f(dq) = (ua, uu)``, ``f`` eq. (7) per joint (or its
``atan`` Coulomb form), with
``M = [[th1 + th2 + 2 th3 cos qu + dM11, th2 + th3 cos qu + dM12], [th2 + th3 cos qu + dM12, th2 + dM22]]``,
``C dq = (-th3 sin qu (2 dqa dqu + dqu^2), th3 sin qu dqa^2)``,
``G = (th4 cos qa + th5 cos(qa + qu), th5 cos(qa + qu))``.

Speed
-----
The batch integrator keeps the rows in columns (structure of arrays) and evaluates one RK4 stage
of all rows in a loop the compiler turns into SIMD code (4 or 8 rows per instruction with AVX2 or
AVX-512). A vectorised loop cannot call libm, so the sine, cosine, ``tanh`` and ``atan`` here are
this module's own branch-free series (:func:`sincos`, :func:`tanh`, :func:`atan`, within 2 ulp of
the correctly rounded values). The scalar :func:`integrate` (the single env) evaluates the same stage function
in the same order, so a sub-env of the batched env steps bit for bit like a single env.

The rotor terms enter every formula as additions that are exact zeros when the rotors are
absent (``x + 0.0 == x``), so a model without rotors gets the numbers of the rotor-free formulas,
bit for bit (tested against recorded numbers), without a separate compiled loop. The Coulomb form
is a literal flag of the compiled loops, like the elbow-friction flag: rows of the ``tanh`` form
run the code they ran before the ``atan`` form existed, rows of both forms can share a batch.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = [
    "NP",
    "STATUS_OK",
    "STATUS_NONFINITE",
    "STATUS_VELOCITY_LIMIT",
    "COULOMB_TANH",
    "COULOMB_ATAN",
    "COULOMB_FORMS",
    "model_vector",
    "sincos",
    "tanh",
    "atan",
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
    "inverse_dynamics_batch",
]

NP = 21
#: ``p[20]``: the Coulomb term of eq. (7), ``g4 tanh(g5 v)``.
COULOMB_TANH = 0.0
#: ``p[20]``: the Coulomb term ``g4 atan(g5 v)`` (RealAIGym's law, ``g4 = cf``, ``g5 = 100``).
COULOMB_ATAN = 1.0
#: The Coulomb forms by name (the env's and the model file's ``coulomb``).
COULOMB_FORMS = {"tanh": COULOMB_TANH, "atan": COULOMB_ATAN}
STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_VELOCITY_LIMIT = 2

# error_model="numpy": a float division by zero gives inf/NaN (caught by the status check) instead
# of raising, whose branch would keep the row loops from vectorising.
_jit = nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy")
# Inlined into the caller's IR: a row loop must contain no calls. Only leaf functions and the one
# stage function are inlined, each at one place per caller, which keeps compile time to seconds.
_inline = nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy", inline="always")

# pi/2 in three parts (33 + 33 + 53 bits): k * part is exact for |k| < 2^20 (|x| < 1.6e6 rad).
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624879595063154e-21
_TWO_OVER_PI = 0.63661977236758134308
# ln 2 in two parts; k * _LN2_HI is exact for the |k| <= 58 used here.
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00
# atan: Cephes' rational approximation on |r| <= 0.66 after reduction by pi/4 or pi/2
_ATAN_P = (-8.750608600031904122785e-01, -1.615753718733365076637e01, -7.500855792314704667340e01,
           -1.228866684490136173410e02, -6.485021904942025371773e01)
_ATAN_Q = (2.485846490142306297962e01, 1.650270098316988542046e02, 4.328810604912902668951e02,
           4.853903996359136964868e02, 1.945506571482613964425e02)
_ATAN_MOREBITS = 6.123233995736765886130e-17  # pi/2 - fl(pi/2)
_TAN_3PI_8 = 2.41421356237309504880


def model_vector(theta: np.ndarray, friction: np.ndarray, rotor: np.ndarray | None = None,
                 coulomb: str = "tanh") -> np.ndarray:
    """Pack lumped parameters ``(5,)``, friction ``(2, 6)``, the rotor terms ``(3,)``
    (``PendubotParams.rotor``; default none) and the Coulomb form (a name of
    :data:`COULOMB_FORMS`) into the kernel's ``(21,)`` vector."""
    if coulomb not in COULOMB_FORMS:
        raise ValueError(f"coulomb must be one of {sorted(COULOMB_FORMS)}, got {coulomb!r}")
    p = np.empty(NP, dtype=np.float64)
    p[0:5] = theta
    p[5:17] = np.asarray(friction, dtype=np.float64).reshape(12)
    p[17:20] = 0.0 if rotor is None else np.asarray(rotor, dtype=np.float64).reshape(3)
    p[20] = COULOMB_FORMS[coulomb]
    return p


# -- elementary functions ---------------------------------------------------------------------------


@_inline
def sincos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)``, ``x`` in rad, ``|x| < 1.6e6``: reduction by pi/2 in three parts, the
    Taylor series to ``r^15`` / ``r^16`` on ``|r| <= pi/4`` (truncation below 1e-16 relative),
    the quadrant applied by exact 0/1 blends. Within 1 ulp of the correctly rounded values."""
    k = math.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    s = r + r * z * (-1.0 / 6.0 + z * (1.0 / 120.0 + z * (-1.0 / 5040.0 + z * (1.0 / 362880.0 + z * (
        -1.0 / 39916800.0 + z * (1.0 / 6227020800.0 + z * (-1.0 / 1307674368000.0)))))))
    c = 1.0 - 0.5 * z + z * z * (1.0 / 24.0 + z * (-1.0 / 720.0 + z * (1.0 / 40320.0 + z * (
        -1.0 / 3628800.0 + z * (1.0 / 479001600.0 + z * (-1.0 / 87178291200.0 + z * (1.0 / 20922789888000.0)))))))
    # quadrant k mod 4 = 2 hi + odd (as 0.0 / 1.0): products with exact zeros and ones, no branches
    half = math.floor(k * 0.5)
    odd = k - 2.0 * half
    hi = half - 2.0 * math.floor(half * 0.5)
    even = 1.0 - odd
    sn = (1.0 - 2.0 * hi) * (s * even + c * odd)
    cs = (1.0 - 2.0 * (hi + odd - 2.0 * hi * odd)) * (c * even + s * odd)
    return sn, cs


@intrinsic
def _pow2(typingctx, k):
    """``2.0 ** k`` for an integer ``k`` in [-1022, 1023]: ``k + 1023`` written into the exponent
    bits (exact, and a plain integer op that vectorises, unlike ``ldexp``)."""
    if not isinstance(k, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        v = context.cast(builder, args[0], signature.args[0], types.int64)
        bits = builder.shl(builder.add(v, ir.Constant(ir.IntType(64), 1023)), ir.Constant(ir.IntType(64), 52))
        return builder.bitcast(bits, ir.DoubleType())

    return types.float64(k), codegen


@_inline
def tanh(x: float) -> float:
    """``tanh x`` as ``-e / (2 + e)`` with ``e = expm1(-2|x|)`` and the sign of ``x`` (exactly odd).

    ``expm1(y) = 2^k expm1(r) + (2^k - 1)`` with ``y = k ln2 + r``, ``|r| <= ln2 / 2`` and the
    Taylor series of ``expm1(r)`` to ``r^13``. Exactly ``+-1`` for ``|x| >= 20`` (libm's saturates
    from 19.06); within 2 ulp of the correctly rounded value elsewhere.
    """
    y = max(-2.0 * abs(x), -40.0)
    k = math.floor(y * _INV_LN2 + 0.5)  # -58..0
    r = (y - k * _LN2_HI) - k * _LN2_LO
    em = r * (1.0 + r * (1.0 / 2.0 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (
        1.0 / 5040.0 + r * (1.0 / 40320.0 + r * (1.0 / 362880.0 + r * (1.0 / 3628800.0 + r * (1.0 / 39916800.0 + r * (
            1.0 / 479001600.0 + r * (1.0 / 6227020800.0)))))))))))))
    pw = _pow2(k)
    e = pw * em + (pw - 1.0)
    # at |x| >= 20, y = -40 and e rounds to -1: the quotient is exactly 1, no select needed
    return math.copysign(-e / (2.0 + e), x)


@_inline
def atan(x: float) -> float:
    """``atan x`` (rad) branch-free: ``|x|`` reduced to ``|r| <= 0.66`` by ``atan a = pi/4 +
    atan((a - 1) / (a + 1))`` (``0.66 < a <= tan(3 pi / 8)``) or ``pi/2 + atan(-1 / a)`` (above),
    Cephes' rational function of ``r^2`` on the rest, the reduction picked by selects; the sign of
    ``x`` (exactly odd). Within 1 ulp of the correctly rounded value (numpy's ``arctan`` on 3.2M
    points from 1e-12 to 1e12: at most 1 ulp apart, equal on 95 %)."""
    a = abs(x)
    big = a > _TAN_3PI_8
    mid = a > 0.66
    num = -1.0 if big else (a - 1.0 if mid else a)
    den = a if big else (a + 1.0 if mid else 1.0)
    base = 0.5 * math.pi if big else (0.25 * math.pi if mid else 0.0)
    extra = _ATAN_MOREBITS if big else (0.5 * _ATAN_MOREBITS if mid else 0.0)
    r = num / den
    z = r * r
    pz = (((_ATAN_P[0] * z + _ATAN_P[1]) * z + _ATAN_P[2]) * z + _ATAN_P[3]) * z + _ATAN_P[4]
    qz = ((((z + _ATAN_Q[0]) * z + _ATAN_Q[1]) * z + _ATAN_Q[2]) * z + _ATAN_Q[3]) * z + _ATAN_Q[4]
    return math.copysign(base + ((r * (z * pz / qz) + r) + extra), x)


# -- the model: one stage function ------------------------------------------------------------------


@_inline
def _friction(v, g1, g2, g3, g4, g5, g6, share, arctan):
    """Eq. (7), or with ``arctan`` (a literal) its Coulomb term as ``g4 atan(g5 v)``; ``share``
    (a literal, ``tanh`` form only): ``g5 == g2``, so ``tanh(g5 v)`` is ``tanh(g2 v)``."""
    t2 = tanh(g2 * v)
    if arctan:
        t5 = atan(g5 * v)
    else:
        t5 = t2 if share else tanh(g5 * v)
    return g1 * (t2 - tanh(g3 * v)) + g4 * t5 + g6 * v


@_inline
def _mass(cu, th1, th2, th3, r11, r12, r22):
    """``(m11, m12, m22, 1 / det M)`` at ``cos qu = cu`` with the rotor terms ``r11, r12, r22``.

    ``det M = th1 th2 - th3^2 cu^2`` plus the rotors' part, written so that it is an exact zero
    (and every ``+ r`` an exact no-op) without rotors: the rotor-free numbers are unchanged."""
    m12 = th2 + th3 * cu + r12
    m11 = th1 + th2 + 2.0 * th3 * cu + r11
    m22 = th2 + r22
    det_r = r11 * m22 + r22 * (th1 + th2) - r12 * (2.0 * th2 + r12) + 2.0 * th3 * cu * (r22 - r12)
    return m11, m12, m22, 1.0 / ((th1 * th2 - th3 * th3 * cu * cu) + det_r)


@_inline
def _accel(qa, qu, dqa, dqu, ua, uu, th1, th2, th3, th4, th5,
           a1, a2, a3, a4, a5, a6, u1, u2, u3, u4, u5, u6, r11, r12, r22, elbow, share, arctan):
    """``(ddqa, ddqu)`` (rad/s^2) from the state, torques, ``th1..th5``, both joints' friction
    and the rotor terms.

    ``elbow``, ``share`` and ``arctan`` are literals chosen for a whole batch: ``elbow=False`` (no
    unactuated friction) drops a term that is ``+-0``, ``share`` reuses an equal ``tanh``; every
    choice valid for a row gives that row the same numbers. ``arctan``: the Coulomb form of the
    rows (``p[20]``), part of the model.
    """
    su, cu = sincos(qu)
    sa, ca = sincos(qa)
    m11, m12, m22, inv_xi = _mass(cu, th1, th2, th3, r11, r12, r22)
    g12 = th5 * (ca * cu - sa * su)  # th5 cos(qa + qu)
    ha = -th3 * su * (2.0 * dqa * dqu + dqu * dqu) + th4 * ca + g12
    hu = th3 * su * dqa * dqa + g12
    ra = ua - ha - _friction(dqa, a1, a2, a3, a4, a5, a6, share, arctan)
    ru = uu - hu
    if elbow:
        ru = ru - _friction(dqu, u1, u2, u3, u4, u5, u6, share, arctan)
    return (m22 * ra - m12 * ru) * inv_xi, (m11 * ru - m12 * ra) * inv_xi


@_inline
def _accel_p(qa, qu, dqa, dqu, ua, uu, p, elbow, share, arctan):
    """:func:`_accel` with the parameters from a model vector ``p`` ``(21,)``."""
    return _accel(qa, qu, dqa, dqu, ua, uu, p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10],
                  p[11], p[12], p[13], p[14], p[15], p[16], p[17], p[18], p[19], elbow, share, arctan)


# RK4 as four stages: stage s evaluates the accelerations at its input, adds w_s times the slopes
# to the sums, and forms the next input x + c_s h slope (c = 1/2, 1/2, 1); the last stage ends with
# x + h/6 sum. The scalar and the batched integrators both follow this order.
_W = (1.0, 2.0, 2.0, 1.0)
_C = (0.5, 0.5, 1.0, 0.0)


@_inline
def _rk4_p(qa, qu, dqa, dqu, ua, uu, p, h, elbow, share, arctan):
    """One classical RK4 step of length ``h`` (s) with the torques held, in the stage order."""
    sqa, squ, sva, svu = qa, qu, dqa, dqu
    k0 = 0.0
    k1 = 0.0
    k2 = 0.0
    k3 = 0.0
    for s in range(4):
        a, b = _accel_p(sqa, squ, sva, svu, ua, uu, p, elbow, share, arctan)
        w = _W[s]
        k0 = k0 + w * sva
        k1 = k1 + w * svu
        k2 = k2 + w * a
        k3 = k3 + w * b
        ch = _C[s] * h
        sqa = qa + ch * sva
        squ = qu + ch * svu
        sva = dqa + ch * a
        svu = dqu + ch * b
    s6 = h / 6.0
    return qa + s6 * k0, qu + s6 * k1, dqa + s6 * k2, dqu + s6 * k3


@_inline
def _row_flags(p: np.ndarray, r: int) -> tuple[bool, bool, bool]:
    """``(elbow, share, arctan)`` of row ``r`` of models ``p`` ``(N, 21)``: the unactuated joint
    has friction; ``g5 == g2`` on both joints and the ``tanh`` form; the ``atan`` form."""
    elbow = False
    for j in range(11, 17):
        if p[r, j] != 0.0:
            elbow = True
    arctan = p[r, 20] != COULOMB_TANH
    return elbow, p[r, 9] == p[r, 6] and p[r, 15] == p[r, 12] and not arctan, arctan


@_inline
def _flags(p: np.ndarray, rows: np.ndarray) -> tuple[bool, bool, bool]:
    """``(elbow, share, arctan)`` valid for all the rows ``rows`` of models ``p`` ``(N, 21)``
    (rows of one Coulomb form: :func:`_plan` never mixes them in a block)."""
    elbow = False
    share = True
    arctan = False
    for i in range(rows.size):
        e, s, a = _row_flags(p, rows[i])
        elbow = elbow or e
        share = share and s
        arctan = arctan or a
    return elbow, share, arctan


@_jit
def friction_torque(v: float, p: np.ndarray, offset: int, coulomb: float = COULOMB_TANH) -> float:
    """Eq. (7) with coefficients ``p[offset:offset + 6]`` and the Coulomb form ``coulomb``
    (:data:`COULOMB_TANH` or :data:`COULOMB_ATAN`; a model vector's is ``p[20]``); ``v`` in
    rad/s, result in N m."""
    o = offset
    if coulomb != COULOMB_TANH:
        return _friction(v, p[o], p[o + 1], p[o + 2], p[o + 3], p[o + 4], p[o + 5], False, True)
    return _friction(v, p[o], p[o + 1], p[o + 2], p[o + 3], p[o + 4], p[o + 5], False, False)


@_jit
def accelerations(qa: float, qu: float, dqa: float, dqu: float, ua: float, uu: float, p: np.ndarray):
    """``(ddqa, ddqu) = M^-1 ((ua, uu) - C dq - G - f(dq))`` in rad/s^2."""
    if p[20] != COULOMB_TANH:
        return _accel_p(qa, qu, dqa, dqu, ua, uu, p, True, False, True)
    return _accel_p(qa, qu, dqa, dqu, ua, uu, p, True, False, False)


@_jit
def rk4_step(qa: float, qu: float, dqa: float, dqu: float, ua: float, uu: float, p: np.ndarray, h: float):
    """One classical RK4 step of length ``h`` (s) with the torques held; returns the new state."""
    if p[20] != COULOMB_TANH:
        return _rk4_p(qa, qu, dqa, dqu, ua, uu, p, h, True, False, True)
    return _rk4_p(qa, qu, dqa, dqu, ua, uu, p, h, True, False, False)


@_inline
def _status(qa, qu, dqa, dqu, v_max):
    if not (math.isfinite(qa) and math.isfinite(qu) and math.isfinite(dqa) and math.isfinite(dqu)):
        return STATUS_NONFINITE
    if abs(dqa) > v_max or abs(dqu) > v_max:
        return STATUS_VELOCITY_LIMIT
    return STATUS_OK


@_inline
def _integrate_p(x, ua, uu, p, h, n_substeps, v_max, elbow, share, arctan):
    qa = x[0]
    qu = x[1]
    dqa = x[2]
    dqu = x[3]
    for _ in range(n_substeps):
        qa, qu, dqa, dqu = _rk4_p(qa, qu, dqa, dqu, ua, uu, p, h, elbow, share, arctan)
    status = _status(qa, qu, dqa, dqu, v_max)
    if status == STATUS_OK:
        x[0] = qa
        x[1] = qu
        x[2] = dqa
        x[3] = dqu
    return status


@_jit
def integrate(x: np.ndarray, ua: float, uu: float, p: np.ndarray, h: float, n_substeps: int, v_max: float) -> int:
    """Advance ``x`` (``(4,)``, in place) by ``n_substeps`` RK4 steps of ``h`` with torques held.

    Returns :data:`STATUS_OK`, or :data:`STATUS_NONFINITE` / :data:`STATUS_VELOCITY_LIMIT` when the
    result is not finite or a speed exceeds ``v_max`` (rad/s); then ``x`` is left unchanged.
    """
    elbow, share, arctan = _row_flags(p.reshape((1, NP)), 0)
    if arctan:
        if elbow:
            return _integrate_p(x, ua, uu, p, h, n_substeps, v_max, True, False, True)
        return _integrate_p(x, ua, uu, p, h, n_substeps, v_max, False, False, True)
    if share:
        if elbow:
            return _integrate_p(x, ua, uu, p, h, n_substeps, v_max, True, True, False)
        return _integrate_p(x, ua, uu, p, h, n_substeps, v_max, False, True, False)
    if elbow:
        return _integrate_p(x, ua, uu, p, h, n_substeps, v_max, True, False, False)
    return _integrate_p(x, ua, uu, p, h, n_substeps, v_max, False, False, False)


# -- the batch: columns, one vectorised loop per stage ----------------------------------------------


@_inline
def _stage_rows(m, S, P, ua, uu, A, elbow, share, arctan):
    """Accelerations ``A`` ``(2m,)`` of the stage inputs ``S`` ``(4m,)`` for ``m`` rows; ``P``
    ``(21m,)``: parameter ``j`` of row ``i`` at ``j m + i``. The loop the compiler vectorises."""
    for i in range(m):
        A[i], A[m + i] = _accel(
            S[i], S[m + i], S[2 * m + i], S[3 * m + i], ua[i], uu[i],
            P[i], P[m + i], P[2 * m + i], P[3 * m + i], P[4 * m + i],
            P[5 * m + i], P[6 * m + i], P[7 * m + i], P[8 * m + i], P[9 * m + i], P[10 * m + i],
            P[11 * m + i], P[12 * m + i], P[13 * m + i], P[14 * m + i], P[15 * m + i], P[16 * m + i],
            P[17 * m + i], P[18 * m + i], P[19 * m + i], elbow, share, arctan,
        )


@_inline
def _stage_rows_flags(m, S, P, ua, uu, A, elbow, share, arctan):
    # one compiled loop per flag combination (literal flags fold the branches away); the atan
    # form never shares a tanh
    if arctan:
        if elbow:
            _stage_rows(m, S, P, ua, uu, A, True, False, True)
        else:
            _stage_rows(m, S, P, ua, uu, A, False, False, True)
    elif elbow:
        if share:
            _stage_rows(m, S, P, ua, uu, A, True, True, False)
        else:
            _stage_rows(m, S, P, ua, uu, A, True, False, False)
    elif share:
        _stage_rows(m, S, P, ua, uu, A, False, True, False)
    else:
        _stage_rows(m, S, P, ua, uu, A, False, False, False)


@_inline
def _combine_rows(m, s, X, S, K, A, h, n_substeps, k):
    """After stage ``s`` of substep ``k``: add the slopes to the sums ``K`` and form the next stage
    input ``S``, or (last stage) the new state ``X`` for the rows that take substep ``k``."""
    w = _W[s]
    c = _C[s]
    if s < 3:
        for i in range(m):
            va = S[2 * m + i]
            vu = S[3 * m + i]
            a = A[i]
            b = A[m + i]
            K[i] = K[i] + w * va
            K[m + i] = K[m + i] + w * vu
            K[2 * m + i] = K[2 * m + i] + w * a
            K[3 * m + i] = K[3 * m + i] + w * b
            ch = c * h[i]
            S[i] = X[i] + ch * va
            S[m + i] = X[m + i] + ch * vu
            S[2 * m + i] = X[2 * m + i] + ch * a
            S[3 * m + i] = X[3 * m + i] + ch * b
    else:
        for i in range(m):
            s6 = h[i] / 6.0
            on = k < n_substeps[i]
            x0 = X[i]
            x1 = X[m + i]
            x2 = X[2 * m + i]
            x3 = X[3 * m + i]
            n0 = x0 + s6 * (K[i] + w * S[2 * m + i])
            n1 = x1 + s6 * (K[m + i] + w * S[3 * m + i])
            n2 = x2 + s6 * (K[2 * m + i] + w * A[i])
            n3 = x3 + s6 * (K[3 * m + i] + w * A[m + i])
            n0 = n0 if on else x0
            n1 = n1 if on else x1
            n2 = n2 if on else x2
            n3 = n3 if on else x3
            X[i] = n0
            X[m + i] = n1
            X[2 * m + i] = n2
            X[3 * m + i] = n3
            S[i] = n0
            S[m + i] = n1
            S[2 * m + i] = n2
            S[3 * m + i] = n3
            K[i] = 0.0
            K[m + i] = 0.0
            K[2 * m + i] = 0.0
            K[3 * m + i] = 0.0


@_jit
def _integrate_rows(x, ua, uu, p, h, n_substeps, v_max, status, rows):
    """The rows ``rows`` (indices) of :func:`integrate_batch` in columns of their own; a row with
    fewer substeps than the most in ``rows`` keeps its state (by a select) meanwhile."""
    m = rows.size
    if m == 0:
        return
    X = np.empty(4 * m)
    P = np.empty(NP * m)
    a_u = np.empty(m)
    u_u = np.empty(m)
    h_r = np.empty(m)
    n_r = np.empty(m, dtype=np.int64)
    n_max = 0
    for i in range(m):
        r = rows[i]
        for j in range(4):
            X[j * m + i] = x[r, j]
        for j in range(NP):
            P[j * m + i] = p[r, j]
        a_u[i] = ua[r]
        u_u[i] = uu[r]
        h_r[i] = h[r]
        n_r[i] = n_substeps[r]
        n_max = max(n_max, n_substeps[r])
    S = X.copy()
    K = np.zeros(4 * m)
    A = np.empty(2 * m)
    elbow, share, arctan = _flags(p, rows)
    for k in range(n_max):
        for s in range(4):
            _stage_rows_flags(m, S, P, a_u, u_u, A, elbow, share, arctan)
            _combine_rows(m, s, X, S, K, A, h_r, n_r, k)
    for i in range(m):
        r = rows[i]
        st = _status(X[i], X[m + i], X[2 * m + i], X[3 * m + i], v_max)
        status[r] = st
        if st == STATUS_OK:
            for j in range(4):
                x[r, j] = X[j * m + i]


@_jit
def _plan(p: np.ndarray, n_substeps: np.ndarray, max_block: int):
    """Rows ordered by (Coulomb form, elbow friction, ``g5 == g2``, substeps) and cut into blocks of equal flags
    and at most ``max_block`` rows: ``(order, bounds)``, block ``b`` being the rows
    ``order[bounds[b]:bounds[b + 1]]``. Rows without elbow friction do not pay for its terms, and
    a block ends where the substeps change once it has 32 rows, so that few rows wait (masked)
    for another's substeps while blocks stay wide enough for SIMD. The order within a block does
    not matter: rows are independent."""
    n = p.shape[0]
    key = np.empty(n, dtype=np.int64)
    for i in range(n):
        elbow, share, arctan = _row_flags(p, i)
        key[i] = (4 * arctan + 2 * elbow + share) * (1 << 40) + n_substeps[i]
    order = np.argsort(key)
    bounds = np.empty(n + 1, dtype=np.int64)
    n_blocks = 0
    bounds[0] = 0
    for i in range(1, n + 1):
        size = i - bounds[n_blocks]
        if i == n or key[order[i]] >> 40 != key[order[i - 1]] >> 40 or size >= max_block or (
                size >= 32 and key[order[i]] != key[order[i - 1]]):
            n_blocks += 1
            bounds[n_blocks] = i
    return order, bounds[: n_blocks + 1]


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
    ``p`` ``(N, 21)``; ``status`` ``(N,)`` int receives each row's status. The same numbers as
    :func:`integrate` row by row, bit for bit (rows are integrated in groups, see :func:`_plan`)."""
    order, bounds = _plan(p, n_substeps, x.shape[0])
    for b in range(bounds.size - 1):
        _integrate_rows(x, ua, uu, p, h, n_substeps, v_max, status, order[bounds[b]:bounds[b + 1]])


@nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy", parallel=True)
def _integrate_lanes(x, ua, uu, p, h, n_substeps, v_max, status, n_lanes):
    order, bounds = _plan(p, n_substeps, max(64, x.shape[0] // (2 * n_lanes)))
    n_blocks = bounds.size - 1
    # lane t takes blocks t, t + n_lanes, ...: neighbouring blocks cost about the same (sorted
    # by substeps), so the lanes get about equal work
    for t in nb.prange(n_lanes):
        for b in range(t, n_blocks, n_lanes):
            _integrate_rows(x, ua, uu, p, h, n_substeps, v_max, status, order[bounds[b]:bounds[b + 1]])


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
    """:func:`integrate_batch` with the row blocks shared out over numba's threads, one lane of
    blocks per thread; each block is vectorised as in the serial loop, so the results are the
    same bit for bit."""
    _integrate_lanes(x, ua, uu, p, h, n_substeps, v_max, status, nb.get_num_threads())


@_jit
def stiffness_bound(p: np.ndarray) -> float:
    """Upper bound (1/s) on the friction's eigenvalue magnitude ``|eig(M^-1 df/d(dq))|``.

    The eigenvalues of ``M^-1 diag(fa', fu')`` are real and non-negative and sum to its trace
    ``(M22 fa' + M11 fu') / det M``; ``M11`` is largest at ``qu = 0`` and ``det M`` (concave in
    ``cos qu``) smallest at ``cos qu = +-1`` (both at ``qu = 0`` without rotors), and with
    ``f' <= g1 g2 + g4 g5 + g6`` (either Coulomb form: ``tanh'`` and ``atan'`` are at most 1)
    this bounds them all. Explicit RK4 stays stable on a decaying mode while ``h * lambda`` is
    below about 2.78.
    """
    r11, r12, r22 = p[17], p[18], p[19]
    m11 = p[0] + p[1] + 2.0 * p[2] + r11
    m22 = p[1] + r22
    # det M at cos qu = +-1 is base + rot +- cross; all rotor parts are exact zeros without rotors
    rot = r11 * m22 + r22 * (p[0] + p[1]) - r12 * (2.0 * p[1] + r12)
    cross = 2.0 * p[2] * (r22 - r12)
    xi = p[0] * p[1] - p[2] * p[2] + rot - abs(cross)
    slope_a = p[5] * p[6] + p[8] * p[9] + p[10]
    slope_u = p[11] * p[12] + p[14] * p[15] + p[16]
    return (m22 * slope_a + m11 * slope_u) / xi


@_jit
def rhs(x: np.ndarray, ua: float, uu: float, p: np.ndarray) -> np.ndarray:
    """State derivative ``dx/dt`` ``(4,)`` for tests, Jacobians and reference integrators."""
    ddqa, ddqu = accelerations(x[0], x[1], x[2], x[3], ua, uu, p)
    return np.array([x[2], x[3], ddqa, ddqu])


@_jit
def _model_terms_columns(xc, p, out):
    n = xc.shape[0] // 4
    th1 = p[0]
    th2 = p[1]
    th3 = p[2]
    th4 = p[3]
    th5 = p[4]
    r11, r12, r22 = p[17], p[18], p[19]
    for i in range(n):
        # the frictionless accelerations at zero torque, and their change per N m of ua
        fa, fu = _accel(xc[i], xc[n + i], xc[2 * n + i], xc[3 * n + i], 0.0, 0.0, th1, th2, th3, th4, th5,
                        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, r11, r12, r22, False, True, False)
        su, cu = sincos(xc[n + i])
        m11, m12, m22, inv_xi = _mass(cu, th1, th2, th3, r11, r12, r22)
        out[i] = fa
        out[n + i] = m22 * inv_xi
        out[2 * n + i] = fu
        out[3 * n + i] = -m12 * inv_xi


def model_terms_batch(x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Frictionless affine form ``ddqa = Fa + Ga tau``, ``ddqu = Fu + Gu tau`` for each row.

    ``x`` ``(N, 4)``, ``p`` ``(21,)`` (one nominal model; friction entries ignored, rotor terms
    used). Returns ``(N, 4)`` with columns ``Fa, Ga, Fu, Gu`` (rad/s^2, rad/(s^2 N m)); a view of
    column-major storage, so that each column is contiguous. These are the terms the controllers
    of section III use; ``Ga = M22 / det M > 0`` (``th2 / Xi`` without rotors), ``Gu = -M12 / det M``.
    """
    x = np.asarray(x, dtype=np.float64)
    out = np.empty(4 * x.shape[0])
    _model_terms_columns(np.ascontiguousarray(x.T).reshape(-1), np.asarray(p, dtype=np.float64), out)
    return out.reshape(4, x.shape[0]).T


@_jit
def _energy_columns(xc, p, out):
    n = out.size
    for i in range(n):
        dqa = xc[2 * n + i]
        dqu = xc[3 * n + i]
        sa, ca = sincos(xc[i])
        su, cu = sincos(xc[n + i])
        m11, m12, m22, _ = _mass(cu, p[0], p[1], p[2], p[17], p[18], p[19])
        kinetic = 0.5 * (m11 * dqa * dqa + 2.0 * m12 * dqa * dqu + m22 * dqu * dqu)
        out[i] = kinetic + p[3] * sa + p[4] * (sa * cu + ca * su)


def energy_batch(x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Total energy ``E = 1/2 dq^T M dq + th4 sin qa + th5 sin(qa + qu)`` (J, rotors' kinetic energy
    included) of each row of ``x`` ``(N, 4)``."""
    x = np.asarray(x, dtype=np.float64)
    out = np.empty(x.shape[0])
    _energy_columns(np.ascontiguousarray(x.T).reshape(-1), np.asarray(p, dtype=np.float64), out)
    return out


@_jit
def _inverse_dynamics_rows(x, ddq, p, out):
    for i in range(x.shape[0]):
        # M (ddq - ddq at zero torque): the torques that give the accelerations ddq
        if p[20] != COULOMB_TANH:
            a0, b0 = _accel_p(x[i, 0], x[i, 1], x[i, 2], x[i, 3], 0.0, 0.0, p, True, False, True)
        else:
            a0, b0 = _accel_p(x[i, 0], x[i, 1], x[i, 2], x[i, 3], 0.0, 0.0, p, True, False, False)
        su, cu = sincos(x[i, 1])
        m11, m12, m22, _ = _mass(cu, p[0], p[1], p[2], p[17], p[18], p[19])
        da = ddq[i, 0] - a0
        du = ddq[i, 1] - b0
        out[i, 0] = m11 * da + m12 * du
        out[i, 1] = m12 * da + m22 * du


def inverse_dynamics_batch(x: np.ndarray, ddq: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Joint torques ``(N, 2)`` (N m) that give accelerations ``ddq`` ``(N, 2)`` at states ``x``
    ``(N, 4)`` in the model ``p`` ``(21,)``, friction included: ``M(q) ddq + C dq + G + f(dq)``,
    written as ``M (ddq - ddq_0)`` with ``ddq_0`` the accelerations at zero torque."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    ddq = np.ascontiguousarray(ddq, dtype=np.float64)
    out = np.empty((x.shape[0], 2))
    _inverse_dynamics_rows(x, ddq, np.asarray(p, dtype=np.float64), out)
    return out


#: Most RK4 substeps per control step :func:`substeps_for` gives (the single env then spends about
#: 2.5 ms per step in the kernel); the envs refuse settings that need more (a tiny ``sim_dt``,
#: friction this stiff or inertias this small): shorten ``control_dt`` or soften the friction.
MAX_SUBSTEPS = 10_000


def substeps_for(
    p: np.ndarray, control_dt: float, sim_dt: float, max_h_lambda: float = 2.0, limit: int | None = None
) -> int:
    """Number of equal RK4 substeps per control period: at least ``control_dt / sim_dt``, more when
    the friction is stiff enough that ``h * stiffness_bound(p)`` would exceed ``max_h_lambda``.

    Raises ``ValueError`` when more than ``limit`` substeps would be needed (``None``: no limit;
    the envs pass :data:`MAX_SUBSTEPS`) or their number is not finite.
    """
    base = control_dt / sim_dt - 1e-9
    lam = stiffness_bound(np.asarray(p, dtype=np.float64))
    stiff = control_dt * lam / max_h_lambda - 1e-9 if lam > 0.0 else -math.inf
    need = max(base, stiff)
    if not (math.isfinite(need) and (limit is None or need <= limit)):
        raise ValueError(
            f"too many RK4 substeps per control step: control_dt / sim_dt = {control_dt / sim_dt:.4g}, and the "
            f"friction's stiffness bound {lam:.4g} 1/s asks for {control_dt * max(lam, 0.0) / max_h_lambda:.4g}; "
            f"the limit is {'a finite number' if limit is None else limit}"
        )
    n = math.ceil(base)
    if lam > 0.0:
        n = max(n, math.ceil(stiff))
    return int(n)
