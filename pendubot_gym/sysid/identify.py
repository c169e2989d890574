"""Identify a pendubot (rigid body, rotors, friction eq. (7) on both joints, actuation delay) from recordings.

The method, in order:

1. **Derivatives**: each recording on a uniform grid, angles and torques through one zero-phase
   Butterworth filter, velocities and accelerations by central differences
   (:mod:`pendubot_gym.sysid.derivatives`).
2. **Inverse dynamics, linear least squares.** The equations of motion are linear in five
   base parameters of the rigid body with rotors and in the linear friction coefficients::

       tau_a = M11 ddqa + M12 ddqu + m2lc2 [l1 (2c ddqa + c ddqu - s (2 dqa dqu + dqu^2)) + g c12]
               + th4 cos qa + f_a(dqa)
       tau_u = M12 ddqa + (M12 + dM22) ddqu + m2lc2 [l1 (c ddqa + s dqa^2) + g c12] + f_u(dqu)

   (``c, s = cos, sin qu``, ``c12 = cos(qa + qu)``; ``M11 = th1 + th2 + dM11_rotor`` and
   ``M12 = th2 + dM12_rotor`` are the constant parts of the mass matrix, ``dM22 = M22 - M12``
   the rotor's share that the paper's model has not, ``m2lc2`` carries ``th3 = l1 m2lc2`` and
   ``th5 = g m2lc2`` with the prior's ``l1`` and ``g``, ``th4 = (m1 lc1 + m2 l1) g``), and
   ``f_j(v) = g1 (tanh(g2 v) - tanh(g3 v)) + g4 tanh(g5 v) + g6 v`` is linear in ``g1, g4, g6``
   once ``g2, g3, g5`` are fixed. The rows of both joints are weighted by the inverse of each
   joint's residual RMS, and the fit is bounded (``scipy.optimize.lsq_linear``): positive
   inertias, ``dM22 >= 0``, non-negative friction.
3. **Outer search** of the nonlinear ones on grids: the Coulomb sharpness ``g5`` (log grid), a
   Stribeck hump or none (``g2 = g5``, ``g3 = ratio g5``), per joint by coordinate descent, and
   the **actuation delay** (the torque acting at ``t`` is the command of ``t - d``), two rounds.
   Without a refinement a hump needs a clear gain (``stribeck_min_gain``); with one, each joint
   keeps its best hump (``g1 > 0``) and the simulation error decides it, since the regression
   cannot see friction at a sticking joint (no speed, no regressor, any torque).
4. **Uncertainty** by a block bootstrap (blocks of ``block`` seconds of each recording, so that
   the filtered rows' correlation is kept inside blocks), and an **identifiability warning** for
   each parameter whose relative spread is large or whose contribution to the torque is tiny.
5. **Refinement** (optional): all parameters but the Stribeck ratios, started from step 2, by
   ``scipy.optimize.least_squares`` on the wrapped angle error of many windows replayed
   through the kernel (:mod:`pendubot_gym.sysid.replay`; the Jacobian's finite differences are
   one batched replay), robust ``soft_l1`` loss, the delay among the parameters. The windows
   start from the states a rollout evaluation starts from (``refine_state_cutoff``, as
   :mod:`pendubot_gym.sysid.evaluate`'s scoring), and the horizon grows by continuation
   (``refine_warmup``: 0.1 and 0.25 s windows first, each fit starting the next, then
   ``refine_horizon``): a long horizon's cost alone has more local minima.
6. **Physical parameters** (``PendubotParams``) from the base parameters with the prior's
   masses, lengths, ``g``, gear ratios and shoulder rotor inertia (not separable from the link
   inertia ``I1`` by any data): ``Ir2`` from ``dM22``, ``lc2 = m2lc2 / m2``, ``I2``, ``lc1``,
   ``I1``; a mass is moved within its feasible range when the prior's value gives a centre of
   mass off the link or a negative inertia. The rigid-body model is the same either way.

Everything here is a method, not a fit of particular files: the grids, filter and windows are
options (:class:`Options`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.optimize import least_squares, lsq_linear

from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.dynamics.friction import validate_coefficients
from pendubot_gym.dynamics.model_file import ModelFile
from pendubot_gym.dynamics.params import PendubotParams, resolve_params
from pendubot_gym.sysid.derivatives import Smoothed, smooth
from pendubot_gym.sysid.recordings import Recording
from pendubot_gym.sysid.replay import Plan, plan_windows, run, window_starts

__all__ = ["Options", "check_data", "FrictionShape", "Identified", "identify", "base_to_model_vector", "base_to_params",
           "BASE_NAMES", "LINEAR_NAMES"]

BASE_NAMES: tuple[str, ...] = ("M11", "M12", "dM22", "m2lc2", "th4")
LINEAR_NAMES: tuple[str, ...] = BASE_NAMES + ("g1_a", "g4_a", "g6_a", "g1_u", "g4_u", "g6_u")
_JOINT = ("a", "u")


@dataclass(frozen=True)
class FrictionShape:
    """The nonlinear part of eq. (7) on one joint: Coulomb sharpness ``g5`` (s/rad) and a
    Stribeck hump ``g2 = g5``, ``g3 = ratio g5`` (``ratio`` in (0, 1)), or none (``ratio=None``)."""

    g5: float
    ratio: float | None = None

    def columns(self, v: np.ndarray) -> np.ndarray:
        """Regressors ``(n, 3)`` of ``g1, g4, g6`` at speeds ``v`` (rad/s)."""
        coulomb = np.tanh(self.g5 * v)
        hump = np.zeros_like(v) if self.ratio is None else coulomb - np.tanh(self.ratio * self.g5 * v)
        return np.column_stack([hump, coulomb, v])

    def coefficients(self, g1: float, g4: float, g6: float) -> np.ndarray:
        """``g1..g6`` ``(6,)``."""
        if self.ratio is None or g1 == 0.0:
            return np.array([0.0, 0.0, 0.0, g4, self.g5, g6])
        return np.array([g1, self.g5, self.ratio * self.g5, g4, self.g5, g6])


@dataclass(frozen=True)
class Options:
    """Settings of :func:`identify` (units: s, Hz, s/rad)."""

    torque: str = "commanded"
    cutoff: float = 20.0
    parallel_cutoff: float | None = 8.0  # Hz: regressors and torques through one more filter (parallel filtering)
    filter_order: int = 4
    edge: float = 0.05
    delays: tuple[float, ...] | None = None  # default: 0..15 ms (commanded), -10..10 ms (measured), 0.5 ms steps
    g5_grid: tuple[float, ...] = tuple(float(v) for v in np.geomspace(3.0, 500.0, 12))
    stribeck_ratios: tuple[float | None, ...] = (None, 0.03, 0.1, 0.3)
    stribeck_min_gain: float = 0.01  # without refinement: a hump must lower the weighted squared residual this much
    elbow_rotor: bool | None = None  # None: when the prior has an elbow rotor (Ir2 > 0)
    fixed: tuple[str, ...] = ()  # base parameters (BASE_NAMES) taken from the prior, not fitted
    rounds: int = 2
    bootstrap: int = 200
    block: float = 0.5
    refine: bool = True
    refine_horizon: float = 0.5
    refine_warmup: tuple[float, ...] = (0.1, 0.25)  # s: those below refine_horizon refined first, each from the last
    refine_state_cutoff: float | None = 8.0  # Hz: the windows' start states (None: ``cutoff``'s)
    refine_stride: float = 0.2
    refine_every: int = 5  # samples between residuals
    refine_max_nfev: int = 20
    refine_ftol: float = 1e-4  # stop when the cost falls by less than this fraction in a step
    refine_f_scale: float = 0.05  # rad, soft_l1's scale
    g5_bounds: tuple[float, float] = (2.0, 500.0)
    hump_min_share: float = 0.1  # a refined hump peaking below this share of the Coulomb level is dropped
    sim_dt: float = 1e-3
    warn_relative_std: float = 0.3
    warn_contribution: float = 0.005
    seed: int = 0
    verbose: int = 0  # least_squares' verbosity in the refinement

    def delay_grid(self) -> np.ndarray:
        if self.delays is not None:
            return np.asarray(self.delays, dtype=np.float64)
        lo, hi = (0.0, 0.015) if self.torque == "commanded" else (-0.010, 0.010)
        return np.round(np.arange(lo, hi + 1e-12, 0.0005), 6)


@dataclass
class Identified:
    """The identified model (see :func:`identify`)."""

    params: PendubotParams
    friction: np.ndarray
    delay: float
    base: dict[str, float]
    std: dict[str, float]
    shapes: tuple[FrictionShape, FrictionShape]
    torque: str
    warnings: list[str]
    diagnostics: dict[str, Any] = field(default_factory=dict)

    def model(self, name: str = "identified") -> ModelFile:
        """As a :class:`ModelFile` (what ``gym.make(id, model=...)`` loads)."""
        meta = {"method": "pendubot_gym.sysid.identify", "torque_input": self.torque,
                "base_parameters": self.base, "base_std_bootstrap": self.std,
                "friction_shapes": [{"g5": s.g5, "stribeck_ratio": s.ratio} for s in self.shapes],
                "warnings": list(self.warnings), **self.diagnostics}
        # a negative delay (the recorded torque trails the acting one) is a lag of the input signal
        return ModelFile(self.params, self.friction, max(self.delay, 0.0), name, self.torque, meta,
                         max(-self.delay, 0.0))


# -- the regression ---------------------------------------------------------------------------------


class _Design:
    """Rows of the inverse-dynamics regression over a set of smoothed recordings: the fixed
    (rigid-body) columns, the speeds for the friction columns, the torques per delay."""

    def __init__(self, smoothed: Sequence[Smoothed], l1: float, g: float, elbow_rotor: bool, edge: float,
                 block: float, parallel_cutoff: float | None = None) -> None:
        self.smoothed = list(smoothed)
        self.parallel_cutoff = parallel_cutoff
        fa_all, fu_all, v_all, blocks, self.masks = [], [], [], [], []
        first_block = 0
        for s in self.smoothed:
            keep = (s.t >= s.t[0] + edge) & (s.t <= s.t[-1] - edge)
            self.masks.append(keep)
            (qa, qu), (dqa, dqu), (ddqa, ddqu) = s.q.T, s.dq.T, s.ddq.T
            c, s_, ca, c12 = np.cos(qu), np.sin(qu), np.cos(qa), np.cos(qa + qu)
            z = np.zeros_like(qa)
            fa = [ddqa, ddqu, z, l1 * (2 * c * ddqa + c * ddqu - s_ * (2 * dqa * dqu + dqu**2)) + g * c12, ca]
            fu = [z, ddqa + ddqu, ddqu, l1 * (c * ddqa + s_ * dqa**2) + g * c12, z]
            fa_all.append(self._pf(s, np.column_stack(fa))[keep])
            fu_all.append(self._pf(s, np.column_stack(fu))[keep])
            v_all.append(np.column_stack([dqa, dqu]))
            b = np.floor((s.t[keep] - s.t[0]) / block).astype(np.int64)
            blocks.append(first_block + b)
            first_block += int(b.max()) + 1
        self.Fa, self.Fu = np.vstack(fa_all), np.vstack(fu_all)
        self._v = v_all
        self.n = self.Fa.shape[0]
        self.blocks = np.concatenate(blocks)
        self.n_blocks = first_block
        self.base_names = list(BASE_NAMES)
        if not elbow_rotor:
            self.Fa, self.Fu = np.delete(self.Fa, 2, axis=1), np.delete(self.Fu, 2, axis=1)
            self.base_names.remove("dM22")
        self.names = self.base_names + [f"{g}_{j}" for j in _JOINT for g in ("g1", "g4", "g6")]
        self._friction_cache: dict[tuple[int, FrictionShape], np.ndarray] = {}

    def _pf(self, s: Smoothed, cols: np.ndarray) -> np.ndarray:
        """The parallel filter on regressor columns (identity without one)."""
        return cols if self.parallel_cutoff is None else s.filter(cols, self.parallel_cutoff)

    def friction(self, joint: int, shape: FrictionShape) -> np.ndarray:
        """Friction regressors ``(n, 3)`` of one joint (filtered like the torque)."""
        key = (joint, shape)
        if key not in self._friction_cache:
            self._friction_cache[key] = np.vstack([self._pf(s, shape.columns(v[:, joint]))[m]
                                                   for s, v, m in zip(self.smoothed, self._v, self.masks, strict=True)])
        return self._friction_cache[key]

    def torques(self, which: str, delay: float) -> tuple[np.ndarray, np.ndarray]:
        y = np.vstack([s.torque(which, delay, self.parallel_cutoff)[m]
                       for s, m in zip(self.smoothed, self.masks, strict=True)])
        return y[:, 0], y[:, 1]

    def matrix(self, shapes: Sequence[FrictionShape]) -> tuple[np.ndarray, np.ndarray]:
        """Full regressor blocks ``(A_a, A_u)``, each ``(n, k)``."""
        ca, cu = self.friction(0, shapes[0]), self.friction(1, shapes[1])
        z = np.zeros_like(ca)
        return np.hstack([self.Fa, ca, z]), np.hstack([self.Fu, z, cu])


def _lower_bounds(names: Sequence[str]) -> np.ndarray:
    lb = np.zeros(len(names))
    for i, n in enumerate(names):
        if n in ("M11", "M12", "m2lc2", "th4"):
            lb[i] = 1e-9
    return lb


def _upper_bounds(names: Sequence[str], friction_max: float, v_max: np.ndarray) -> np.ndarray:
    """A sensible friction curve: no friction term alone exceeds ``friction_max`` (N m, the
    largest recorded torque on any joint) within the recorded speeds ``v_max`` ``(2,)``."""
    ub = np.full(len(names), np.inf)
    for i, n in enumerate(names):
        if n[:3] in ("g1_", "g4_"):
            ub[i] = friction_max
        elif n.startswith("g6_"):
            ub[i] = friction_max / max(float(v_max[_JOINT.index(n[-1])]), 1e-3)
    return ub


def _solve_normal(h: np.ndarray, g: np.ndarray, lb: np.ndarray, fixed: np.ndarray | None = None,
                  ub: np.ndarray | None = None) -> np.ndarray:
    """``argmin x^T H x - 2 g^T x`` subject to ``lb <= x <= ub`` and ``x = fixed`` where ``fixed``
    is not NaN, as a bounded least squares on the Cholesky factor of the Jacobi-scaled ``H``."""
    ub = np.full(g.size, np.inf) if ub is None else ub
    x = np.zeros(g.size)
    on = np.diag(h) > 0  # a regressor that is zero everywhere (e.g. no Stribeck hump) keeps its 0
    if fixed is not None and np.isfinite(fixed).any():
        held = np.isfinite(fixed)
        x[held] = fixed[held]
        g = g - h[:, held] @ fixed[held]
        on &= ~held
    h, g, lb, ub = h[np.ix_(on, on)], g[on], lb[on], ub[on]
    d = 1.0 / np.sqrt(np.diag(h))
    hs = h * d[:, None] * d[None, :]
    hs[np.diag_indices_from(hs)] += 1e-12
    r = np.linalg.cholesky(hs).T
    z = np.linalg.solve(r.T, g * d)
    res = lsq_linear(r, z, bounds=(lb / d, ub / d), method="bvls", tol=1e-12)
    x[on] = res.x * d
    return x


class _Fit:
    """Weighted normal equations of a design for given shapes and delay."""

    def __init__(self, design: _Design, which: str, weights: tuple[float, float],
                 fixed: dict[str, float] | None = None, ub: np.ndarray | None = None) -> None:
        self.design = design
        self.which = which
        self.w2 = (weights[0] ** 2, weights[1] ** 2)
        self.lb = _lower_bounds(design.names)
        self.ub = np.full(len(design.names), np.inf) if ub is None else ub
        self.fixed = np.array([(fixed or {}).get(n, np.nan) for n in design.names])
        self._y: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def y(self, delay: float) -> tuple[np.ndarray, np.ndarray]:
        key = round(float(delay), 9)
        if key not in self._y:
            self._y[key] = self.design.torques(self.which, delay)
        return self._y[key]

    def solve(self, shapes: Sequence[FrictionShape], delay: float) -> tuple[np.ndarray, float]:
        """Parameters ``(k,)`` and the weighted sum of squared residuals."""
        aa, au = self.design.matrix(shapes)
        ya, yu = self.y(delay)
        wa, wu = self.w2
        h = wa * aa.T @ aa + wu * au.T @ au
        g = wa * aa.T @ ya + wu * au.T @ yu
        x = _solve_normal(h, g, self.lb, self.fixed, self.ub)
        sse = wa * np.sum((aa @ x - ya) ** 2) + wu * np.sum((au @ x - yu) ** 2)
        return x, float(sse)

    def residual_rms(self, x: np.ndarray, shapes: Sequence[FrictionShape], delay: float) -> np.ndarray:
        aa, au = self.design.matrix(shapes)
        ya, yu = self.y(delay)
        return np.array([np.sqrt(np.mean((aa @ x - ya) ** 2)), np.sqrt(np.mean((au @ x - yu) ** 2))])


# -- base parameters -> kernel and physical parameters ----------------------------------------------


def _full_base(names: Sequence[str], x: np.ndarray) -> dict[str, float]:
    d = dict(zip(names, (float(v) for v in x), strict=True))
    d.setdefault("dM22", 0.0)
    return d


def params_to_base(params: PendubotParams) -> dict[str, float]:
    """The base parameters (:data:`BASE_NAMES`) of physical parameters."""
    th, r = params.theta, params.rotor
    return {"M11": float(th[0] + th[1] + r[0]), "M12": float(th[1] + r[1]), "dM22": float(r[2] - r[1]),
            "m2lc2": float(th[4] / params.g), "th4": float(th[3])}


def base_to_model_vector(base: dict[str, float], friction: np.ndarray, l1: float, g: float) -> np.ndarray:
    """Kernel model vector of base parameters: ``th1 = M11 - M22``, ``th2 = M22``, ``th3 = l1 m2lc2``,
    ``th5 = g m2lc2`` and the rotor term ``dM12 = M12 - M22 = -dM22`` (one of the equivalent
    splits; the mass matrix is the same as :func:`base_to_params`'s)."""
    m22 = base["M12"] + base["dM22"]
    theta = np.array([base["M11"] - m22, m22, l1 * base["m2lc2"], base["th4"], g * base["m2lc2"]])
    return kernel.model_vector(theta, friction, np.array([0.0, -base["dM22"], 0.0]))


def base_to_params(base: dict[str, float], prior: PendubotParams) -> tuple[PendubotParams, list[str]]:
    """Physical parameters with the prior's ``l1, l2, g``, gear ratios, shoulder rotor inertia and
    (where feasible) masses; returns them and notes on what had to move. ``ValueError`` when no
    physical parameters give these base parameters (e.g. an indefinite mass matrix)."""
    notes: list[str] = []
    l1, l2, g, gr1, gr2 = prior.l1, prior.l2, prior.g, prior.gr1, prior.gr2
    x, th4 = base["m2lc2"], base["th4"]
    ir2 = base["dM22"] / (gr2**2 + gr2)
    th2 = base["M12"] + base["dM22"] - gr2**2 * ir2  # M22 - the elbow rotor's share
    ir1 = prior.Ir1
    # link 2: lc2 = x / m2 <= l2 and I2 = th2 - x^2 / m2 > 0
    lo2, hi2 = max(x / l2, x * x / th2 * (1 + 1e-6)) if th2 > 0 else math.inf, th4 / (g * l1) * (1 - 1e-6)
    if not lo2 < hi2:
        raise ValueError(f"no masses give these base parameters: link 2 needs m2 >= {lo2:.4g} kg (centre of mass "
                         f"on the link, I2 > 0) but th4 allows m2 < {hi2:.4g} kg")
    m2 = prior.m2 if lo2 * (1 - 1e-9) <= prior.m2 <= hi2 else min(max(prior.m2, lo2 * (1 + 1e-6)), hi2)
    if m2 != prior.m2:
        notes.append(f"m2 moved from the prior's {prior.m2:.4g} to {m2:.4g} kg (feasible {lo2:.4g}..{hi2:.4g})")
    lc2, i2 = min(x / m2, l2), th2 - x * x / m2  # (min: rounding at lc2 = l2)
    m1lc1 = th4 / g - m2 * l1
    th1 = base["M11"] - th2 - (gr1**2 * ir1 + ir2)  # M11 = th1 + th2 + the rotors' dM11
    # th1 = m1 lc1^2 + m2 l1^2 + I1: I1 = th1 - m2 l1^2 - m1lc1^2 / m1 > 0 and lc1 = m1lc1 / m1 <= l1
    room = th1 - m2 * l1**2
    lo1 = max(m1lc1 / l1, m1lc1**2 / room * (1 + 1e-6)) if room > 0 else math.inf
    if not math.isfinite(lo1):
        raise ValueError(f"no masses give these base parameters: M11 leaves no room for link 1's inertia "
                         f"(th1 = {th1:.4g} <= m2 l1^2 = {m2 * l1**2:.4g} kg m^2)")
    m1 = prior.m1 if prior.m1 >= lo1 * (1 - 1e-9) else lo1 * (1 + 1e-6)
    if m1 != prior.m1:
        notes.append(f"m1 moved from the prior's {prior.m1:.4g} to {m1:.4g} kg (needs >= {lo1:.4g})")
    lc1, i1 = min(m1lc1 / m1, l1), room - m1lc1**2 / m1
    params = prior.replace(m1=m1, m2=m2, lc1=lc1, lc2=lc2, I1=i1, I2=i2, Ir1=ir1, Ir2=ir2)
    return params, notes


def _check_mass_matrix(base: dict[str, float], l1: float) -> None:
    th3 = l1 * base["m2lc2"]
    m22 = base["M12"] + base["dM22"]
    for c in (-1.0, 1.0):
        det = (base["M11"] + 2 * th3 * c) * m22 - (base["M12"] + th3 * c) ** 2
        if not det > 0:
            raise ValueError(f"identified mass matrix is not positive definite at cos qu = {c:+.0f} (det {det:.3g}); "
                             "the data do not determine the inertias: record more varied motion")


# -- the method -------------------------------------------------------------------------------------


def _search(fit: _Design | _Fit, opts: Options, shapes: list[FrictionShape], delays: np.ndarray,
            min_gain: float):
    """Coordinate search over the delay and each joint's friction shape (:class:`_Fit`); a hump
    is kept when it lowers the weighted squared residual by the fraction ``min_gain``."""
    history = {}
    delay = float(delays[0])
    for _ in range(opts.rounds):
        costs = [fit.solve(shapes, d)[1] for d in delays]
        delay = float(delays[int(np.argmin(costs))])
        history["delay_cost"] = (delays.tolist(), costs)
        for j in range(2):
            best: dict[bool, tuple[float, FrictionShape]] = {}
            for g5 in opts.g5_grid:
                for ratio in opts.stribeck_ratios:
                    trial = list(shapes)
                    trial[j] = FrictionShape(float(g5), ratio)
                    x, sse = fit.solve(trial, delay)
                    hump = ratio is not None and x[fit.design.names.index(f"g1_{_JOINT[j]}")] > 0
                    if hump not in best or sse < best[hump][0]:
                        best[hump] = (sse, trial[j] if hump else FrictionShape(float(g5)))
            # parsimony (without a refinement): a hump (two more parameters) only for a clear gain;
            # with the filtered rows' effective count (about n * 2 cutoff / rate) a BIC asks about as much
            plain = best.get(False)
            humped = best.get(True)
            keep_hump = humped is not None and (plain is None or humped[0] < (1 - min_gain) * plain[0])
            shapes[j] = (humped if keep_hump else plain)[1]
    costs = [fit.solve(shapes, d)[1] for d in delays]
    delay = float(delays[int(np.argmin(costs))])
    history["delay_cost"] = (delays.tolist(), costs)
    return shapes, delay, history


def _bootstrap(fit: _Fit, shapes, delay, opts: Options) -> np.ndarray:
    """Parameter samples ``(B, k)`` from resampled blocks (per-block normal equations summed)."""
    d = fit.design
    aa, au = d.matrix(shapes)
    ya, yu = fit.y(delay)
    wa, wu = fit.w2
    k = aa.shape[1]
    hb = np.zeros((d.n_blocks, k, k))
    gb = np.zeros((d.n_blocks, k))
    for b in range(d.n_blocks):
        m = d.blocks == b
        hb[b] = wa * aa[m].T @ aa[m] + wu * au[m].T @ au[m]
        gb[b] = wa * aa[m].T @ ya[m] + wu * au[m].T @ yu[m]
    rng = np.random.default_rng(opts.seed)
    out = np.empty((opts.bootstrap, k))
    for i in range(opts.bootstrap):
        counts = np.bincount(rng.integers(0, d.n_blocks, d.n_blocks), minlength=d.n_blocks).astype(float)
        out[i] = _solve_normal(np.tensordot(counts, hb, 1), counts @ gb, fit.lb, fit.fixed, fit.ub)
    return out


def _hump_peak(ratio: float) -> float:
    """``max_x tanh(x) - tanh(ratio x)``: a hump's peak per unit ``g1``."""
    x = np.geomspace(1e-3, 1e3, 2001)
    return float(np.max(np.tanh(x) - np.tanh(ratio * x)))


def _friction_matrix(x: np.ndarray, names: Sequence[str], shapes: Sequence[FrictionShape]) -> np.ndarray:
    v = dict(zip(names, x, strict=True))
    return np.vstack([shapes[j].coefficients(v[f"g1_{jn}"], v[f"g4_{jn}"], v[f"g6_{jn}"])
                      for j, jn in enumerate(_JOINT)])


class _Refiner:
    """Simulation-error refinement: least squares on replayed windows' wrapped angle errors.

    ``z`` = the linear parameters (:data:`LINEAR_NAMES` in use), ``log g5`` per joint and the
    delay (s). The Jacobian's forward differences of all parameters but the delay are one batched
    replay (the windows repeated once per perturbed model), the delay's one more."""

    def __init__(self, smoothed: Sequence[Smoothed], opts: Options, names: Sequence[str], shapes, l1: float,
                 g: float, horizon: float) -> None:
        self.recs = [s.rec for s in smoothed]
        self.opts = opts
        self.names = list(names)
        self.shapes = list(shapes)
        self.l1, self.g = l1, g
        margin = opts.edge + 0.012
        self.windows = window_starts(self.recs, horizon, opts.refine_stride, margin=margin)
        w = self.windows
        self.x0 = np.array([smoothed[r].state_at([self.recs[r].t[s]])[0] for r, s in zip(w.rec, w.start, strict=True)])
        self.cols = np.arange(opts.refine_every, w.length, opts.refine_every)
        meas = np.stack([self.recs[r].q[s:s + w.length] for r, s in zip(w.rec, w.start, strict=True)])
        self.meas = meas[:, self.cols]
        self.n_lin = len(self.names)
        self._plans: dict[float, Plan] = {}

    def unpack(self, z: np.ndarray) -> tuple[dict[str, float], np.ndarray]:
        lin = z[:self.n_lin]
        shapes = [replace(self.shapes[j], g5=float(np.exp(z[self.n_lin + j]))) for j in range(2)]
        n_base = self.n_lin - 6
        return _full_base(self.names[:n_base], lin[:n_base]), _friction_matrix(lin, self.names, shapes)

    def p(self, z: np.ndarray) -> np.ndarray:
        base, friction = self.unpack(z)
        return base_to_model_vector(base, friction, self.l1, self.g)

    def _plan(self, delay: float) -> Plan:
        key = round(float(delay), 10)
        if key not in self._plans:
            if len(self._plans) > 8:
                self._plans.clear()
            self._plans[key] = plan_windows(self.recs, self.windows, self.opts.torque, key)
        return self._plans[key]

    def _errors(self, ps: np.ndarray, delay: float) -> np.ndarray:
        """Wrapped angle errors (rad) ``(len(ps), n_residuals)`` of the models ``ps``."""
        reps, w = len(ps), len(self.windows)
        segments = self._plan(delay)
        sim = run(segments.tile(reps) if reps > 1 else segments, np.repeat(ps, w, axis=0), np.tile(self.x0, (reps, 1)),
                  self.opts.sim_dt, parallel=reps * w >= 1024)
        err = wrap(sim.states[:, self.cols, :2] - np.tile(self.meas, (reps, 1, 1)))
        err[~np.isfinite(err)] = np.pi
        return err.reshape(reps, -1)

    def residuals(self, z: np.ndarray) -> np.ndarray:
        return self._errors(self.p(z[:-1])[None], z[-1])[0]

    def jacobian(self, z: np.ndarray, hi: np.ndarray) -> np.ndarray:
        steps = 1e-4 * np.maximum(np.abs(z), 1e-3)
        steps[-1] = 1e-4  # s
        sign = np.where(z + steps <= hi, 1.0, -1.0)
        zs = [z] + [z + sign[i] * steps[i] * np.eye(z.size)[i] for i in range(z.size - 1)]
        e = self._errors(np.stack([self.p(zi[:-1]) for zi in zs]), z[-1])
        ed = self._errors(self.p(z[:-1])[None], z[-1] + sign[-1] * steps[-1])
        return np.vstack([e[1:] - e[0], ed - e[0]]).T / (sign * steps)[None, :]


#: Fewest samples a recording keeps after its filter edges (more than the regression's columns).
MIN_ROWS = 20


def check_data(recordings: Sequence[Recording], opts: Options) -> None:
    """Refuse recordings that cannot determine a model, with the reason: too short once the
    filter's edges (``opts.edge`` s at each end) are dropped, angles that never move, or a torque
    input that is zero throughout."""
    for r in recordings:
        kept = int(np.count_nonzero((r.t >= r.t[0] + opts.edge) & (r.t <= r.t[-1] - opts.edge)))
        if kept < MIN_ROWS:
            raise ValueError(f"recording {r.name} is too short: {r.n} samples over {r.duration:.3g} s leave {kept} "
                             f"after dropping {opts.edge:g} s at each end (the filter's edges); "
                             f"at least {MIN_ROWS} are needed")
    if all(np.ptp(r.q, axis=0).max() < 1e-9 for r in recordings):
        raise ValueError(f"the angles never change in {', '.join(r.name for r in recordings)}: "
                         "a rig at rest determines no model; record it moving")
    if all(not np.any(r.torque(opts.torque)) for r in recordings):
        raise ValueError(f"the {opts.torque} torque is zero throughout {', '.join(r.name for r in recordings)}: "
                         "without an input no model can be fitted")


def identify(recordings: Sequence[Recording], prior: str | PendubotParams = "dfki_c1_hw",
             options: Options | None = None, **kwargs: Any) -> Identified:
    """Identify a model from ``recordings`` (see the module docstring for the method).

    ``prior``: a preset or ``PendubotParams`` with the rig's geometry (``l1, l2``), ``g``, gear
    ratios and shoulder rotor inertia, and masses used where the data cannot separate them.
    ``options`` or keyword arguments set :class:`Options`. Raises ``ValueError`` when the
    recordings lack the chosen torque or the result is not physical.
    """
    opts = replace(options or Options(), **kwargs)
    if opts.torque not in ("commanded", "measured"):
        raise ValueError(f"torque must be 'commanded' or 'measured', got {opts.torque!r}")
    if not recordings:
        raise ValueError("identify needs at least one recording")
    if not all(h > 0 for h in opts.refine_warmup):
        raise ValueError(f"refine_warmup horizons must be > 0 s, got {opts.refine_warmup}")
    if opts.refine_state_cutoff is not None and not opts.refine_state_cutoff > 0:
        raise ValueError(f"refine_state_cutoff must be > 0 Hz or None, got {opts.refine_state_cutoff!r}")
    for r in recordings:
        r.torque(opts.torque)
    check_data(recordings, opts)
    prior = resolve_params(prior)
    elbow_rotor = prior.Ir2 > 0 if opts.elbow_rotor is None else bool(opts.elbow_rotor)
    t_start = time.perf_counter()
    smoothed = [smooth(r, opts.cutoff, opts.filter_order) for r in recordings]
    design = _Design(smoothed, prior.l1, prior.g, elbow_rotor, opts.edge, opts.block, opts.parallel_cutoff)
    names = design.names
    delays = opts.delay_grid()
    unknown = sorted(set(opts.fixed) - set(BASE_NAMES))
    if unknown:
        raise ValueError(f"fixed: unknown base parameter(s) {unknown}; known: {list(BASE_NAMES)}")
    fixed = {k: v for k, v in params_to_base(prior).items() if k in opts.fixed and k in names}
    friction_max = max(float(np.abs(r.torque(opts.torque)).max()) for r in recordings)
    v_max = np.max([np.abs(s.dq).max(axis=0) for s in smoothed], axis=0)
    ub = _upper_bounds(names, friction_max, v_max)

    # weights: inverse residual RMS per joint of a first fit
    default = [FrictionShape(100.0), FrictionShape(100.0)]
    fit = _Fit(design, opts.torque, (1.0, 1.0), fixed, ub)
    x0, _ = fit.solve(default, float(delays[np.argmin(np.abs(delays))]))
    rms = fit.residual_rms(x0, default, float(delays[np.argmin(np.abs(delays))]))
    fit = _Fit(design, opts.torque, tuple(1.0 / np.maximum(rms, 1e-6)), fixed, ub)
    # the regression is blind to friction near zero speed (a sticking joint's torque has no
    # regressor there), so with a refinement the simulation error decides a hump: it starts in
    # and the refinement may shrink its g1 to zero
    shapes, delay, history = _search(fit, opts, default, delays, -math.inf if opts.refine else opts.stribeck_min_gain)
    x, _ = fit.solve(shapes, delay)
    samples = _bootstrap(fit, shapes, delay, opts) if opts.bootstrap else np.empty((0, x.size))
    std = samples.std(axis=0, ddof=1) if len(samples) > 1 else np.full(x.size, np.nan)
    residual = fit.residual_rms(x, shapes, delay)

    warnings = []
    aa, au = design.matrix(shapes)
    ya, yu = fit.y(delay)
    scale = math.sqrt((np.sum(ya**2) + np.sum(yu**2)) / (2 * design.n))
    for i, name in enumerate(names):
        contribution = math.sqrt((np.sum((aa[:, i] * x[i]) ** 2) + np.sum((au[:, i] * x[i]) ** 2)) / (2 * design.n))
        rel = std[i] / abs(x[i]) if x[i] != 0 else math.inf
        if name in fixed or (name.startswith("g1_") and shapes[_JOINT.index(name[-1])].ratio is None):
            continue
        if (rel > opts.warn_relative_std and contribution > 0) or contribution < opts.warn_contribution * scale:
            share = 100 * contribution / scale
            # the bootstrap is of the regression: its value, not the refined one
            warnings.append(f"{name} is poorly identified by the regression ({x[i]:.4g} +- {std[i]:.2g}, "
                            f"{share:.2g} % of the torque): the data do not excite it enough")
    costs = np.array(history["delay_cost"][1])
    if (costs.max() - costs.min()) < 0.01 * costs.min():
        warnings.append("the actuation delay is not identifiable from these data (flat cost over the grid)")
    ls = dict(linear=dict(zip(names, x.tolist(), strict=True)), residual_rms_Nm=residual.tolist(),
              seconds=time.perf_counter() - t_start)

    base = _full_base([n for n in names if n in BASE_NAMES], x[:len(names) - 6])
    friction = _friction_matrix(x, names, shapes)
    diagnostics: dict[str, Any] = {"least_squares": ls, "delay_grid_s": history["delay_cost"][0],
                                   "delay_cost": history["delay_cost"][1],
                                   "recordings": [r.name for r in recordings], "filter_cutoff_Hz": opts.cutoff,
                                   "elbow_rotor": elbow_rotor}
    # physical before refining: a clear error now rather than a stiff, slow refinement
    _check_mass_matrix(base, prior.l1)
    base_to_params(base, prior)
    if opts.refine:
        dropped_all: list[str] = []
        # the windows start from the states a rollout evaluation starts from (its own filter)
        starts = smoothed if opts.refine_state_cutoff is None else [
            smooth(r, opts.refine_state_cutoff, opts.filter_order) for r in recordings]
        warmup = sorted(h for h in opts.refine_warmup if h < opts.refine_horizon)
        refiners = [_Refiner(starts, opts, names, shapes, prior.l1, prior.g, h) for h in (*warmup, opts.refine_horizon)]
        ref = refiners[-1]
        d_lo = 0.0 if opts.torque == "commanded" else float(delays.min())
        z0 = np.concatenate([x, np.log([s.g5 for s in shapes]), [delay]])
        lo = np.concatenate([_lower_bounds(names), np.log([opts.g5_bounds[0]] * 2), [d_lo]])
        hi = np.concatenate([ub, np.log([opts.g5_bounds[1]] * 2), [float(delays.max())]])
        # a Stribeck coefficient whose shape was not chosen stays at zero
        free = np.ones(z0.size, dtype=bool)
        for j, jn in enumerate(_JOINT):
            if shapes[j].ratio is None:
                free[names.index(f"g1_{jn}")] = False
        for name in fixed:
            free[names.index(name)] = False
        z0 = np.clip(z0, lo, hi)

        def full(zf_):
            z = z0.copy()
            z[free] = zf_
            return z

        def drop_small_humps() -> list[str]:
            """Joints whose refined hump peaks below ``hump_min_share`` of their Coulomb level
            lose it (parsimony; its g5 is then the Coulomb's alone)."""
            dropped = []
            for j, jn in enumerate(_JOINT):
                i1 = names.index(f"g1_{jn}")
                if ref.shapes[j].ratio is None or not free[i1]:
                    continue
                peak = z0[i1] * _hump_peak(ref.shapes[j].ratio)
                if peak < opts.hump_min_share * z0[names.index(f"g4_{jn}")]:
                    z0[i1], free[i1] = 0.0, False
                    for r_h in refiners:
                        r_h.shapes[j] = FrictionShape(r_h.shapes[j].g5)
                    dropped.append(jn)
            return dropped

        cost0 = float(np.mean(ref.residuals(z0) ** 2))
        t0 = time.perf_counter()
        nfev = []
        # continuation: a short horizon's cost has fewer local minima; each fit starts the next;
        # the last horizon once more if a negligible hump was dropped
        stages = list(refiners)
        while stages:
            r_h = stages.pop(0)
            sol = least_squares(lambda v, r_h=r_h: r_h.residuals(full(v)), z0[free],
                                jac=lambda v, r_h=r_h: r_h.jacobian(full(v), hi)[:, free],
                                bounds=(lo[free], hi[free]), loss="soft_l1", f_scale=opts.refine_f_scale,
                                x_scale="jac", max_nfev=opts.refine_max_nfev, ftol=opts.refine_ftol,
                                method="trf", verbose=opts.verbose)
            nfev.append(int(sol.nfev))
            z0[:] = full(sol.x)
            if not stages:
                dropped = drop_small_humps()
                if dropped:
                    dropped_all += dropped
                    stages = [ref]
        z = z0.copy()
        # the stage-2 warnings of a hump that is gone no longer apply
        warnings = [w for w in warnings if not any(w.startswith(f"g1_{jn} ") for jn in dropped_all)]
        delay = float(z[-1])
        base, friction = ref.unpack(z[:-1])
        shapes = tuple(replace(ref.shapes[j], g5=float(np.exp(z[-3 + j]))) for j in range(2))
        diagnostics["refinement"] = {"windows": len(ref.windows), "horizon_s": opts.refine_horizon,
                                     "warmup_horizons_s": warmup,
                                     "state_cutoff_Hz": opts.refine_state_cutoff,
                                     "mean_sq_error_before_rad2": cost0,
                                     "mean_sq_error_after_rad2": float(np.mean(ref.residuals(z) ** 2)),
                                     "nfev": nfev, "status": int(sol.status),
                                     "seconds": time.perf_counter() - t0}
    for j in range(2):
        validate_coefficients(friction[j], f"identified friction.{('actuated', 'unactuated')[j]}")
    _check_mass_matrix(base, prior.l1)
    params, notes = base_to_params(base, prior)
    diagnostics["physical_notes"] = notes
    diagnostics["seconds"] = time.perf_counter() - t_start
    std_named = dict(zip(names, (float(v) for v in std), strict=True))
    return Identified(params, friction, float(delay), base, std_named, tuple(shapes), opts.torque, warnings,
                      diagnostics)
