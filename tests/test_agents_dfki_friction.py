"""The C.1 rig's identified friction on the project's one mapping, and its per-episode randomisation."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from agents.dfki_friction import HARDWARE, hardware_friction, hardware_randomization
from pendubot_gym.benchmarks.comparison import C1_FRICTION
from pendubot_gym.dynamics.friction import atan_law, atan_law_coefficients, atan_law_torque, friction_torque


def test_hardware_values_are_the_one_mapping_of_the_identified_law():
    assert np.array_equal(HARDWARE["actuated"], atan_law_coefficients(1e-3, 0.16))
    assert np.array_equal(HARDWARE["unactuated"], atan_law_coefficients(1e-3, 0.12))
    # the same fit wherever the project applies the law to a plant of the tanh form (the comparison's
    # category); the registered C.1 id runs the law itself (the atan Coulomb form)
    env = gym.make("pendubot_gym/PendubotC1SwingUpFriction-v0")
    assert env.unwrapped.config.coulomb == "atan"
    assert np.array_equal(env.unwrapped.config.friction, [atan_law(1e-3, 0.16), atan_law(1e-3, 0.12)])
    assert all(np.array_equal(C1_FRICTION[j], HARDWARE[j]) for j in HARDWARE)
    # the elbow's level at speed is cf pi/2 (about 0.2 N m), the law DFKI's within 3.2 % of cf
    v = np.linspace(0.0, 20.0, 4001)
    for joint, cf in (("actuated", 0.16), ("unactuated", 0.12)):
        assert np.max(np.abs(friction_torque(v, HARDWARE[joint]) - atan_law_torque(v, 1e-3, cf))) < 0.033 * cf
        assert friction_torque(20.0, HARDWARE[joint]) == pytest.approx(cf * math.pi / 2 + 0.02, rel=0.01)
    doubled = hardware_friction(scale=2.0)["unactuated"]
    assert np.allclose(doubled, atan_law_coefficients(2e-3, 0.24))


def test_randomisation_spec_scales_every_coefficient_of_both_joints():
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", params="dfki_c1", friction=HARDWARE,
                   randomize=hardware_randomization())
    nominal = np.stack([HARDWARE["actuated"], HARDWARE["unactuated"]])
    factors = []
    for seed in range(40):
        _, info = env.reset(seed=seed)
        f = info["friction"]
        assert np.all(f[nominal == 0] == 0)
        factors.append(f[nominal > 0] / nominal[nominal > 0])
    factors = np.array(factors)
    assert factors.min() >= 0.5 and factors.max() <= 2.0
    assert factors.min() < 0.6 and factors.max() > 1.7  # the range is used
    assert np.std(np.log(factors[:, 0] / factors[:, 1])) > 0.1  # independent per coefficient
    assert hardware_randomization(joints=("unactuated",)) == {"friction": {"unactuated": (0.5, 2.0)},
                                                             "distribution": "log-uniform"}
