"""RealAIGym's deterministic robustness categories (model parameters, torque response, delay),
run for run: the batched protocol on the kernel against their simulator written out here from
their code's equations (their coordinates and plant, friction ``b v + cf atan(100 v)`` with
numpy's ``arctan``, RK4 of 2 ms with the torque held, the torque response from the torque applied
last, positions and velocities measured ``int(d / dt)`` steps late), under the shipped policies."""

from __future__ import annotations

import numpy as np
import pytest

from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.benchmarks.realaigym import scoring as sc
from pendubot_gym.dynamics import realaigym_params as pl

DETERMINISTIC = ("model", "u_responsiveness", "delay")


def their_simulator(policy, runs: list[rp.Run]) -> np.ndarray:
    """Final states ``(B, 4)`` (their coordinates) of ``runs`` in their simulator, batched over
    the runs with numpy, from hanging at rest for their 5000 steps."""
    names = ("m1", "m2", "l1", "r1", "r2", "I1", "I2", "Ir", "gr", "g", "b1", "b2", "cf1", "cf2")
    a = {k: np.array([getattr(r.params, k) for r in runs]) for k in names}
    k_resp = np.array([r.u_response for r in runs])
    delay = np.array([r.delay_steps if r.delay_mode == "posvel" else 0 for r in runs])

    def rhs(x, u):
        q1, q2, v1, v2 = x.T
        m1, m2, l1, r1, r2, i1, i2, ir, gr, g = (a[k] for k in names[:10])
        c2, s2 = np.cos(q2), np.sin(q2)
        m11 = i1 + i2 + m2 * l1 ** 2 + 2 * m2 * l1 * r2 * c2 + gr ** 2 * ir + ir
        m12 = i2 + m2 * l1 * r2 * c2 - gr * ir
        m22 = i2 + gr ** 2 * ir
        c_v1 = -2 * m2 * l1 * r2 * s2 * v2 * v1 - m2 * l1 * r2 * s2 * v2 * v2
        c_v2 = m2 * l1 * r2 * s2 * v1 * v1
        g1 = -m1 * g * r1 * np.sin(q1) - m2 * g * (l1 * np.sin(q1) + r2 * np.sin(q1 + q2))
        g2 = -m2 * g * r2 * np.sin(q1 + q2)
        f1 = a["b1"] * v1 + a["cf1"] * np.arctan(100 * v1)
        f2 = a["b2"] * v2 + a["cf2"] * np.arctan(100 * v2)
        r1_, r2_ = g1 + u - c_v1 - f1, g2 - c_v2 - f2  # B = diag(1, 0): the elbow gets nothing
        det = m11 * m22 - m12 * m12
        return np.stack([v1, v2, (m22 * r1_ - m12 * r2_) / det, (m11 * r2_ - m12 * r1_) / det], axis=1)

    n = len(runs)
    x = np.zeros((n, 4))
    history = [x.copy()]
    u_last = np.zeros(n)
    policy.reset()
    state, start = None, np.ones(n, dtype=bool)
    rows = np.arange(n)
    for _ in range(rp.their_times().size - 1):
        stacked = np.array(history[-(delay.max() + 1):])  # the last states, oldest first
        meas = stacked[np.maximum(stacked.shape[0] - 1 - delay, 0), rows]
        act, state = policy.predict(rp._observation(pl.to_ours(meas)), state=state, episode_start=start)
        start[:] = False
        u_cmd = np.clip(np.asarray(act, dtype=np.float64).reshape(n), -1.0, 1.0) * 6.0
        u = np.clip(u_last + k_resp * (u_cmd - u_last), -6.0, 6.0)
        k1 = rhs(x, u)
        k2 = rhs(x + 0.001 * k1, u)
        k3 = rhs(x + 0.001 * k2, u)
        k4 = rhs(x + 0.002 * k3, u)
        x = x + 0.002 * (k1 + 2 * (k2 + k3) + k4) / 6.0
        u_last = u
        history.append(x.copy())
        del history[:-41]
    return x


@pytest.fixture(scope="module")
def runs():
    return [r for r in rp.robustness_runs(0) if r.category in DETERMINISTIC]


@pytest.mark.slow
@pytest.mark.parametrize("spec", ["reference", "models/realaigym_trajopt_tvlqr", "models/realaigym_residual_ppo"])
def test_deterministic_categories_equal_their_simulator_run_for_run(spec, runs):
    """Every run of the model (all ten parameters, Coulomb friction included), torque-response and
    delay categories succeeds here exactly when it succeeds in their simulator, so these category
    scores are theirs; most runs end in the same state to rounding (a run that limit-cycles at the
    top ends elsewhere on its cycle in each, both inside the box)."""
    policy = rp.make_policy(spec)
    theirs = their_simulator(policy, runs)
    ours = rp.simulate(policy, runs)
    assert not ours.diverged.any()
    assert ours.success.tolist() == rp.final_state_success(theirs).tolist()
    both = rp.final_state_success(theirs) & ours.success
    assert np.median(np.abs(ours.x_final[both] - theirs[both]).max(axis=1)) < 1e-6
    if spec == "models/realaigym_residual_ppo":
        # the run a two-tanh fit of their law failed, which their own code passes
        i = next(i for i, r in enumerate(runs) if r.sub == "cf2" and abs(r.level + 0.14) < 1e-12)
        assert ours.success[i]


def test_swingup_time_of_a_run_cut_short_is_infinite():
    """Their rule: a trajectory that ends before 0.99 t_final has an infinite swing-up time, so no
    success and score 0 (v1 too, not NaN); from 0.99 t_final on the time is the usual one."""
    t = np.arange(0.0, 9.9, 0.002)  # ends at 9.898 s < 9.9 s
    x = np.zeros((t.size, 4))
    x[100:, 0] = np.pi  # up from 0.2 s
    u = np.zeros((t.size, 2))
    u[:, 0] = 0.1
    assert sc.swingup_time(t, x)[()] == pytest.approx(0.2)  # no t_final: any length
    cut = sc.score_trajectory(t, x, u, t_final=10.0)
    assert cut["swingup_time"] == np.inf and cut["success"] == 0.0
    assert cut["score_v2_simulation"] == 0.0 and cut["score_v1"] == 0.0 and cut["score_v2_real_hardware"] == 0.0
    t2 = np.arange(0.0, 9.902, 0.002)  # ends at 9.9 s: long enough
    x2 = np.zeros((t2.size, 4))
    x2[100:, 0] = np.pi
    full = sc.score_trajectory(t2, x2, np.zeros((t2.size, 2)), t_final=10.0)
    assert full["swingup_time"] == pytest.approx(0.2) and full["success"] == 1.0
    # batched: only the short rows become infinite
    both = sc.swingup_time(np.stack([t2, np.minimum(t2, 9.0)]), np.stack([x2, x2]), t_final=10.0)
    assert both[0] == pytest.approx(0.2) and both[1] == np.inf
    with pytest.raises(ValueError, match="t_final"):
        sc.swingup_time(t, x, t_final=0.0)
    # the simulation benchmark scores with their t_final: its 5000 samples reach 9.998 s
    assert rp.T_FINAL == 10.0 and rp.their_times()[4999] >= 0.99 * rp.T_FINAL
