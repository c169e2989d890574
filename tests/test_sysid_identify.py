"""Identification: the regressor against the kernel, synthetic truth, env data, the real excerpt."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.model_file import ModelFile
from pendubot_gym.dynamics.params import PRESETS
from pendubot_gym.sysid import load_recording, record_episode
from pendubot_gym.sysid.derivatives import smooth
from pendubot_gym.sysid.evaluate import rollout_errors
from pendubot_gym.sysid.identify import (
    BASE_NAMES,
    FrictionShape,
    _Design,
    base_to_model_vector,
    base_to_params,
    identify,
    params_to_base,
)
from pendubot_gym.sysid.synthetic import multisine, synthetic_recording

HW = PRESETS["dfki_c1_hw"]
ROOT = Path(__file__).resolve().parents[1]
EXCERPT = Path(__file__).parent / "data" / "dfki_c1_excerpt" / "20230629-143601_rows1500-2099.csv"


def true_base(params) -> dict[str, float]:
    return params_to_base(params)


@pytest.fixture(scope="module")
def truth() -> ModelFile:
    """A known rig near DFKI's C.1: other masses and inertias, a larger elbow rotor, friction on
    both joints, a 4 ms actuation delay."""
    params = HW.replace(m2=HW.m2 * 1.1, I1=HW.I1 * 0.9, I2=HW.I2 * 1.15, Ir2=HW.Ir2 * 1.5)
    friction = np.array([[0, 0, 0, 0.18, 80.0, 0.008], [0, 0, 0, 0.12, 120.0, 0.004]])
    return ModelFile(params, friction, 0.004, "truth")


@pytest.fixture(scope="module")
def synthetic(truth):
    """Two training recordings and a held-out one: jittered samples (some 3.5 ms), angle noise
    2e-4 rad and 14-bit encoder quantisation, torques on both joints."""
    rng = np.random.default_rng(7)
    train = [synthetic_recording(truth, 5.0, rng, name=f"train{i}") for i in range(2)]
    return train, [synthetic_recording(truth, 4.0, rng, name="test")]


def test_regressor_is_the_kernels_inverse_dynamics(truth, synthetic):
    """The linear-in-parameters rows times the base parameters equal the kernel's inverse
    dynamics (the one implementation of M, C, G) of the same model, friction included."""
    train, _ = synthetic
    sm = [smooth(r, 20.0) for r in train]
    design = _Design(sm, HW.l1, HW.g, True, 0.05, 0.5, parallel_cutoff=None)
    base = true_base(truth.params)
    shapes = (FrictionShape(80.0, 0.1), FrictionShape(120.0))
    x = np.array([base[n] for n in design.base_names] + [0.03, 0.18, 0.008, 0.0, 0.12, 0.004])
    aa, au = design.matrix(shapes)
    friction = np.vstack([shapes[0].coefficients(0.03, 0.18, 0.008), shapes[1].coefficients(0.0, 0.12, 0.004)])
    p = base_to_model_vector(base, friction, HW.l1, HW.g)
    states = np.vstack([np.column_stack([s.q, s.dq])[m] for s, m in zip(sm, design.masks, strict=True)])
    ddq = np.vstack([s.ddq[m] for s, m in zip(sm, design.masks, strict=True)])
    tau = kernel.inverse_dynamics_batch(states, ddq, p)
    np.testing.assert_allclose(aa @ x, tau[:, 0], rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(au @ x, tau[:, 1], rtol=1e-9, atol=1e-10)
    # the physical mapping (with the true masses as the prior) has the same dynamics as the
    # canonical split and gives back the true inertias
    params, notes = base_to_params(base, truth.params)
    p2 = kernel.model_vector(params.theta, friction, params.rotor)
    rng = np.random.default_rng(0)
    for xi in rng.uniform([-3, -3, -5, -5], [3, 3, 5, 5], (20, 4)):
        np.testing.assert_allclose(kernel.accelerations(*xi, 0.3, -0.1, p), kernel.accelerations(*xi, 0.3, -0.1, p2),
                                   rtol=1e-9, atol=1e-9)
    assert notes == []
    np.testing.assert_allclose([params.Ir2, params.I1, params.I2], [truth.params.Ir2, truth.params.I1, truth.params.I2],
                               rtol=1e-9)


def test_physical_mapping_moves_a_mass_or_refuses():
    base = true_base(HW)
    # a prior whose m2 puts link 2's centre of mass beyond its end: m2 moves, dynamics kept
    params, notes = base_to_params(base, HW.replace(m2=0.3))
    assert params.m2 > 0.3 and params.lc2 <= params.l2 and any("m2 moved" in n for n in notes)
    np.testing.assert_allclose(true_base(params)["M11"], base["M11"], rtol=1e-9)
    with pytest.raises(ValueError, match="link 1's inertia|masses"):
        base_to_params({**base, "M11": 0.01}, HW)


def test_synthetic_truth_least_squares_stage(truth, synthetic):
    """Without the refinement: base parameters within 2.5 % (the elbow rotor's share within 10 %;
    the friction sharpness is only as fine as its grid here), Coulomb levels within 3 %, viscous
    within 0.002 N m s, delay within 1 ms, no spurious hump."""
    train, _ = synthetic
    res = identify(train, prior=HW, refine=False, bootstrap=30)
    tb = true_base(truth.params)
    for k, v in tb.items():
        assert res.base[k] == pytest.approx(v, rel=0.10 if k == "dM22" else 0.025), k
        assert 0 < res.std[k] < 0.2 * abs(v), k
    np.testing.assert_allclose(res.friction[:, 3], truth.friction[:, 3], rtol=0.03)
    np.testing.assert_allclose(res.friction[:, 5], truth.friction[:, 5], atol=0.002)
    assert np.all(res.friction[:, 0] == 0.0)
    assert abs(res.delay - truth.actuation_delay) <= 0.001
    assert res.warnings == []


def test_synthetic_truth_refined_reaches_the_noise_floor(truth, synthetic):
    """With the simulation-error refinement: base parameters within 0.5 %, Coulomb levels within
    1 %, sharpness within 15 %, delay within 0.3 ms; on the held-out recording the fitted model's
    RMS angle error is within 10 % of the generating model's own (its noise floor: the same
    filtered start states and torques) at 0.1, 0.25 and 0.5 s -- and far below the least-squares
    stage's at 0.5 s."""
    train, test = synthetic
    res = identify(train, prior=HW, refine_stride=0.25, refine_max_nfev=8, bootstrap=0)
    for k, v in true_base(truth.params).items():
        assert res.base[k] == pytest.approx(v, rel=0.005 if k != "dM22" else 0.03), k
    np.testing.assert_allclose(res.friction[:, 3], truth.friction[:, 3], rtol=0.01)
    np.testing.assert_allclose(res.friction[:, 4], truth.friction[:, 4], rtol=0.15)
    # the regression's humps entered the refinement, which found them negligible and dropped them
    assert np.all(res.friction[:, :3] == 0.0)
    assert abs(res.delay - truth.actuation_delay) <= 3e-4
    sm = [smooth(r, 8.0) for r in test]
    horizons = (0.1, 0.25, 0.5)
    fitted = rollout_errors(res.model(), sm, horizons=horizons)
    floor = rollout_errors(truth, sm, horizons=horizons)
    for h in horizons:
        assert fitted.rms[h] <= 1.1 * floor.rms[h], (h, fitted.rms[h], floor.rms[h])
    ls = rollout_errors(identify(train, prior=HW, refine=False, bootstrap=0).model(), sm, horizons=horizons)
    assert fitted.rms[0.5] < 0.7 * ls.rms[0.5]
    # a model 5 % off in every inertia is far above the floor: the comparison can fail
    tp = truth.params
    off = ModelFile(tp.replace(I1=tp.I1 * 1.05, I2=tp.I2 * 1.05, m2=tp.m2 * 1.05), truth.friction,
                    truth.actuation_delay)
    assert rollout_errors(off, sm, horizons=horizons).rms[0.5] > 1.5 * floor.rms[0.5]


def test_synthetic_stiction_hump_is_kept_by_the_refinement(truth):
    """A rig whose elbow has a Stribeck hump (static friction above the Coulomb level, eq. (7)'s
    g1..g3): the refinement keeps and tunes it -- hump within 10 %, sharpness within 15 % -- and the
    held-out rollouts stay within 15 % (0.1, 0.25 s) and 20 % (0.5 s) of the generating model's own
    error; the same fit with the hump left out is worse at 0.5 s."""
    humped = ModelFile(truth.params, np.array([[0, 0, 0, 0.18, 80.0, 0.008], [0.3, 100.0, 30.0, 0.12, 100.0, 0.004]]),
                       truth.actuation_delay, "humped")
    rng = np.random.default_rng(7)
    train = [synthetic_recording(humped, 5.0, rng, name=f"train{i}") for i in range(2)]
    test = [synthetic_recording(humped, 4.0, rng, name="test")]
    res = identify(train, prior=HW, refine_stride=0.25, refine_max_nfev=8, bootstrap=0)
    assert res.shapes[1].ratio == pytest.approx(0.3) and res.shapes[0].ratio is None
    assert res.friction[1, 0] == pytest.approx(0.3, rel=0.1)
    assert res.friction[1, 4] == pytest.approx(100.0, rel=0.15)
    sm = [smooth(r, 8.0) for r in test]
    fitted = rollout_errors(res.model(), sm, horizons=(0.1, 0.25, 0.5))
    floor = rollout_errors(humped, sm, horizons=(0.1, 0.25, 0.5))
    for h, tol in ((0.1, 1.15), (0.25, 1.15), (0.5, 1.2)):
        assert fitted.rms[h] <= tol * floor.rms[h], (h, fitted.rms[h], floor.rms[h])
    plain = ModelFile(res.params, res.friction * np.array([0, 1, 1, 1, 1, 1]), res.delay)
    assert rollout_errors(plain, sm, horizons=(0.5,)).rms[0.5] > 1.3 * fitted.rms[0.5]


def test_refine_warmup_must_be_positive(synthetic):
    with pytest.raises(ValueError, match="refine_warmup"):
        identify(synthetic[0], prior=HW, refine_warmup=(0.0,), bootstrap=0)
    with pytest.raises(ValueError, match="refine_state_cutoff"):
        identify(synthetic[0], prior=HW, refine_state_cutoff=-1.0, bootstrap=0)


def test_env_recordings_identified_with_a_passive_elbow():
    """Data generated by the env itself (record_episode): shoulder torque only (a passive elbow),
    angle noise, friction on both joints. With the refinement, the rigid body within 0.5 %, both
    Coulomb levels within 2 % (the elbow's is seen only through the coupling), no delay."""
    friction = {"actuated": (0.0, 0.0, 0.0, 0.12, 60.0, 0.004), "unactuated": (0.0, 0.0, 0.0, 0.03, 60.0, 0.001)}
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", params="dfki_c1_hw", friction=friction, control_dt=0.002,
                   torque_limit=6.0, measurement_noise=(2e-4, 0.0), max_episode_steps=10_000)
    rng = np.random.default_rng(3)
    recs = []
    for i in range(2):
        t = 0.002 * np.arange(3000)
        actions = (multisine(t, 0.9, rng, band=(0.3, 2.0)) / 6.0).astype(np.float32)[:, None]
        recs.append(record_episode(env, actions, seed=i, name=f"env{i}"))
    res = identify(recs, prior=HW, refine_stride=0.25, refine_max_nfev=8, bootstrap=0)
    for k, v in true_base(HW).items():
        assert res.base[k] == pytest.approx(v, rel=0.02 if k == "dM22" else 0.005), k
    np.testing.assert_allclose(res.friction[:, 3], [0.12, 0.03], rtol=0.02)
    assert res.delay == pytest.approx(0.0, abs=3e-4)


def test_identifiability_warning_names_an_unexcited_term(truth):
    """Slow motion (small torques) barely moves the viscous friction: the warning names it."""
    rng = np.random.default_rng(11)
    recs = [synthetic_recording(truth, 5.0, rng, amplitude=(0.25, 0.15), name=f"slow{i}") for i in range(2)]
    res = identify(recs, prior=HW, refine=False, bootstrap=50)
    assert any(w.startswith("g6_") and "do not excite" in w for w in res.warnings), res.warnings


def test_bad_input_is_refused():
    rec = load_recording(EXCERPT)
    with pytest.raises(ValueError, match="at least one"):
        identify([])
    with pytest.raises(ValueError, match="torque must be"):
        identify([rec], torque="applied")
    from pendubot_gym.sysid import Recording

    no_meas = Recording(rec.t, rec.q, rec.tau_cmd)
    with pytest.raises(ValueError, match="no measured torque"):
        identify([no_meas], torque="measured")


def test_fixed_rigid_body_is_kept_and_only_friction_and_delay_are_fitted():
    """``fixed``: base parameters from the prior (e.g. a CAD model), the rest fitted; on the real
    excerpt (1.2 s, too short to determine the rigid body) the fitted friction predicts the
    recording's own rows better than none at all."""
    rec = load_recording(EXCERPT)
    res = identify([rec], prior="dfki_c1_hw", fixed=BASE_NAMES, refine_horizon=0.25, refine_stride=0.1,
                   refine_max_nfev=5, bootstrap=0, edge=0.03)
    assert res.base == pytest.approx(params_to_base(HW), rel=1e-12)
    assert not any(w.startswith(("M11", "M12", "dM22", "m2lc2", "th4")) for w in res.warnings)
    sm = [smooth(rec, 8.0)]
    fitted = rollout_errors(res.model(), sm, horizons=(0.1, 0.25), stride=0.05, margin=0.03)
    frictionless = rollout_errors(ModelFile(HW, np.zeros((2, 6))), sm, horizons=(0.1, 0.25), stride=0.05, margin=0.03)
    assert fitted.rms[0.25] < 0.5 * frictionless.rms[0.25]
    with pytest.raises(ValueError, match="fixed: unknown"):
        identify([rec], fixed=("I1",))
