"""Our kernel against an independent implementation of RealAIGym's ``double_pendulum`` plant.

The reference below is written from their equations (``double_pendulum/model/plant.py``), in their coordinates
(``q1 = 0`` hanging down, ``q2`` relative, inertias about the joints), with the raw numbers of
pendubot design C.1 model 1.0 -- not with our preset object:

    M q'' + C(q, q') q' - G(q) + F(q') = D u,   D = diag(1, 0)
    M = [[I1 + I2 + m2 l1^2 + 2 m2 l1 r2 cos q2, I2 + m2 l1 r2 cos q2],
         [I2 + m2 l1 r2 cos q2,                  I2                 ]]     (motor inertia 0)
    C = [[-2 m2 l1 r2 sin q2 q2', -m2 l1 r2 sin q2 q2'], [m2 l1 r2 sin q2 q1', 0]]
    G = [-m1 g r1 sin q1 - m2 g (l1 sin q1 + r2 sin(q1 + q2)), -m2 g r2 sin(q1 + q2)]
    F_i = b_i q_i' + cf_i atan(100 q_i')

integrated with their classical RK4, torque held over each step. Our coordinates are
``qa = q1 - pi/2``, ``qu = q2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest

from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.params import PRESETS

PI = math.pi
H = 1e-3
T_END = 5.0
N_STEPS = int(round(T_END / H))


@dataclass(frozen=True)
class DfkiPlant:
    m1: float = 0.523
    m2: float = 0.626
    l1: float = 0.2
    l2: float = 0.3
    r1: float = 0.2
    r2: float = 0.256
    I1: float = 0.0319  # about the joint
    I2: float = 0.0509  # about the joint
    g: float = 9.81
    b1: float = 0.0
    b2: float = 0.0
    cf1: float = 0.0
    cf2: float = 0.0
    gravity_sign: float = 1.0  # -1 gives a deliberately wrong plant

    def mass_matrix(self, q2: float) -> np.ndarray:
        c = self.m2 * self.l1 * self.r2 * math.cos(q2)
        return np.array(
            [[self.I1 + self.I2 + self.m2 * self.l1**2 + 2 * c, self.I2 + c], [self.I2 + c, self.I2]]
        )

    def coriolis_matrix(self, q2: float, dq1: float, dq2: float) -> np.ndarray:
        s = self.m2 * self.l1 * self.r2 * math.sin(q2)
        return np.array([[-2 * s * dq2, -s * dq2], [s * dq1, 0.0]])

    def gravity_vector(self, q1: float, q2: float) -> np.ndarray:
        g = self.gravity_sign * self.g
        s12 = math.sin(q1 + q2)
        return np.array(
            [
                -self.m1 * g * self.r1 * math.sin(q1) - self.m2 * g * (self.l1 * math.sin(q1) + self.r2 * s12),
                -self.m2 * g * self.r2 * s12,
            ]
        )

    def friction_vector(self, dq1: float, dq2: float) -> np.ndarray:
        return np.array(
            [
                self.b1 * dq1 + self.cf1 * math.atan(100 * dq1),
                self.b2 * dq2 + self.cf2 * math.atan(100 * dq2),
            ]
        )

    def rhs(self, x: np.ndarray, u: float) -> np.ndarray:
        q1, q2, dq1, dq2 = x
        dq = np.array([dq1, dq2])
        D = np.array([[1.0, 0.0], [0.0, 0.0]])
        force = D @ np.array([u, 0.0]) - self.coriolis_matrix(q2, dq1, dq2) @ dq + self.gravity_vector(q1, q2)
        ddq = np.linalg.solve(self.mass_matrix(q2), force - self.friction_vector(dq1, dq2))
        return np.array([dq1, dq2, ddq[0], ddq[1]])

    def rk4(self, x: np.ndarray, u: float, h: float) -> np.ndarray:
        k1 = self.rhs(x, u)
        k2 = self.rhs(x + 0.5 * h * k1, u)
        k3 = self.rhs(x + 0.5 * h * k2, u)
        k4 = self.rhs(x + h * k3, u)
        return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)

    def energy(self, x: np.ndarray) -> float:
        q1, q2, dq1, dq2 = x
        dq = np.array([dq1, dq2])
        kinetic = 0.5 * dq @ self.mass_matrix(q2) @ dq
        potential = -self.m1 * self.g * self.r1 * math.cos(q1) - self.m2 * self.g * (
            self.l1 * math.cos(q1) + self.r2 * math.cos(q1 + q2)
        )
        return kinetic + potential


@pytest.fixture
def plant() -> DfkiPlant:
    """Design C.1 model 1.0 with the comparison's friction: viscous b = 0.001 on both joints."""
    return DfkiPlant(b1=0.001, b2=0.001)


@pytest.fixture
def our_model() -> np.ndarray:
    friction = np.array([[0, 0, 0, 0, 0, 0.001], [0, 0, 0, 0, 0, 0.001]], dtype=np.float64)
    return kernel.model_vector(PRESETS["dfki_c1"].theta, friction)


def torque(t: float) -> float:
    value = 2.0 * math.sin(3.0 * t) + (1.5 if t >= 2.0 else 0.0)
    return max(-6.0, min(6.0, value))


# their coordinates (q1 from hanging down)
STARTS = {
    "hanging_offset": (0.3, 0.0, 0.0, 0.0),
    "near_upright": (PI - 0.05, 0.02, 0.0, 0.0),
    "moving": (1.0, -0.5, 2.0, -3.0),
}


def to_ours(x: np.ndarray) -> np.ndarray:
    return np.array([x[0] - PI / 2, x[1], x[2], x[3]])


def max_angle_error(reference: DfkiPlant, p: np.ndarray, start, stop_above: float = math.inf):
    """Max over 5 s of the angle difference (rad) and the largest speed seen (rad/s).

    Stops early once the error exceeds ``stop_above`` (used for the deliberately wrong plants,
    one of which is not even positive definite and would blow up).
    """
    xr = np.array(start, dtype=np.float64)
    xk = to_ours(xr)
    err = 0.0
    v_peak = 0.0
    for i in range(N_STEPS):
        u = torque(i * H)
        xr = reference.rk4(xr, u, H)
        assert kernel.integrate(xk, u, 0.0, p, H, 1, 1e6) == kernel.STATUS_OK
        ref = to_ours(xr)
        step_err = max(abs(ref[0] - xk[0]), abs(ref[1] - xk[1]))
        err = max(err, step_err) if math.isfinite(step_err) else math.inf
        v_peak = max(v_peak, abs(xk[2]), abs(xk[3]))
        if err > stop_above:
            break
    return err, v_peak


# --- the reference itself ---------------------------------------------------------------------


def test_reference_conserves_energy():
    frictionless = DfkiPlant()
    x = np.array([2.5, 0.4, 0.0, 0.0])
    e0 = frictionless.energy(x)
    drift = 0.0
    for _ in range(2000):
        x = frictionless.rk4(x, 0.0, H)
        drift = max(drift, abs(frictionless.energy(x) - e0))
    scale = frictionless.m1 * frictionless.g * frictionless.r1 + frictionless.m2 * frictionless.g * (
        frictionless.l1 + frictionless.r2
    )
    assert drift < 1e-7 * scale
    # and it moved a lot (a real test of C and M)
    assert abs(x[1] - 0.4) > 0.1 or abs(x[3]) > 1.0


def test_reference_energy_rate_with_torque(plant):
    """dE/dt = dq1 u - F . dq for the reference, by central differences."""
    h = 1e-5
    x = np.array([0.5, -0.3, 1.0, 2.0])
    xs = [x]
    for _ in range(400):
        xs.append(plant.rk4(xs[-1], 1.2, h))
    E = np.array([plant.energy(s) for s in xs])
    rate = (E[2:] - E[:-2]) / (2 * h)
    power = np.array([s[2] * 1.2 - plant.friction_vector(s[2], s[3]) @ s[2:] for s in xs[1:-1]])
    assert np.abs(rate - power).max() < 1e-6


def test_reference_hanging_is_stable_equilibrium(plant):
    np.testing.assert_allclose(plant.rhs(np.zeros(4), 0.0), 0.0, atol=1e-15)
    # gravity pulls back towards q1 = 0 and the upright is an equilibrium too
    assert plant.rhs(np.array([0.1, 0.0, 0.0, 0.0]), 0.0)[2] < 0
    np.testing.assert_allclose(plant.rhs(np.array([PI, 0.0, 0.0, 0.0]), 0.0), 0.0, atol=1e-12)


def test_preset_matches_reference_mass_and_gravity(plant):
    """Static check before the trajectories: our M and G in their coordinates."""
    p = kernel.model_vector(PRESETS["dfki_c1"].theta, np.zeros((2, 6)))
    rng = np.random.default_rng(7)
    for _ in range(50):
        x = rng.uniform([-4, -4, -10, -10], [4, 4, 10, 10])
        u = rng.uniform(-6, 6)
        ref = DfkiPlant().rhs(x, u)
        ours = kernel.rhs(to_ours(x), u, 0.0, p)
        np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-9)


# --- the comparison ---------------------------------------------------------------------------


@pytest.mark.parametrize("start", list(STARTS.values()), ids=list(STARTS))
def test_kernel_matches_dfki_plant(plant, our_model, start):
    err, v_peak = max_angle_error(plant, our_model, start)
    assert err < 1e-5
    assert v_peak > 5.0  # the torque signal drove a substantial motion


def test_comparison_detects_wrong_gravity_sign(plant, our_model):
    wrong = replace(plant, gravity_sign=-1.0)
    for start in STARTS.values():
        err, _ = max_angle_error(wrong, our_model, start, stop_above=1e-2)
        assert err > 1e-3


def test_comparison_detects_com_inertias_used_as_joint_inertias(plant, our_model):
    preset = PRESETS["dfki_c1"]
    wrong = replace(plant, I1=preset.I1, I2=preset.I2)
    assert wrong.I1 < plant.I1 and wrong.I2 < plant.I2
    for start in STARTS.values():
        err, _ = max_angle_error(wrong, our_model, start, stop_above=1e-2)
        assert err > 1e-3


def test_comparison_detects_joint_inertias_used_as_com_inertias(plant):
    """The converse mistake on our side: a preset that forgot I_com = I_joint - m r^2."""
    preset = PRESETS["dfki_c1"]
    wrong_preset = preset.replace(I1=plant.I1, I2=plant.I2)
    friction = np.array([[0, 0, 0, 0, 0, 0.001], [0, 0, 0, 0, 0, 0.001]], dtype=np.float64)
    p_wrong = kernel.model_vector(wrong_preset.theta, friction)
    for start in STARTS.values():
        err, _ = max_angle_error(plant, p_wrong, start, stop_above=1e-2)
        assert err > 1e-3


@pytest.mark.parametrize("start", list(STARTS.values()), ids=list(STARTS))
def test_env_matches_dfki_plant(plant, start):
    """The same comparison through PendubotEnv: preset "dfki_c1", viscous friction only, torque
    held for 1 ms (control_dt = sim_dt = 1 ms), 6 N m limit; actions are torques / limit."""
    from pendubot_gym import PendubotEnv

    viscous = (0.0, 0.0, 0.0, 0.0, 0.0, 0.001)
    env = PendubotEnv(params="dfki_c1", friction={"actuated": viscous, "unactuated": viscous},
                      torque_limit=6.0, control_dt=H, sim_dt=H, max_velocity=1e3)
    xr = np.array(start, dtype=np.float64)
    _, info = env.reset(seed=0, options={"state": to_ours(xr)})
    assert env.episode.n_substeps == 1
    err = 0.0
    for i in range(N_STEPS):
        u = torque(i * H)
        xr = plant.rk4(xr, u, H)
        _, _, terminated, _, info = env.step(np.array([u / 6.0]))
        assert not terminated
        err = max(err, float(np.abs(to_ours(xr)[:2] - info["state"][:2]).max()))
    assert err < 1e-5
