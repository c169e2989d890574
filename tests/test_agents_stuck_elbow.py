"""The stuck-elbow laws: the invariant (K2), the stick interval (K1), the inverse dynamics, the catch."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pendubot_gym  # noqa: F401
from agents.dfki_friction import HARDWARE
from agents.elbow_observer import JointObserver
from agents.model import NominalModel
from agents.stuck_elbow import StuckElbow
from pendubot_gym.dynamics import kernel

MODEL = NominalModel.from_params("dfki_c1", 6.0, 0.002)
LAW = StuckElbow(MODEL)


def _rigid_rhs(qu, delta):
    """The arm with the elbow stuck at ``qu``: ddqa = v_nat + delta (from the kernel's terms)."""

    def rhs(_t, y):
        x = np.array([[y[0], qu, y[1], 0.0]])
        s = LAW.state(x, MODEL.terms(x))
        return [y[1], -s.hu[0] / s.m12[0] + delta]

    return rhs


def _h(qa, dqa, qu):
    x = np.column_stack([qa, np.full_like(qa, qu), dqa, np.zeros_like(qa)])
    return LAW.state(x, MODEL.terms(x))


@pytest.mark.parametrize("qu", [0.0, 0.15, -0.25])
def test_link2_energy_is_invariant_along_the_natural_stuck_motion(qu):
    # from link 2 at psi = -2 rad moving up, with energy to spare, until just before the top
    stop = _h(np.array([-2.0 + math.pi / 2 - qu]), np.array([8.0]), qu)
    assert stop.H[0] > stop.H_top[0]

    def near_top(_t, y):
        return math.pi / 2 - 0.05 - (y[0] + qu)

    near_top.terminal = True
    sol = solve_ivp(_rigid_rhs(qu, 0.0), (0, 3), [-2.0 + math.pi / 2 - qu, 8.0], events=near_top,
                    rtol=1e-11, atol=1e-12, dense_output=True)
    t = np.linspace(0, sol.t[-1], 200)
    qa, dqa = sol.sol(t)
    h = _h(qa, dqa, qu).H
    assert np.ptp(h) < 1e-7 * abs(h[0])
    # the plain link-2 energy (kappa = 0) is not invariant when qu != 0: the Coriolis term matters
    plain = 0.5 * dqa**2 + MODEL.theta[4] / (MODEL.theta[1] + MODEL.theta[2] * math.cos(qu)) * np.sin(qa + qu)
    assert (np.ptp(plain) > 1e-3 * abs(plain[0])) == (qu != 0.0)


def test_link2_energy_rate_is_dphi_delta():
    qu, delta = 0.2, 0.7
    y0 = [-1.0, 2.0]
    sol = solve_ivp(_rigid_rhs(qu, delta), (0, 0.2), y0, rtol=1e-11, atol=1e-12, dense_output=True)
    t = np.linspace(0.05, 0.15, 5)
    qa, dqa = sol.sol(t)
    eps = 1e-5
    hp = _h(*sol.sol(t + eps), qu).H
    hm = _h(*sol.sol(t - eps), qu).H
    s = _h(qa, dqa, qu)
    kappa = MODEL.theta[2] * math.sin(qu) / s.m12
    assert np.allclose((hp - hm) / (2 * eps), np.exp(2 * kappa * s.psi_r) * s.dphi * delta, rtol=1e-5)


def test_stuck_torque_never_asks_more_than_c_hold_of_the_elbow():
    rng = np.random.default_rng(0)
    x = np.column_stack([rng.uniform(-4, 4, 200), rng.uniform(-0.3, 0.3, 200), rng.uniform(-6, 6, 200),
                         np.zeros(200)])
    terms = MODEL.terms(x)
    s = LAW.state(x, terms)
    c_hold = rng.uniform(0.01, 0.3, 200)
    d_a = rng.uniform(-0.3, 0.3, 200)
    tau = LAW.stuck_torque(s, d_a, c_hold)
    # the rigid arm's acceleration with the elbow held: m11 ddqa + ha = tau + d_a
    ddqa = (tau + d_a - s.ha) / s.m11
    assert np.all(np.abs(LAW.elbow_torque(s, ddqa)) <= c_hold * (1 + 1e-12))


def test_rigid_torque_is_the_inverse_dynamics_with_the_estimated_disturbances():
    rng = np.random.default_rng(1)
    x = rng.uniform([-3, -0.3, -5, -3], [3, 0.3, 5, 3], (30, 4))
    d_a, d_u = rng.uniform(-0.2, 0.2, 30), rng.uniform(-0.2, 0.2, 30)
    terms = MODEL.terms(x)
    s = LAW.state(x, terms)
    tau = LAW.rigid_torque(x, s, d_a, d_u)
    th2 = MODEL.theta[1]
    gap = s.H_top - s.H
    kick = (np.abs(s.dphi) < LAW.kick_speed) & (gap > LAW.kick_gap)
    u_p = np.where(kick, LAW.U, LAW.U * np.clip(LAW.ke * gap * s.dphi, -1, 1))
    v = (-s.hu + th2 * (LAW.kq * s.qu + LAW.kdq * x[:, 3])) / s.m12 + u_p
    for i in range(30):
        ddqa, ddqu = kernel.rhs(x[i], tau[i] + d_a[i], d_u[i], MODEL.p)[2:]
        assert ddqa == pytest.approx(v[i], rel=1e-9, abs=1e-9)
        assert ddqu == pytest.approx(-LAW.kq * s.qu[i] - LAW.kdq * x[i, 3] + (d_u[i] - s.m12[i] * u_p[i]) / th2,
                                     rel=1e-9, abs=1e-9)


def _on_manifold(psi0, qu):
    """A stuck state heading for the top with H = H_top (the arm would just reach it)."""
    x = np.array([[psi0 + math.pi / 2 - qu, qu, 0.0, 0.0]])
    s = LAW.state(x, MODEL.terms(x))
    kappa = MODEL.theta[2] * math.sin(qu) / s.m12[0]
    phi = psi0 + math.pi / 2
    y = s.H_top[0] * math.exp(-2 * kappa * psi0) - s.H_top[0] * (math.sin(phi) + 2 * kappa * math.cos(phi))
    return [x[0, 0], qu, -math.copysign(math.sqrt(2 * y), psi0), 0.0]


def test_stuck_balance_catches_the_arm_on_the_hardware_elbow_without_slipping():
    starts = [_on_manifold(p, q) for q in (0.0, 0.1, -0.1) for p in (0.6, -0.6, 1.2)]
    n = len(starts)
    env = gym.make_vec("pendubot_gym/PendubotSwingUp-v0", num_envs=n, vectorization_mode="vector_entry_point",
                       max_episode_steps=2000, params="dfki_c1", torque_limit=6.0, control_dt=0.002, sim_dt=0.002,
                       friction=HARDWARE)
    env.reset_subenvs(np.arange(n), list(range(n)), [{"state": s} for s in starts])
    observer = JointObserver(MODEL, 100.0)
    x = env.state.copy()
    z = observer.initial_z(x[:, 2:])
    c_hold = np.full(n, 0.8 * 0.12 * math.pi / 2)
    max_dqu = 0.0
    for _ in range(1500):
        terms = MODEL.terms(x)
        d_a, _ = observer.torques(observer.estimate(z, x[:, 2:]), terms)
        tau = np.clip(LAW.stuck_torque(LAW.state(x, terms), d_a, c_hold), -6, 6)
        tau = (tau / 6).astype(np.float32).astype(np.float64) * 6
        z = observer.update(z, x[:, 2:], terms, tau)
        _, _, _, _, info = env.step((tau / 6).astype(np.float32)[:, None])
        x = info["state"].copy()
        max_dqu = max(max_dqu, float(np.abs(x[:, 3]).max()))
    env.close()
    s = LAW.state(x, MODEL.terms(x))
    assert np.abs(s.psi).max() < 1e-3  # link 2 vertical
    assert np.abs(x[:, 2]).max() < 1e-3
    assert max_dqu < 0.15  # never past the extended supervisor's slip test (stuck.v_slip)
    assert np.allclose(x[:, 0] + x[:, 1], math.pi / 2, atol=1e-3)
