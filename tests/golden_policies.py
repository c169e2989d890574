"""Golden digests of the policies the commands build by default, before the one spec grammar.

``outputs(old)`` builds, with the code of the old layout (commit d2c80a8: ``agents.loader``,
``evaluation.load_compare_policy``, ``realaigym.make_policy``, ``friction_study.make_policy``) or
with today's one loader, every default policy of the comparison (both plants, the specs of
``default_policies``), of RealAIGym's comparison (``reference`` and the two controller folders)
and of the elbow study (``paper``, ``extended``, ``extended-hybrid``), and feeds each the same
400 batched observations of four rows (one hanging, three near or through the top, so that the
swing-up, the switch and the balancing all run). The SHA-256 of the actions and the policy state
after every step is stored in ``tests/data/golden_policies.json``; that file was written by
``PYTHONPATH=/work/baseline python tests/golden_policies.py --old`` from the checkout of commit
d2c80a8 (its working directory the checkout, for its repository-relative model folders), and
``tests/test_golden_policies.py`` recomputes the digests with today's code.

Bit for bit holds on the machine that recorded them (the same numpy, torch and compiled code); on
another machine a learner's float32 network may differ in the last bits. Those digests hold only on
a machine like the one that wrote them (``tests/golden_numbers.py`` says why), so the test compares
fingerprints with tolerances, in ``tests/data/golden_policies_numbers.json``, written by ``python
tests/golden_policies.py --numbers`` on a machine where today's code reproduced every recorded
digest bit for bit (so they are the old code's numbers)."""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

GOLDEN = Path(__file__).parent / "data" / "golden_policies.json"
NUMBERS = Path(__file__).parent / "data" / "golden_policies_numbers.json"
STEPS = 400
#: Start states of the four rows ``(qa, qu, dqa, dqu)`` (rad, rad/s; ``qa`` from the horizontal).
STARTS = np.array([[-np.pi / 2, 0.0, 0.0, 0.0], [np.pi / 2 + 0.05, 0.02, 0.1, -0.1], [0.3, 1.0, 2.0, -1.0],
                   [np.pi / 2 - 0.1, 0.05, 0.0, 0.2]])


def observations() -> list[np.ndarray]:
    """``STEPS`` observations ``(4, 6)`` of a seeded random walk of the speeds from :data:`STARTS`."""
    rng = np.random.default_rng(0)
    x = STARTS.copy()
    out = []
    for _ in range(STEPS):
        x[:, 2:] += rng.normal(0.0, 0.3, (4, 2))
        x[:, 2:] *= 0.98
        x[:, :2] += 0.01 * x[:, 2:]
        out.append(np.stack([np.cos(x[:, 0]), np.sin(x[:, 0]), np.cos(x[:, 1]), np.sin(x[:, 1]), x[:, 2], x[:, 3]],
                            axis=1))
    return out


def trace(policy: Any) -> list[np.ndarray]:
    """Every step's actions (float32) and returned state (when there is one), in order."""
    policy.reset()
    state, start = None, np.ones(4, dtype=bool)
    out = []
    for obs in observations():
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(4, dtype=bool)
        out.append(np.asarray(action, dtype=np.float32))
        if state is not None:
            out.append(np.asarray(state))
    return out


def digest(steps: list[np.ndarray]) -> str:
    """SHA-256 of a :func:`trace`'s bytes (the recorded digests)."""
    h = hashlib.sha256()
    for a in steps:
        h.update(a.tobytes())
    return h.hexdigest()


def _builders(old: bool) -> tuple[tuple[Any, ...], tuple[str, ...]]:
    """``((PLANTS, default_policies, compare_policy(spec, plant), elbow_policy(name, env),
    RealAIGym's make_policy(spec)), RealAIGym's default specs)`` of the layout."""
    if old:
        from pendubot_gym.evaluation import protocol as proto
        from pendubot_gym.evaluation.compare import default_policies
        from pendubot_gym.realaigym import protocol as rp

        from agents import friction_study as elbow

        def compare_policy(spec: str, plant: Any) -> Any:
            env = gym.make(plant.env_id, **plant.env_kwargs)
            return proto.load_compare_policy(spec, env, plant.reference_overrides)

        realaigym = ("reference", "models/realaigym_trajopt_tvlqr", "models/realaigym_residual_ppo")
        return (proto.PLANTS, default_policies, compare_policy, elbow.make_policy, rp.make_policy), realaigym
    from pendubot_gym.benchmarks import comparison as proto
    from pendubot_gym.benchmarks import elbow_study as elbow
    from pendubot_gym.benchmarks.realaigym import protocol as rp
    from pendubot_gym.benchmarks.realaigym.evaluation import DEFAULT_POLICIES
    from pendubot_gym.cli.args.compare import default_policies
    from pendubot_gym.policies.spec import load_policy

    return ((proto.PLANTS, default_policies, lambda spec, plant: plant.policy(spec),
             lambda name, env: load_policy(elbow.POLICIES[name], env), rp.make_policy), tuple(DEFAULT_POLICIES))


def outputs(old: bool = False) -> dict[str, list[np.ndarray]]:
    """``{"<group>/<plant or nothing>/<spec>": trace}`` of every default policy (module docstring)."""
    import pendubot_gym  # noqa: F401  (registers the ids)

    (plants, default_policies, compare_policy, elbow_policy, make_policy), realaigym = _builders(old)
    out = {}
    for name in ("eom2015", "dfki_c1"):
        for spec in default_policies(name):
            out[f"compare/{name}/{spec}"] = trace(compare_policy(spec, plants[name]))
    for spec in realaigym:
        out[f"realaigym/{spec}"] = trace(make_policy(spec))
    kwargs = {"params": "dfki_c1", "torque_limit": 6.0, "control_dt": 0.002, "sim_dt": 0.002,
              "upright_region": (0.35, 0.35, 1.0, 1.0), "init_noise": 0.0}
    env = gym.make_vec("pendubot_gym/PendubotSwingUp-v0", num_envs=4, vectorization_mode="vector_entry_point",
                       max_episode_steps=5001, parallel=False, **kwargs)
    for name in ("paper", "extended", "extended-hybrid"):
        out[f"elbow/{name}"] = trace(elbow_policy(name, env))
    env.close()
    return out


if __name__ == "__main__":
    import torch

    torch.set_num_threads(1)
    if "--numbers" in sys.argv:
        import golden_numbers

        values = outputs()
        golden_numbers.write(NUMBERS, values, "fingerprints of the old code's traces (of a model shipped since, "
                             "such as ppo_fast_PendubotSwingUp-v0: today's code's): python tests/golden_policies.py "
                             "--numbers", {k: digest(v) for k, v in values.items()}, json.loads(GOLDEN.read_text()))
        print(f"wrote {NUMBERS}")
        sys.exit(0)
    result = {k: digest(v) for k, v in outputs(old="--old" in sys.argv).items()}
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(result)} digests to {GOLDEN}")
