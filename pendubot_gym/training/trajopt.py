"""Swing-up trajectory optimisation for RealAIGym's simulation leaderboard, on the batched kernel.

The leaderboard is one deterministic run from hanging at rest, so its v2 score is a function of
the torque sequence. :func:`swingup_cost` simulates torques held over 2 ms steps (the
leaderboard's plant, one RK4 step each, :func:`rollout`) and returns the v2 score's criteria and
``tanh`` sum, as the scorer computes them over the full 10 s run when the arm rests upright at the
end (torque 0 and every later change 0 after it). :func:`optimize` is iLQR on that objective: the
state carries the previous torque so that the smoothness criterion is a cost on the control, the
``tanh`` of totals is re-linearised every iteration, the line search runs all its step sizes in
one batched kernel call per step, and the Jacobians of every step come from one batched call
(finite differences). From a gentle sine warm start it converges in about 20 s here.

:func:`tvlqr` designs the time-varying LQR that tracks the result (discrete Riccati recursion on
the kernel's one-step Jacobians, from the infinite-horizon LQR at the top), so that the shipped
controller is a feedback law (``controllers.TrajectoryPolicy``), not a replay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.balance import LQRBalancer
from agents.model import NominalModel
from pendubot_gym.benchmarks.realaigym.scoring import V2_SIMULATION
from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.realaigym_params import DT, LEADERBOARD, RealAIGymParams

__all__ = ["DT", "N_RUN", "rollout", "swingup_cost", "optimize", "tvlqr", "Solution"]

N_RUN = 5000  # steps of the leaderboard run; its scored record has N_RUN samples
_HANG = np.array([-0.5 * math.pi, 0.0, 0.0, 0.0])  # hanging at rest, paper coordinates


def rollout(torques: np.ndarray, params: RealAIGymParams = LEADERBOARD, x0: np.ndarray | None = None) -> np.ndarray:
    """Open-loop states ``(B, n + 1, 4)`` (paper coordinates) under shoulder torques ``(B, n)``
    held for one 2 ms RK4 step each, from ``x0`` (default hanging at rest). NaN after divergence."""
    torques = np.atleast_2d(np.asarray(torques, dtype=np.float64))
    b, n = torques.shape
    x = np.tile(_HANG if x0 is None else np.asarray(x0, dtype=np.float64), (b, 1))
    p = np.tile(params.model_vector(), (b, 1))
    h, ones, uu, status = np.full(b, DT), np.ones(b, dtype=np.int64), np.zeros(b), np.zeros(b, dtype=np.int64)
    out = np.empty((b, n + 1, 4))
    out[:, 0] = x
    bad = np.zeros(b, dtype=bool)
    for k in range(n):
        kernel.integrate_batch(x, np.ascontiguousarray(torques[:, k]), uu, p, h, ones, np.inf, status)
        bad |= status != kernel.STATUS_OK
        out[:, k + 1] = x
    out[bad] = np.nan
    return out


def _upright_error(x: np.ndarray) -> np.ndarray:
    e = x.copy()
    e[..., 0] = (e[..., 0] - 0.5 * math.pi + math.pi) % (2 * math.pi) - math.pi
    e[..., 1] = (e[..., 1] + math.pi) % (2 * math.pi) - math.pi
    return e


def swingup_cost(torques: np.ndarray, terminal_weight: float = 100.0, params: RealAIGymParams = LEADERBOARD,
                 terminal_scale: tuple[float, ...] = (1.0, 1.0, 0.1, 0.1)) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(cost (B,), terms)`` of swing-up torques ``(B, n)``: the v2 ``tanh`` sum (simulation
    normalisers) of the full run, assuming rest at upright with zero torque after the swing-up,
    plus ``terminal_weight * |scaled upright error at the end|^2``."""
    torques = np.atleast_2d(torques)
    b, n = torques.shape
    x = rollout(torques, params)
    q1 = x[..., 0] + 0.5 * math.pi
    up = -params.l1 * np.cos(q1) - params.l2 * np.cos(q1 + x[..., 1]) > 0.9 * (params.l1 + params.l2)
    # swing-up time: start of the final "up" stretch (the arm stays up after the swing-up)
    start = n + 1 - np.argmax(~up[:, ::-1], axis=1)  # the index after the last "down" sample
    t_su = DT * np.where(up.all(axis=1), 0, start)
    dq = np.diff(x[..., 0], axis=1)
    energy = np.sqrt((dq * torques) ** 2 + 1e-12).sum(axis=1)
    tau_cost = (torques ** 2).sum(axis=1) * DT
    # std over the run's N_RUN - 1 changes; the last swing-up torque falls to 0, later ones are 0
    d = np.diff(np.concatenate([torques, np.zeros((b, 1))], axis=1), axis=1)
    m = N_RUN - 1
    smooth = np.sqrt(np.maximum((d ** 2).sum(axis=1) / m - (d.sum(axis=1) / m) ** 2, 0.0))
    vel = (x[:, :-1, 2:] ** 2).sum(axis=(1, 2)) * DT
    terms = {"swingup_time": t_su, "energy": energy, "tau_cost": tau_cost, "tau_smoothness": smooth,
             "velocity_cost": vel}
    total = sum(np.tanh(math.pi * terms[k] / V2_SIMULATION[k]) for k in V2_SIMULATION)
    e = _upright_error(x[:, -1]) / np.asarray(terminal_scale)
    terms["terminal"] = (e ** 2).sum(axis=1)
    cost = total + terminal_weight * terms["terminal"]
    return np.where(np.isfinite(cost), cost, 1e6), terms


@dataclass
class Solution:
    """A swing-up: torques ``u (n,)`` (N m) held over the 2 ms steps of ``[0, n dt)``, the states
    ``x (n + 1, 4)`` they produce (paper coordinates), and the surrogate's terms."""

    u: np.ndarray
    x: np.ndarray
    cost: float
    terms: dict[str, float]

    @property
    def duration(self) -> float:
        return DT * self.u.size


def _totals(x: np.ndarray, u: np.ndarray) -> dict[str, float]:
    """The four trajectory criteria of the run (arm at rest upright, torque 0 after ``u``)."""
    c = swingup_cost(u[None], 0.0)[1]
    return {k: float(c[k][0]) for k in ("energy", "tau_cost", "tau_smoothness", "velocity_cost")}


_H_UP = 0.46  # m: a little above their 0.9 (l1 + l2) = 0.45 m


def _tip(x: np.ndarray, params: RealAIGymParams) -> tuple[np.ndarray, np.ndarray]:
    """Tip height above the shoulder ``l1 sin qa + l2 sin(qa + qu)`` and its gradient in ``(qa, qu)``."""
    s12 = x[..., 0] + x[..., 1]
    h = params.l1 * np.sin(x[..., 0]) + params.l2 * np.sin(s12)
    grad = np.stack([params.l1 * np.cos(x[..., 0]) + params.l2 * np.cos(s12), params.l2 * np.cos(s12)], axis=-1)
    return h, grad


def _terminal_error(x_end: np.ndarray, branch: tuple[int, int] | None) -> np.ndarray:
    """Error of the final state from upright at rest: wrapped (any upright), or from the upright
    ``(pi/2 + 2 pi b1, 2 pi b2, 0, 0)`` of ``branch = (b1, b2)`` (a chosen way up)."""
    if branch is None:
        return _upright_error(x_end)
    return x_end - np.array([0.5 * math.pi + 2 * math.pi * branch[0], 2 * math.pi * branch[1], 0.0, 0.0])


def _true_cost(x: np.ndarray, u: np.ndarray, w_term: float, p_term: np.ndarray, limit: float,
               k_up: int | None = None, w_up: float = 0.0, params: RealAIGymParams = LEADERBOARD,
               branch: tuple[int, int] | None = None) -> float:
    t = _totals(x, u)
    e = _terminal_error(x[-1], branch)
    over = np.maximum(np.abs(u) - limit, 0.0)
    up = 0.0
    if k_up is not None:
        h, _ = _tip(x[k_up:-1], params)
        up = w_up * float((np.maximum(_H_UP - h, 0.0) ** 2).sum())
    return (sum(math.tanh(math.pi * t[k] / V2_SIMULATION[k]) for k in t) + w_term * float(e @ p_term @ e)
            + 1e3 * float((over ** 2).sum()) + up)


def optimize(u0: np.ndarray, w_term: float = 100.0, p_term: np.ndarray | None = None, iterations: int = 100,
             limit: float = 5.9, up_from: float | None = None, w_up: float = 10.0,
             branch: tuple[int, int] | None = None, params: RealAIGymParams = LEADERBOARD,
             verbose: bool = False) -> Solution:
    """iLQR on the swing-up from hanging at rest, warm-started with torques ``u0 (n,)``.

    State ``(qa, qu, dqa, dqu, u_prev)``, control the torque's change per step (so the smoothness
    criterion, ``std`` of the changes, is a quadratic cost on the control). The v2 score's
    ``tanh`` of totals is not a sum over steps: every iteration weighs the per-step costs by the
    ``tanh`` slopes at the current totals (energy ``|dqa u| dt`` smoothed, ``u^2 dt``,
    ``(dqa^2 + dqu^2) dt``, ``du^2``), adds ``w_term e^T P e`` at the end (``e`` the error from
    upright, wrapped or from the upright of ``branch``; ``P`` default: the LQR's Riccati matrix at
    the top) and a penalty beyond
    ``limit`` N m; a step is kept when the true objective (the ``tanh`` sum plus the penalties)
    falls. ``up_from`` (s) adds ``w_up max(0, 0.46 m - tip height)^2`` at every step from then on:
    the swing-up time is not differentiable, this asks for the tip to be up (and stay up) by then.
    Dynamics and their Jacobians: the kernel, batched."""

    u = np.array(u0, dtype=np.float64)
    n = u.size
    if p_term is None:
        p_term = LQRBalancer(NominalModel(params.theta, 6.0, DT), discrete=True).P
    x = rollout(u[None], params)[0]
    k_up = None if up_from is None else int(round(up_from / DT))
    cost = _true_cost(x, u, w_term, p_term, limit, k_up, w_up, params, branch)
    mu = 1e-6
    m_run = N_RUN - 1
    for it in range(iterations):
        t = _totals(x, u)
        g = {k: math.pi / V2_SIMULATION[k] / math.cosh(math.pi * t[k] / V2_SIMULATION[k]) ** 2 for k in t}
        w_e, w_t, w_v = g["energy"], g["tau_cost"] * DT, g["velocity_cost"] * DT
        w_s = g["tau_smoothness"] / (2 * m_run * max(t["tau_smoothness"], 1e-9))
        a, b = _step_jacobians(x[:-1], u, params)
        du = np.diff(np.concatenate([[0.0], u]))
        # backward pass on z = (x, u_prev), v = du
        eps2 = 1e-6
        y = x[:-1, 2] * u * DT
        sq = np.sqrt(y * y + eps2)
        # energy |y| smoothed: first and (Gauss-Newton) second derivatives in (dqa, u)
        dy = np.stack([u * DT, x[:-1, 2] * DT], axis=1)
        le1 = (y / sq)[:, None] * dy
        le2 = (eps2 / sq ** 3)[:, None, None] * dy[:, :, None] * dy[:, None, :]
        e_end = _terminal_error(x[-1], branch)
        vx = np.zeros(5)
        vx[:4] = 2 * w_term * p_term @ e_end
        vxx = np.zeros((5, 5))
        vxx[:4, :4] = 2 * w_term * p_term
        # the final drop to 0 after the swing-up counts in the smoothness
        vx[4] += 2 * w_s * u[-1]
        vxx[4, 4] += 2 * w_s
        kff = np.zeros(n)
        kfb = np.zeros((n, 5))
        for k in range(n - 1, -1, -1):
            # z_{k+1} = (f(x_k, u_prev + v), u_prev + v)
            fz = np.zeros((5, 5))
            fz[:4, :4] = a[k]
            fz[:4, 4] = b[k]
            fz[4, 4] = 1.0
            fv = np.zeros(5)
            fv[:4] = b[k]
            fv[4] = 1.0
            uk = u[k]
            # stage cost in (x_k, u_k) with u_k = u_prev + v
            lx = np.zeros(5)
            lxx = np.zeros((5, 5))
            lx[2] += 2 * w_v * x[k, 2]
            lx[3] += 2 * w_v * x[k, 3]
            lxx[2, 2] += 2 * w_v
            lxx[3, 3] += 2 * w_v
            # energy in (dqa, u) -> (z[2], z[4] + v)
            lu = 2 * w_t * uk + w_e * le1[k, 1]
            luu = 2 * w_t + w_e * le2[k, 1, 1]
            lx[2] += w_e * le1[k, 0]
            lxx[2, 2] += w_e * le2[k, 0, 0]
            lxu = np.zeros(5)
            lxu[2] = w_e * le2[k, 0, 1]
            if k_up is not None and k >= k_up:
                hk, gk = _tip(x[k], params)
                if hk < _H_UP:
                    lx[:2] += -2 * w_up * (_H_UP - hk) * gk
                    lxx[:2, :2] += 2 * w_up * np.outer(gk, gk)
            over = abs(uk) - limit
            if over > 0:
                lu += 2e3 * over * math.copysign(1.0, uk)
                luu += 2e3
            # u_k = z[4] + v: the u-derivatives go to both z[4] and v
            lz = lx.copy()
            lz[4] += lu
            lzz = lxx.copy()
            lzz[4, 4] += luu
            lzz[2, 4] += lxu[2]
            lzz[4, 2] += lxu[2]
            lv = lu + 2 * w_s * du[k]
            lvv = luu + 2 * w_s
            lvz = lxu.copy()
            lvz[4] += luu
            qz = lz + fz.T @ vx
            qv = lv + fv @ vx
            qzz = lzz + fz.T @ vxx @ fz
            qvv = lvv + fv @ vxx @ fv + mu
            qvz = lvz + fv @ vxx @ fz
            kff[k] = -qv / qvv
            kfb[k] = -qvz / qvv
            vx = qz + kfb[k] * qvv * kff[k] + kfb[k] * qv + qvz * kff[k]
            vxx = qzz + qvv * np.outer(kfb[k], kfb[k]) + np.outer(kfb[k], qvz) + np.outer(qvz, kfb[k])
            vxx = 0.5 * (vxx + vxx.T)
        # forward passes with a line search, all step sizes in one batch
        alphas = np.array([1.0, 0.5, 0.25, 0.1, 0.05, 0.02, 0.01])
        xs = np.tile(x[0], (alphas.size, 1))
        prev = np.zeros(alphas.size)
        us = np.empty((alphas.size, n))
        traj = np.empty((alphas.size, n + 1, 4))
        traj[:, 0] = xs
        p = np.tile(params.model_vector(), (alphas.size, 1))
        h, ones, zero, status = (np.full(alphas.size, DT), np.ones(alphas.size, dtype=np.int64),
                                 np.zeros(alphas.size), np.zeros(alphas.size, dtype=np.int64))
        for k in range(n):
            dz = np.concatenate([xs - x[k], (prev - (u[k - 1] if k else 0.0))[:, None]], axis=1)
            dz[:, 0] = (dz[:, 0] + math.pi) % (2 * math.pi) - math.pi
            dz[:, 1] = (dz[:, 1] + math.pi) % (2 * math.pi) - math.pi
            v = du[k] + alphas * kff[k] + dz @ kfb[k]
            uk = prev + v
            us[:, k] = uk
            kernel.integrate_batch(xs, np.ascontiguousarray(uk), zero, p, h, ones, np.inf, status)
            traj[:, k + 1] = xs
            prev = uk
        costs = np.array([_true_cost(traj[i], us[i], w_term, p_term, limit, k_up, w_up, params, branch)
                          if np.all(np.isfinite(traj[i])) else np.inf for i in range(alphas.size)])
        best = int(np.argmin(costs))
        if costs[best] < cost:
            x, u, cost = traj[best], us[best], float(costs[best])
            mu = max(mu / 4, 1e-8)
        else:
            mu *= 10
            if mu > 1e4:
                break
        if verbose:
            print(it, round(cost, 5), "alpha", alphas[best], "mu", mu, flush=True)
    t = _totals(x, u)
    e = _terminal_error(x[-1], branch)
    t["terminal"] = float(e @ p_term @ e)
    return Solution(u, x, cost, t)


def _step_jacobians(x: np.ndarray, u: np.ndarray, params: RealAIGymParams, eps: float = 1e-6
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians ``A (n, 4, 4)``, ``B (n, 4)`` of one 2 ms RK4 step of the kernel at ``(x_k, u_k)``
    by central differences, every step and direction in one batch."""
    n = u.size
    xs = np.repeat(x[:, None, :], 10, axis=1)  # 8 state directions, 2 torque directions
    us = np.repeat(u[:, None], 10, axis=1)
    for j in range(4):
        xs[:, 2 * j, j] += eps
        xs[:, 2 * j + 1, j] -= eps
    us[:, 8] += eps
    us[:, 9] -= eps
    flat_x = np.ascontiguousarray(xs.reshape(-1, 4))
    flat_u = np.ascontiguousarray(us.reshape(-1))
    m = flat_u.size
    p = np.tile(params.model_vector(), (m, 1))
    status = np.zeros(m, dtype=np.int64)
    kernel.integrate_batch(flat_x, flat_u, np.zeros(m), p, np.full(m, DT), np.ones(m, dtype=np.int64), np.inf,
                           status)
    nx = flat_x.reshape(n, 10, 4)
    a = np.stack([(nx[:, 2 * j] - nx[:, 2 * j + 1]) / (2 * eps) for j in range(4)], axis=-1)
    b = (nx[:, 8] - nx[:, 9]) / (2 * eps)
    return a, b


def tvlqr(x: np.ndarray, u: np.ndarray, Q: np.ndarray, R: float, P_final: np.ndarray,
          params: RealAIGymParams = LEADERBOARD) -> np.ndarray:
    """Time-varying LQR gains ``K (n, 4)`` along states ``x (n + 1, 4)`` and torques ``u (n,)``:
    ``u_k = u*_k - K_k (x_k - x*_k)``, from the discrete Riccati recursion with stage cost
    ``e^T Q e dt + R u^2 dt`` and terminal ``P_final``."""
    a, b = _step_jacobians(x[:-1], u, params)
    n = u.size
    q = np.asarray(Q, dtype=np.float64) * DT
    r = float(R) * DT
    p = np.asarray(P_final, dtype=np.float64)
    gains = np.empty((n, 4))
    for k in range(n - 1, -1, -1):
        ak, bk = a[k], b[k][:, None]
        s = r + (bk.T @ p @ bk)[0, 0]
        kk = (bk.T @ p @ ak) / s
        gains[k] = kk[0]
        p = q + ak.T @ p @ (ak - bk @ kk)
        p = 0.5 * (p + p.T)
    return gains
