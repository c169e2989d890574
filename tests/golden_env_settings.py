"""Golden digests of seeded episodes of every registered id with the realism options.

``outputs()`` steps each id of :data:`IDS` through ``gym.make`` and ``gym.make_vec`` with each set
of keyword arguments of :data:`OPTIONS` (sensor noise, derivative filter, delays, torque response
and noise, pulses, elbow compensation, a model file, reward weights), a few seeded episodes with
seeded actions, and hashes what the env returns (observations, rewards, ends, the true state and the
torques of ``info``). Only ``gym.make`` / ``gym.make_vec`` and their keyword arguments are used, so
the same file runs on any version of the package. The SHA-256 digests in
``tests/data/golden_env_settings.json`` were written by ``python tests/golden_env_settings.py`` with
the code before the env settings were grouped (commit d2c80a8), those of the C.1 id's own plant again
when it took RealAIGym's exact friction law (the ``atan`` Coulomb form; every other digest was
unchanged by that). Those digests hold only on a machine like the one that wrote them
(``tests/golden_numbers.py`` says why), so the test compares fingerprints with tolerances, in
``tests/data/golden_env_settings_numbers.json``, written by ``python tests/golden_env_settings.py
--numbers`` on a machine where today's code reproduced every recorded digest bit for bit.
``tests/test_env_settings.py`` recomputes the runs and compares; bit for bit within one run, the
batched env's sub-env 0 equals the single env elsewhere (``tests/test_vector_env.py``)."""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import pendubot_gym  # noqa: F401  (registers the ids)

GOLDEN = Path(__file__).parent / "data" / "golden_env_settings.json"
NUMBERS = Path(__file__).parent / "data" / "golden_env_settings_numbers.json"
MODEL = Path(__file__).parent / "data" / "golden_env_model.yaml"

IDS = (
    "pendubot_gym/PendubotSwingUp-v0",
    "pendubot_gym/PendubotBalance-v0",
    "pendubot_gym/PendubotSwingUpRandomized-v0",
    "pendubot_gym/PendubotBalanceRandomized-v0",
    "pendubot_gym/PendubotC1SwingUpFriction-v0",
)

#: Keyword arguments added to each id's own.
OPTIONS: dict[str, dict] = {
    "plain": {},
    "sensors": {
        "measurement_noise": (0.01, 0.05), "torque_noise": 0.05, "torque_response": 0.6, "delay": 2,
        "torque_pulses": [(0.03, 0.05, 1.0, -0.2), (0.5, 0.1, -0.5, 0.1)],
        "reward_weights": {"fallen": 5.0, "torque": 0.05, "velocity": 2e-3},
    },
    "filter": {
        "velocity_filter": {"wc": 20.0, "zeta": 0.8}, "measurement_noise": (0.005, 0.0), "actuation_delay": 0.013,
        "elbow_compensation": {"friction": (0.05, 100.0, 10.0, 0.02, 100.0, 0.001), "bound": 0.3},
        "observe_friction": True, "terminate_on_fall": True, "upright_region": (0.5, 0.5, 1.0, 1.0),
    },
    "model": {
        "model": str(MODEL), "elbow_compensation": True, "measurement_noise": (0.002, 0.02),
        "init_noise": 0.1, "max_velocity": 60.0,
    },
}
SEEDS = (3, 11)
STEPS = 150  # per episode of the single env
VECTOR_STEPS = 120  # of the batched env, episodes of VECTOR_EPISODE steps: autoresets included
VECTOR_EPISODE = 50
NUM_ENVS = 3


def _kwargs(env_id: str, name: str) -> dict:
    kwargs = dict(OPTIONS[name])
    if name == "model" and "params" in gym.spec(env_id).kwargs:
        kwargs["params"] = kwargs["friction"] = None  # the model file sets the plant
        if "coulomb" in gym.spec(env_id).kwargs:
            kwargs["coulomb"] = None  # its friction law too
    return kwargs


def _actions(seed: int, n: int, shape: tuple[int, ...]) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n)[:, None] * 0.05
    swing = np.sin(t * (1.0 + 0.3 * rng.random(shape[-1]))).reshape((n, *([1] * (len(shape) - 1)), 1))
    return np.clip(swing + 0.4 * rng.standard_normal((n, *shape)), -1.2, 1.2).astype(np.float32)


def _single(env_id: str, kwargs: dict, seed: int) -> np.ndarray:
    env = gym.make(env_id, **kwargs)
    obs, info = env.reset(seed=seed)
    rows = [np.concatenate([obs, info["state"], [0.0, 0.0, 0.0, info["torque"]]])]
    for a in _actions(seed, STEPS, (1,)):
        obs, reward, terminated, truncated, info = env.step(a)
        rows.append(np.concatenate([obs, info["state"], [reward, terminated, info["upright"], info["torque"]],
                                    info["external_torque"], [info.get("elbow_compensation", 0.0)]]))
        if terminated or truncated:
            obs, info = env.reset()
    env.close()
    return np.concatenate([np.ravel(r) for r in rows]).astype(np.float64)


def _batched(env_id: str, kwargs: dict, seed: int) -> np.ndarray:
    env = gym.make_vec(env_id, num_envs=NUM_ENVS, max_episode_steps=VECTOR_EPISODE, **kwargs)
    obs, infos = env.reset(seed=seed)
    rows = [obs.ravel(), infos["state"].ravel()]
    for a in _actions(seed, VECTOR_STEPS, (NUM_ENVS, 1)):
        obs, reward, terminated, truncated, infos = env.step(a)
        rows += [obs.ravel(), infos["state"].ravel(), reward, terminated, truncated, infos["upright"],
                 infos["torque"], infos["external_torque"].ravel(),
                 infos.get("elbow_compensation", np.zeros(NUM_ENVS))]
    env.close()
    return np.concatenate([np.asarray(r, dtype=np.float64).ravel() for r in rows])


def outputs() -> dict[str, np.ndarray]:
    """Every digested run, by name ``<id>|<options>|<single or batched>|<seed>``."""
    out = {}
    for env_id in IDS:
        for name in OPTIONS:
            kwargs = _kwargs(env_id, name)
            for seed in SEEDS:
                out[f"{env_id}|{name}|single|{seed}"] = _single(env_id, kwargs, seed)
            out[f"{env_id}|{name}|batched|{SEEDS[0]}"] = _batched(env_id, kwargs, SEEDS[0])
    return out


def digest(value: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(value).tobytes()).hexdigest()


def digests() -> dict[str, str]:
    return {k: digest(v) for k, v in outputs().items()}


if __name__ == "__main__":
    if "--numbers" in sys.argv:
        import golden_numbers

        values = outputs()
        golden_numbers.write(NUMBERS, values,
                             "fingerprints of the old code's runs: python tests/golden_env_settings.py --numbers",
                             {k: digest(v) for k, v in values.items()},
                             json.loads(GOLDEN.read_text())["sha256"])
        print(f"wrote {NUMBERS}")
        sys.exit(0)
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else GOLDEN
    path.write_text(json.dumps({"sha256": digests()}, indent=1) + "\n")
    print(f"wrote {path}")
