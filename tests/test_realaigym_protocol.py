"""RealAIGym's benchmarks (pendubot_gym.benchmarks.realaigym.protocol): their simulator's semantics, the
batched loop against the one-run-at-a-time reference loop, the plant against their equations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.policy import Policy
from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.benchmarks.realaigym import scoring as sc
from pendubot_gym.dynamics import friction, kernel
from pendubot_gym.dynamics import realaigym_params as pl

N_STEPS = 5000


class Probe(Policy):
    """A stateless test policy: a fixed torque schedule (fraction of the limit per step), and it
    records every observation it is shown."""

    def __init__(self, schedule):
        self.schedule = np.asarray(schedule, dtype=np.float64)
        self.seen: list[np.ndarray] = []

    def reset(self):
        self.seen = []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs)
        k = len(self.seen)
        self.seen.append(obs.copy())
        a = np.full((obs.shape[0], 1), self.schedule[k % self.schedule.size], dtype=np.float32)
        return a, None


def test_their_times():
    t = rp.their_times()
    assert t.size == N_STEPS + 1 and t[0] == 0.0 and t[-1] > 10.0 - 1e-9
    assert np.allclose(np.diff(t), 0.002)
    idx = np.array([int(v / rp.DT) for v in t[:-1]])
    # their perturbation index lags the step index at most of the steps (accumulated time)
    assert np.all((idx == np.arange(N_STEPS)) | (idx == np.arange(N_STEPS) - 1))
    assert (idx != np.arange(N_STEPS)).sum() > 1000


def test_run_counts_and_levels():
    runs = rp.robustness_runs(0)
    counts = {c: sum(r.category == c for r in runs) for c in rp.CATEGORIES}
    assert counts == {"model": 210, "measurement_noise": 210, "u_noise": 210, "u_responsiveness": 21,
                      "delay": 21, "perturbation": 50}
    assert len(rp.robustness_runs(0, include_rotor_inertia=False)) == 722 - 21
    assert [r.delay_steps for r in runs if r.category == "delay"] == list(range(21))
    subs = sorted({r.sub for r in runs if r.category == "model"})
    assert subs == sorted(rp.MODEL_PARAMETERS)
    ir = [r for r in runs if r.sub == "Ir"]
    assert [r.params.Ir for r in ir] == pytest.approx(np.linspace(0, 1e-4, 21)) and {r.params.gr for r in ir} == {6.0}
    lev = rp.model_levels()
    assert lev["cf1"][0] == -0.2 and lev["b2"][-1] == 0.1 and lev["Ir"][-1] == 1e-4
    assert lev["m2"][10] == pytest.approx(pl.LEADERBOARD.m2) and lev["m2"][0] == pytest.approx(0.75 * pl.LEADERBOARD.m2)
    # seeds are distinct and reproducible
    seeds = [r.seed for r in runs]
    assert len(set(seeds)) == len(seeds) and seeds == [r.seed for r in rp.robustness_runs(0)]
    assert seeds != [r.seed for r in rp.robustness_runs(1)]


def test_model_parameters_change_as_theirs():
    base = pl.LEADERBOARD.theta
    by = {(r.sub, round(r.level, 12)): r for r in rp.robustness_runs(0) if r.category == "model"}
    lev = rp.model_levels()
    th = by[("m1r1", round(lev["m1r1"][-1], 12))].params.theta
    L = pl.LEADERBOARD
    assert th[3] == pytest.approx((1.25 * L.m1 * L.r1 + L.m2 * L.l1) * L.g, rel=1e-12)
    assert np.allclose(th[[0, 1, 2, 4]], base[[0, 1, 2, 4]])  # only th4 = (m1 r1 + m2 l1) g moves
    th = by[("m2", round(lev["m2"][0], 12))].params.theta  # m2 scaled, r2 kept: th1, th3, th4, th5 move
    assert th[1] == base[1] and not np.isclose(th[2], base[2]) and not np.isclose(th[0], base[0])
    th = by[("m2r2", round(lev["m2r2"][0], 12))].params.theta
    assert th[0] == base[0] and th[2] == pytest.approx(0.75 * base[2]) and th[4] == pytest.approx(0.75 * base[4])
    fr = by[("cf2", -0.2)].params.friction
    assert fr[0].tolist() == [0, 0, 0, 0, 100, 0] and fr[1].tolist() == [0, 0, 0, -0.2, 100, 0]  # their law
    assert pl.LEADERBOARD.replace(b1=-0.1).friction[0].tolist() == [0, 0, 0, 0, 100, -0.1]


def test_final_state_success_wraps_like_theirs():
    ok = rp.final_state_success
    assert ok(np.array([np.pi, 0, 0, 0])) and ok(np.array([np.pi + 4 * np.pi, 2 * np.pi, 0.9, -0.9]))
    assert ok(np.array([-np.pi, 0.3, 0, 0]))
    assert not ok(np.array([np.pi + 0.35, 0, 0, 0]))  # strict
    assert not ok(np.array([np.pi, 0, 1.0, 0])) and not ok(np.array([np.nan, 0, 0, 0]))
    assert not ok(np.array([0.0, 0, 0, 0]))


def test_perturbation_profiles_follow_their_generator():
    prof = rp.perturbation_profiles(50, seed=3)
    mu, sig, amp, tq = prof["mu"], prof["sigma"], prof["amplitude"], prof["torque"]
    assert mu.shape == (50, 2, 3) and tq.shape == (50, 2, N_STEPS)
    centres = np.sort(mu.reshape(50, 6), axis=1)
    gaps = np.diff(centres, axis=1)
    assert np.all(gaps >= 1.0) and np.all(gaps <= 1.5) and np.all(centres[:, 0] >= 1.0) and np.all(centres[:, 0] <= 1.5)
    assert np.all((sig >= 0.05) & (sig <= 0.1))
    assert np.all((np.abs(amp) >= 0.5) & (np.abs(amp) <= 5.0))
    assert (amp > 0).any() and (amp < 0).any()
    # both joints get pulses, a joint's torque is the sum of its Gaussians
    assert len({tuple(np.sort(m.ravel())) for m in mu}) == 50
    t = np.arange(0, 10, 0.002)
    j = amp[7, 1, 2] * np.exp(-((t - mu[7, 1, 2]) ** 2) / (2 * sig[7, 1, 2] ** 2))
    assert np.all(np.abs(tq[7, 1]) >= 0) and np.abs(tq[7, 1] - j).max() < np.abs(amp[7, 1, :2]).sum() + 1e-12
    i = np.argmin(np.abs(t - mu[7, 1, 2]))
    assert tq[7, 1, i] == pytest.approx(amp[7, 1, 2], abs=0.05 * abs(amp[7, 1, 2]) + 1e-3)
    # reproducible, seed-dependent
    assert np.array_equal(rp.perturbation_profiles(50, seed=3)["torque"], tq)
    assert not np.array_equal(rp.perturbation_profiles(50, seed=4)["mu"], mu)


def test_delay_and_noise_reach_the_policy_as_theirs():
    sched = 0.3 * np.sin(np.arange(N_STEPS) * 0.01)
    d = 7
    runs = [rp.Run("delay", 0.0, params=pl.LEADERBOARD),
            rp.Run("delay", 0.014, params=pl.LEADERBOARD, delay=0.014, delay_mode="posvel"),
            rp.Run("measurement_noise", 0.3, params=pl.LEADERBOARD, meas_sigma=0.3, seed=11)]
    assert runs[1].delay_steps == d
    probe = Probe(sched)
    out = rp.simulate(probe, runs, record=True)
    seen = np.stack(probe.seen)  # (N, 3, 6)
    x = pl.to_ours(out.x)  # true states (3, N + 1, 4)
    # the same commands give the same true motion in all three runs (the plant ignores the measurement)
    assert np.array_equal(x[0], x[1]) and np.array_equal(x[0], x[2])
    assert np.allclose(seen[:, 0, 4:], x[0, :-1, 2:], atol=1e-6)
    # delayed: step k sees the state of step k - 7 (the start before that)
    back = np.maximum(np.arange(N_STEPS) - d, 0)
    assert np.allclose(seen[:, 1, 4:], x[1, back, 2:], atol=1e-6)
    assert np.allclose(seen[:, 1, 1], np.sin(x[1, back, 0]), atol=1e-6)
    # noise on the speeds only: N(0, 0.3), the run's own normals
    err = seen[:, 2, 4:] - x[2, :-1, 2:]
    assert np.allclose(seen[:, 2, :4], seen[:, 0, :4])
    assert err.std() == pytest.approx(0.3, rel=0.05)
    nv, _ = rp._run_normals(runs[2], N_STEPS)
    assert np.allclose(err, 0.3 * nv, atol=1e-5)


def test_torque_response_noise_clip_and_perturbation_as_theirs():
    sched = np.where(np.arange(N_STEPS) % 400 < 200, 1.0, -0.2)
    pert = np.zeros((2, N_STEPS))
    pert[0, 1000:1010] = 2.0
    pert[1, 3000:3100] = 3.0  # elbow pulse: recorded, never applied (their B = diag(1, 0))
    runs = [rp.Run("u_responsiveness", 0.5, params=pl.LEADERBOARD, u_response=0.5),
            rp.Run("u_noise", 0.4, params=pl.LEADERBOARD, u_sigma=0.4, seed=5),
            rp.Run("perturbation", 0.0, params=pl.LEADERBOARD, perturbation=pert)]
    out = rp.simulate(Probe(sched), runs, record=True)
    u, uc = out.u, out.u_con
    assert np.array_equal(uc[:, :, 0], np.tile(6.0 * sched.astype(np.float32).astype(np.float64), (3, 1)))
    # response: u_k = u_{k-1} + k (u_cmd - u_{k-1}), from 0
    want = np.zeros(N_STEPS)
    last = 0.0
    for k in range(N_STEPS):
        last = last + 0.5 * (uc[0, k, 0] - last)
        want[k] = last
    assert np.allclose(u[0, :, 0], want, atol=1e-12)
    # noise then clip to 6 N m; the elbow's torque is 0
    _, nu = rp._run_normals(runs[1], N_STEPS)
    assert np.allclose(u[1, :, 0], np.clip(uc[1, :, 0] + 0.4 * nu, -6, 6))
    assert np.abs(u[1, :, 0]).max() == 6.0 and np.all(u[:2, :, 1] == 0)
    # the perturbation lands at index int(t / dt), one step late where t lags
    idx = np.array([int(v / rp.DT) for v in rp.their_times()[:-1]])
    assert np.allclose(u[2, :, 0], uc[2, :, 0] + pert[0, idx], atol=1e-12)
    assert np.allclose(u[2, :, 1], pert[1, idx])
    # the elbow pulse changes nothing: same motion as without it
    pert0 = pert.copy()
    pert0[1] = 0.0
    out0 = rp.simulate(Probe(sched), [rp.Run("perturbation", 0.0, params=pl.LEADERBOARD, perturbation=pert0)],
                       record=True)
    assert np.array_equal(out0.x[0], out.x[2])


# -- their plant, written from their equations (their coordinates, inertias about the joints) ------


def their_rhs(x, u1, par: pl.RealAIGymParams, exact_atan=True):
    q1, q2, v1, v2 = x
    m1, m2, l1, r1, r2, I1, I2, g = par.m1, par.m2, par.l1, par.r1, par.r2, par.I1, par.I2, par.g
    c2 = math.cos(q2)
    Ir, gr = par.Ir, par.gr  # their plant.py's motor terms
    M = np.array([[I1 + I2 + m2 * l1**2 + 2 * m2 * l1 * r2 * c2 + gr**2 * Ir + Ir, I2 + m2 * l1 * r2 * c2 - gr * Ir],
                  [I2 + m2 * l1 * r2 * c2 - gr * Ir, I2 + gr**2 * Ir]])
    s2 = math.sin(q2)
    C = np.array([[-2 * m2 * l1 * r2 * s2 * v2, -m2 * l1 * r2 * s2 * v2], [m2 * l1 * r2 * s2 * v1, 0.0]])
    G = np.array([-m1 * g * r1 * math.sin(q1) - m2 * g * (l1 * math.sin(q1) + r2 * math.sin(q1 + q2)),
                  -m2 * g * r2 * math.sin(q1 + q2)])
    if exact_atan:
        F = np.array([par.b1 * v1 + par.cf1 * math.atan(100 * v1), par.b2 * v2 + par.cf2 * math.atan(100 * v2)])
    else:  # the fitted law, from the project's friction module
        F = np.array([float(friction.friction_torque(v1, friction.signed_atan_law_coefficients(par.b1, par.cf1))),
                      float(friction.friction_torque(v2, friction.signed_atan_law_coefficients(par.b2, par.cf2)))])
    acc = np.linalg.solve(M, G + np.array([u1, 0.0]) - C @ np.array([v1, v2]) - F)
    return np.array([v1, v2, acc[0], acc[1]])


def their_rk4(par, torques, exact_atan=True):
    x = np.zeros(4)
    xs = [x.copy()]
    for u in torques:
        k1 = their_rhs(x, u, par, exact_atan)
        k2 = their_rhs(x + 0.001 * k1, u, par, exact_atan)
        k3 = their_rhs(x + 0.001 * k2, u, par, exact_atan)
        k4 = their_rhs(x + 0.002 * k3, u, par, exact_atan)
        x = x + 0.002 * (k1 + 2 * (k2 + k3) + k4) / 6.0
        xs.append(x.copy())
    return np.array(xs)


@pytest.mark.parametrize("change", [{}, {"b1": -0.1, "b2": 0.05}, {"r1": 0.25}, {"m2": 0.47}, {"Ir": 1e-4},
                                    {"Ir": 6.3e-5, "gr": 4.0, "cf2": -0.1}])
def test_plant_matches_their_equations(change):
    par = pl.LEADERBOARD.replace(**change)
    n = 1500
    sched = 0.8 * np.sin(np.arange(n) * 0.006) + 0.2 * np.sign(np.sin(np.arange(n) * 0.05))
    runs = [rp.Run("model", 0.0, params=par)]
    out = rp.simulate(Probe(np.concatenate([sched, np.zeros(N_STEPS - n)])), runs, record=True)
    ref = their_rk4(par, 6.0 * sched.astype(np.float32).astype(np.float64))
    assert np.abs(out.x[0, : n + 1] - ref).max() < 1e-9
    if par.Ir:  # the motor terms matter: without them the motion differs
        assert np.abs(their_rk4(par.replace(Ir=0.0), 6.0 * sched.astype(np.float32).astype(np.float64))
                      - ref).max() > 1e-3


def test_signed_coulomb_law_is_theirs_exactly():
    v = np.linspace(-20, 20, 40001)
    # signed: a negative cf or b flips the law; b is g6 exactly, through the kernel to an ulp
    for b, cf in ((-0.1, -0.2), (0.05, 0.13), (-0.03, 0.0)):
        p = pl.LEADERBOARD.replace(b1=b, cf1=cf, b2=b, cf2=cf).model_vector()
        want = b * v + cf * np.arctan(100 * v)
        got = np.array([kernel.friction_torque(vel, p, 5, p[20]) for vel in v])
        assert np.abs(got - want).max() <= 2 * np.spacing(np.abs(want).max())
    with pytest.raises(ValueError, match="cf must be finite"):
        friction.signed_atan_law_coefficients(0.0, float("nan"))
    # 1 s of forced motion, Coulomb on both joints, follows their exact law (the former two-tanh
    # fit of the law is 0.01 rad off by then: this open-loop motion is chaotic)
    par = pl.LEADERBOARD.replace(cf1=0.2, cf2=-0.2)
    n = 500
    sched = 0.6 * np.sin(np.arange(n) * 0.01)
    torques = 6.0 * sched.astype(np.float32).astype(np.float64)
    exact = their_rk4(par, torques)
    fitted = their_rk4(par, torques, exact_atan=False)
    out = rp.simulate(Probe(np.concatenate([sched, np.zeros(N_STEPS - n)])), [rp.Run("model", 0.2, params=par)],
                     record=True)
    assert np.abs(out.x[0, : n + 1] - exact).max() < 1e-9
    assert np.abs(exact - fitted)[:, :2].max() > 1e-4


def test_rotor_terms_and_bad_params():
    p = pl.C1_MODEL_1_0
    assert p.rotor == pytest.approx([37 * p.Ir, -6 * p.Ir, 36 * p.Ir])
    assert p.model_vector()[17:20] == pytest.approx(p.rotor) and not np.any(pl.LEADERBOARD.model_vector()[17:20])
    with pytest.raises(ValueError, match="params.m1"):
        pl.LEADERBOARD.replace(m1=-1.0)


# -- the batched benchmark against the one-run-at-a-time loop --------------------------------------


@pytest.fixture(scope="module")
def reference():
    return rp.make_policy("reference")


def _sample(runs):
    """Runs of every category at hard levels: elbow Coulomb friction and mass, the largest
    velocity and torque noise, response and delay, a middle delay, two perturbation profiles."""
    def pick(cat, sub="", level=None, repeat=0):
        rows = [r for r in runs if r.category == cat and r.sub == sub and r.repeat == repeat
                and (level is None or np.isclose(r.level, level))]
        return rows[-1]
    return [pick("model", "cf2", -0.2), pick("model", "m2", pl.LEADERBOARD.m2 * 0.75),
            pick("measurement_noise", level=0.5), pick("u_noise", level=1.1), pick("u_responsiveness", level=2.0),
            pick("delay", level=0.04), pick("delay", level=0.02), pick("perturbation", repeat=0),
            pick("perturbation", repeat=37)]


@pytest.fixture(scope="module")
def tracker():
    """The shipped RealAIGym controller's trajectory tracker (stateful, cheap per step)."""
    from pathlib import Path

    from pendubot_gym.policies.controller_folder import TrajectoryPolicy

    return TrajectoryPolicy.load(Path(__file__).resolve().parents[1] / "models" / "realaigym_trajopt_tvlqr")


def their_simulator_loop(policy, run: rp.Run) -> np.ndarray:
    """An independent statement of their ``Simulator``'s loop for one run (lists of past states
    and applied torques, one scalar kernel step per control step, one ``predict`` on a ``(1, 6)``
    observation per step): the final state ``(4,)`` in their coordinates (NaN if it diverged).
    The oracle that the batched :class:`Stepper` (``simulate``) is checked against."""
    times = rp.their_times()
    n_steps = times.size - 1
    p = run.params.model_vector()
    pr = run.params
    noise_v, noise_u = rp._run_normals(run, n_steps)
    n_delay = run.delay_steps + 1
    x = np.array(rp.X0, dtype=np.float64)
    x[0] -= 0.5 * np.pi
    x_values = [x.copy()]
    tau_values: list[np.ndarray] = []
    diverged = False
    policy.reset()
    state, start = None, np.ones(1, dtype=bool)
    for k in range(n_steps):
        t = times[k]
        # get_measurement
        meas = x.copy()
        if n_delay > 1 and run.delay_mode != "None":
            old = x_values[max(-n_delay, -len(x_values))]
            if run.delay_mode == "posvel":
                meas = old.copy()
            else:
                meas[2:] = old[2:]
        if noise_v is not None:
            meas[2:] = meas[2:] + run.meas_sigma * noise_v[k]
        # get_control_u
        action, state = policy.predict(rp._observation(meas[None, :]), state=state, episode_start=start,
                                       deterministic=True)
        start = np.zeros(1, dtype=bool)
        u = np.array([min(max(float(np.asarray(action).reshape(-1)[0]), -1.0), 1.0) * pr.tl1, 0.0])
        # get_real_applied_u
        last = tau_values[-1] if tau_values else np.zeros(2)
        nu = last + run.u_response * (u - last)
        if noise_u is not None:
            nu[0] = nu[0] + run.u_sigma * noise_u[k]
        nu[0] = min(max(nu[0], -pr.tl1), pr.tl1)
        nu[1] = min(max(nu[1], -pr.tl2), pr.tl2)
        i = int(t / rp.DT)
        if run.perturbation is not None and i < run.perturbation.shape[-1]:
            nu[0] += run.perturbation[0, i]
            nu[1] += run.perturbation[1, i]
        # step (their plant: B = diag(1, 0) for the pendubot)
        status = kernel.integrate(x, float(nu[0]), 0.0 if pr.tl2 == 0.0 else float(nu[1]), p, rp.DT, 1, np.inf)
        diverged = diverged or status != kernel.STATUS_OK
        x_values.append(x.copy())
        tau_values.append(nu)
    out = pl.to_theirs(x)
    return np.full(4, np.nan) if diverged else out


def test_batched_equals_reference_loop_on_a_sample(tracker):
    runs = _sample(rp.robustness_runs(0))
    batched = rp.simulate(tracker, runs)
    outcomes = []
    for r in runs:
        x_final = their_simulator_loop(tracker, r)
        outcomes.append(bool(rp.final_state_success(x_final)))
        assert np.allclose(x_final, batched.x_final[runs.index(r)], atol=1e-9, equal_nan=True), r.category
        one = rp.simulate_one(tracker, r)  # a run alone: the batch's numbers, whatever the batch
        np.testing.assert_array_equal(one.x_final[0], batched.x_final[runs.index(r)])
    assert batched.success.tolist() == outcomes
    assert 0 < sum(outcomes) < len(outcomes)  # the sample has both outcomes


def test_robustness_scores_follow_their_rules():
    runs = rp.robustness_runs(0)
    rng = np.random.default_rng(0)
    ok = rng.random(len(runs)) < 0.5
    res = rp.RobustnessResult(runs, ok, np.zeros(len(runs), dtype=bool), 0.0, False)
    sc_ = res.scores()
    for cat in ("measurement_noise", "u_noise"):
        idx = [i for i, r in enumerate(runs) if r.category == cat]
        per_level = ok[idx].reshape(21, 10).mean(axis=1)
        assert sc_[cat] == pytest.approx(np.mean(per_level > 0.5))  # 5 of 10 does not pass
    for cat in ("model", "u_responsiveness", "delay", "perturbation"):
        assert sc_[cat] == pytest.approx(ok[[i for i, r in enumerate(runs) if r.category == cat]].mean())
    assert sc_["overall"] == pytest.approx(np.mean([sc_[c] for c in rp.CATEGORIES]))
    assert res.summary()["complete"] is False


def test_simulation_benchmark_records_and_scores_their_way(reference):
    res = rp.simulation_benchmark(reference)
    assert res["t"].shape == (N_STEPS,) and res["x"].shape == (N_STEPS, 4) and res["u"].shape == (N_STEPS, 2)
    assert np.all(res["u"][:, 1] == 0.0) and np.abs(res["u"][:, 0]).max() <= 6.0
    again = sc.score_trajectory(res["t"], res["x"], res["u"])
    assert again["score_v2_simulation"] == res["score_v2"] and again["score_v1"] == res["score_v1"]
    assert res["success"] == 1.0 and 0.0 < res["score_v2"] < 1.0
    # the reference swings up from hanging at rest and ends within their success box
    assert res["x"][0].tolist() == [0.0, 0.0, 0.0, 0.0]
    assert rp.final_state_success(res["x"][-1])


def _their_rk4_closed_loop(policy, pars: list[pl.RealAIGymParams]) -> np.ndarray:
    """Their plant with their exact ``atan`` law, batched over parameter sets, under ``policy``
    for 5000 steps of 2 ms from hanging at rest (no imperfections): final states, their coordinates."""
    a = {k: np.array([getattr(p, k) for p in pars]) for k in ("m1", "m2", "l1", "r1", "r2", "I1", "I2", "g", "b1",
                                                              "b2", "cf1", "cf2")}

    def rhs(x, u):
        q1, q2, v1, v2 = x.T
        m2, l1, r2, g = a["m2"], a["l1"], a["r2"], a["g"]
        c2, h = np.cos(q2), m2 * l1 * r2 * np.sin(q2)
        m11, m12, m22 = a["I1"] + a["I2"] + m2 * l1**2 + 2 * m2 * l1 * r2 * c2, a["I2"] + m2 * l1 * r2 * c2, a["I2"]
        g1 = -a["m1"] * g * a["r1"] * np.sin(q1) - m2 * g * (l1 * np.sin(q1) + r2 * np.sin(q1 + q2))
        g2 = -m2 * g * r2 * np.sin(q1 + q2)
        f1 = g1 + u - (-2 * h * v2 * v1 - h * v2 * v2) - a["b1"] * v1 - a["cf1"] * np.arctan(100 * v1)
        f2 = g2 - h * v1 * v1 - a["b2"] * v2 - a["cf2"] * np.arctan(100 * v2)
        det = m11 * m22 - m12 * m12
        return np.stack([v1, v2, (m22 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det], axis=1)

    x = np.zeros((len(pars), 4))
    policy.reset()
    state, start = None, np.ones(len(pars), dtype=bool)
    for _ in range(N_STEPS):
        act, state = policy.predict(rp._observation(pl.to_ours(x)), state=state, episode_start=start)
        start[:] = False
        u = np.clip(np.asarray(act, dtype=np.float64).reshape(-1), -1.0, 1.0) * 6.0
        k1 = rhs(x, u)
        k2 = rhs(x + 0.001 * k1, u)
        k3 = rhs(x + 0.001 * k2, u)
        k4 = rhs(x + 0.002 * k3, u)
        x = x + 0.002 * (k1 + 2 * (k2 + k3) + k4) / 6.0
    return x


@pytest.mark.parametrize("spec", ["reference", "models/realaigym_trajopt_tvlqr"])
def test_coulomb_runs_have_the_outcomes_of_their_exact_law(spec, reference):
    """The 42 Coulomb-friction runs of the model category (cf1, cf2 from -0.2 to 0.2 N m): the
    successes of the reference and of the shipped controller equal those under their exact atan
    law (all deterministic categories of all shipped policies: tests/test_realaigym_exact.py)."""
    policy = reference if spec == "reference" else rp.make_policy(spec)
    runs = [r for r in rp.robustness_runs(0) if r.sub in ("cf1", "cf2")]
    exact = rp.final_state_success(_their_rk4_closed_loop(policy, [r.params for r in runs]))
    ours = rp.simulate(policy, runs).success
    assert ours.tolist() == exact.tolist()
    assert 0 < exact.sum() < len(runs)
