"""Golden numbers of the code before rotor inertia existed: rotor inertia 0 must change nothing.

``outputs()`` computes, with today's code, trajectories and model terms that the paper's results
rest on (the kernel with and without elbow friction, the batch loops, the single and the
batched env with realism options, the controllers' nominal model and its LQR gains); the
SHA-256 of each one's bytes is stored in ``tests/data/golden_rotor_zero.json``, written by
``python tests/golden_rotor_zero.py`` at commit f9c75b5 (before the rotor terms were added to the
kernel). Those digests hold only on a machine like the one that wrote them (``golden_numbers``
says why), so ``tests/test_kernel.py`` compares fingerprints with tolerances
(``tests/data/golden_rotor_zero_numbers.json``, written by ``python tests/golden_rotor_zero.py
--numbers`` on a machine where today's code reproduced every recorded digest, so they are the old
code's numbers), and checks bit for bit what one run can: the serial and the threaded batch
loops. Regenerate only for a change that is meant to alter these numbers.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import pendubot_gym  # noqa: F401
from agents.balance import LQRBalancer
from agents.model import NominalModel
from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.friction import PAPER_LIKE
from pendubot_gym.dynamics.params import PRESETS

GOLDEN = Path(__file__).parent / "data" / "golden_rotor_zero.json"
NUMBERS = Path(__file__).parent / "data" / "golden_rotor_zero_numbers.json"
ELBOW = np.array([0.002, 100.0, 10.0, 0.002, 100.0, 1e-3])


def _kernel_run(theta, friction, n_calls, h, n_sub) -> np.ndarray:
    p = kernel.model_vector(theta, friction)
    x = np.array([-math.pi / 2 + 0.01, 0.0, 0.0, 0.0])
    out = np.empty((n_calls, 4))
    for k in range(n_calls):
        t = k * h * n_sub
        ua = 1.5 * math.sin(2.1 * t) + 0.8 * math.sin(5.3 * t + 0.4)
        kernel.integrate(x, ua, 0.02 * math.sin(3.0 * t), p, h, n_sub, 1e6)
        out[k] = x
    return out


def _batch_run(parallel: bool) -> np.ndarray:
    rng = np.random.default_rng(21)
    n = 77
    theta = PRESETS["eom2015"].theta
    x = np.ascontiguousarray(rng.uniform([-3, -3, -4, -4], [3, 3, 4, 4], size=(n, 4)))
    f = np.tile(np.array(PAPER_LIKE), (n, 2, 1)) * rng.uniform(0.5, 2.0, (n, 2, 6))
    f[::3, 1] = 0.0
    f[::2, :, 4] = f[::2, :, 1]
    p = np.stack([kernel.model_vector(theta * rng.uniform(0.8, 1.2, 5), fi) for fi in f])
    h = np.full(n, 1e-3)
    n_sub = np.stack([kernel.substeps_for(pi, 0.01, 1e-3) for pi in p])
    out = []
    status = np.empty(n, dtype=np.int64)
    fn = kernel.integrate_batch_parallel if parallel else kernel.integrate_batch
    for _ in range(60):
        fn(x, rng.uniform(-3, 3, n), rng.uniform(-0.05, 0.05, n), p, h, n_sub, 1e3, status)
        out.append(x.copy())
    return np.stack(out)


def _env_run(env_id: str, n_steps: int, seed: int, **kwargs) -> list[np.ndarray]:
    env = gym.make(env_id, **kwargs)
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    obs_all, rew, states = [obs], [], [info["state"]]
    for _ in range(n_steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        obs_all.append(obs)
        rew.append(r)
        states.append(info["state"])
        if term or trunc:
            obs, info = env.reset()
    return [np.stack(obs_all), np.array(rew), np.stack(states)]


def _vector_run() -> list[np.ndarray]:
    env = gym.make_vec("pendubot_gym/PendubotSwingUpRandomized-v0", num_envs=8, torque_noise=0.05)
    obs, info = env.reset(seed=3)
    rng = np.random.default_rng(3)
    obs_all, rew = [obs], []
    for _ in range(300):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, (8, 1)).astype(np.float32))
        obs_all.append(obs)
        rew.append(r)
    return [np.stack(obs_all), np.stack(rew), env.state]


def _model_outputs(preset: str) -> list[np.ndarray]:
    m = NominalModel.from_params(preset, torque_limit=5.0, control_dt=0.01)
    x = np.random.default_rng(4).uniform([-4, -4, -10, -10], [4, 4, 10, 10], (50, 4))
    a, b = m.linearization()
    return [m.terms(x), m.energy(x), a, b]


def lapack_outputs() -> dict[str, np.ndarray]:
    """Results that pass through LAPACK (``expm``, the Riccati solvers): their last bits may
    depend on the machine's BLAS kernels, so they are stored as numbers and compared to 1e-12."""
    out = {}
    for preset in ("eom2015", "dfki_c1"):
        m = NominalModel.from_params(preset, torque_limit=5.0, control_dt=0.01)
        ad, bd = m.discrete_linearization()
        out[f"{preset}_discrete"] = np.concatenate([ad.ravel(), bd.ravel()])
        out[f"{preset}_lqr"] = np.concatenate([LQRBalancer(m).K, LQRBalancer(m, discrete=True).K])
    return out


def outputs() -> dict[str, list[np.ndarray]]:
    """Named lists of arrays, each computed by today's code."""
    eom, dfki = PRESETS["eom2015"].theta, PRESETS["dfki_c1"].theta
    shoulder = np.vstack([PAPER_LIKE, np.zeros(6)])
    return {
        "kernel_eom_shoulder": [_kernel_run(eom, shoulder, 1500, 1e-3, 10)],
        "kernel_eom_both": [_kernel_run(eom, np.vstack([PAPER_LIKE, ELBOW]), 1500, 1e-3, 10)],
        "kernel_dfki_free": [_kernel_run(dfki, np.zeros((2, 6)), 2000, 1e-3, 2)],
        "batch_serial": [_batch_run(False)],
        "batch_parallel": [_batch_run(True)],
        "substeps": [np.array([kernel.substeps_for(kernel.model_vector(th, f), 0.01, 1e-3)
                               for th in (eom, dfki) for f in (shoulder, 3 * shoulder, np.vstack([PAPER_LIKE, ELBOW]))],
                              dtype=np.int64),
                     np.array([kernel.stiffness_bound(kernel.model_vector(th, np.vstack([PAPER_LIKE, ELBOW])))
                               for th in (eom, dfki)])],
        "env_swing_up_randomized": _env_run("pendubot_gym/PendubotSwingUpRandomized-v0", 600, 7),
        "env_balance_realism": _env_run("pendubot_gym/PendubotBalanceRandomized-v0", 400, 11,
                                        measurement_noise=(0.001, 0.01), torque_noise=0.05, delay=2,
                                        torque_response=0.5, friction={"unactuated": ELBOW}),
        "env_dfki_filter": _env_run("pendubot_gym/PendubotSwingUp-v0", 500, 5, params="dfki_c1",
                                    control_dt=0.002, velocity_filter=True, max_episode_steps=5000),
        "vector_env": _vector_run(),
        "model_eom2015": _model_outputs("eom2015"),
        "model_dfki_c1": _model_outputs("dfki_c1"),
    }


def digest(arrays: list[np.ndarray]) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


if __name__ == "__main__":
    if "--numbers" in sys.argv:
        import golden_numbers

        values = outputs()
        golden_numbers.write(NUMBERS, {**values, **{f"lapack/{k}": v for k, v in lapack_outputs().items()}},
                             "fingerprints of the old code's outputs: python tests/golden_rotor_zero.py --numbers",
                             {k: digest(v) for k, v in values.items()}, json.loads(GOLDEN.read_text())["sha256"])
        print(f"wrote {NUMBERS}", file=sys.stderr)
        sys.exit(0)
    digests = {name: digest(arrays) for name, arrays in outputs().items()}
    values = {name: v.tolist() for name, v in lapack_outputs().items()}
    GOLDEN.write_text(json.dumps({"sha256": digests, "lapack": values}, indent=1) + "\n")
    print(f"wrote {GOLDEN} ({len(digests)} digests)", file=sys.stderr)
