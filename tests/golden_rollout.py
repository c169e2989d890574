"""Golden numbers of the seven rollout loops and the three realism steps before they became one.

``outputs(layout)`` runs, with the code of ``layout``, seeded episodes through every path that
the one rollout loop and the one realism pipeline replace: the single and the batched env with
each realism option (torque response, torque noise, measurement noise, the derivative filter,
measurement and actuation delay, pulses, the elbow's compensation, autoreset), the lockstep loop
(with early ends and a divergence), the elbow study's loop, ``evaluate``, ``rollout``, the
comparison's categories (every perturbation, both plants) and its one-env-at-a-time loop, and
RealAIGym's simulator (every robustness category, its scalar loop, the stepper's restarts). The
SHA-256 of each result's bytes is stored in ``tests/data/golden_rollout.json``; that file was
written by ``PYTHONPATH=<a checkout of commit d2c80a8> python tests/golden_rollout.py --old`` (the
layout before the redesign), and ``tests/test_golden_rollout.py`` recomputes the outputs with
today's code and compares them bit for bit. The few digests a fix changed (records of a run after
it diverged) are in ``tests/data/golden_rollout_fixed.json`` with the reason.

Bit for bit held because both runs were on the same machine with the same compiled code (numba's
kernels, numpy, torch): the new loop and pipeline make the same floating-point operations in the
same order. On another machine (another CPU's vector width, other library builds) the numbers
differ in the last bits. Those digests hold only on a machine like the one that wrote them (``tests/golden_numbers.py``
says why), so the test compares fingerprints with tolerances, in ``tests/data/golden_rollout_numbers.json``,
written by ``python tests/golden_rollout.py --numbers`` on a machine where today's code reproduced every
recorded digest bit for bit (so they are the old code's numbers).
Regenerate only for a change meant to alter them.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import importlib.util
import io
import json
import math
import sys
import tempfile
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np

GOLDEN = Path(__file__).parent / "data" / "golden_rollout.json"
NUMBERS = Path(__file__).parent / "data" / "golden_rollout_numbers.json"


def FITTED_FRICTION(name: str) -> bool:  # noqa: N802 - a predicate named as the set it tests
    """Whether the result ``name`` runs DFKI's friction law: through its run-time fit (the elbow
    study, the comparison's hardware-friction category) or exactly, as the ``atan`` Coulomb form
    (RealAIGym's simulator, which took it after the digests were recorded)."""
    return name.startswith(("elbow/", "realaigym/")) or "/hardware_friction/" in name

SWING = "pendubot_gym/PendubotSwingUp-v0"
BALANCE = "pendubot_gym/PendubotBalance-v0"
ELBOW = (0.002, 100.0, 10.0, 0.002, 100.0, 1e-3)


def _load_script(root: Path, name: str) -> Any:
    spec = importlib.util.spec_from_file_location(f"_golden_{name}", root / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def layout(old: bool) -> SimpleNamespace:
    """The modules of the old layout (commit d2c80a8) or of today's."""
    if old:
        import agents.loader as loader
        import agents.rollout as rollout_loop
        import pendubot_gym.evaluation.protocol as comparison
        import pendubot_gym.realaigym.protocol as realaigym

        from agents import friction_study as elbow

        old_root = Path(loader.__file__).resolve().parents[1]
        return SimpleNamespace(load_policy=loader.load_policy, loop=rollout_loop, elbow=elbow, comparison=comparison,
                               realaigym=realaigym, evaluate=_load_script(old_root, "evaluate"),
                               rollout=_load_script(old_root, "rollout"), elbow_policy=elbow.make_policy,
                               compare_policy=comparison.load_compare_policy)
    from pendubot_gym.benchmarks import comparison, elbow_study
    from pendubot_gym.benchmarks.realaigym import protocol as realaigym
    from pendubot_gym.policies.spec import load_policy
    from pendubot_gym.rollout import loop

    evaluate = importlib.import_module("pendubot_gym.benchmarks.evaluation")
    rollout = importlib.import_module("pendubot_gym.cli.rollout")
    return SimpleNamespace(load_policy=load_policy, loop=loop, elbow=elbow_study, comparison=comparison,
                           realaigym=realaigym, evaluate=evaluate, rollout=rollout,
                           elbow_policy=lambda name, env: load_policy(elbow_study.POLICIES[name], env),
                           compare_policy=load_policy)


def digest(value: Any) -> str:
    """SHA-256 of an array's dtype, shape and bytes, or of a JSON-able value's canonical text."""
    h = hashlib.sha256()
    if isinstance(value, np.ndarray) or isinstance(value, (np.generic,)):
        a = np.ascontiguousarray(value)
        if a.dtype == object:
            h.update(repr(a.tolist()).encode())
        else:
            h.update(f"{a.dtype.str}{a.shape}".encode())
            h.update(a.tobytes())
    else:
        h.update(json.dumps(value, sort_keys=True, default=repr).encode())
    return h.hexdigest()


class Constant:
    """A policy that always asks for ``value`` (a fraction of the torque limit)."""

    def __init__(self, value: float) -> None:
        self.value = value

    def reset(self) -> None:
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs)
        return np.full((*obs.shape[:-1], 1), self.value, dtype=np.float32), None


def _actions(k: int, n: int) -> np.ndarray:
    """A fixed excitation ``(n, 1)`` at step ``k``: a different phase per row."""
    t = 0.01 * k
    rows = np.arange(n)
    return (0.9 * np.sin(2.3 * t + 0.7 * rows) + 0.4 * np.sin(7.1 * t + 1.3 * rows)).astype(np.float32)[:, None]


ENV_CASES: dict[str, dict[str, Any]] = {
    "plain": {},
    "torque_response": {"torque_response": 0.4},
    "torque_noise": {"torque_noise": 0.3},
    "measurement_noise": {"measurement_noise": (0.01, 0.05)},
    "velocity_filter": {"velocity_filter": True, "measurement_noise": (0.01, 0.0)},
    "delay": {"delay": 3, "measurement_noise": (0.0, 0.02)},
    "actuation_delay": {"actuation_delay": 0.013},
    "actuation_delay_whole": {"actuation_delay": 0.02},
    "pulses": {"torque_pulses": [(0.3, 0.2, 0.8, -0.3), (0.9, 0.15, -0.5, 0.2)]},
    "elbow_compensation": {"friction": {"actuated": None, "unactuated": ELBOW}, "elbow_compensation": True},
    "everything": {"torque_response": 0.7, "torque_noise": 0.2, "measurement_noise": (0.005, 0.03), "delay": 2,
                   "actuation_delay": 0.004, "torque_pulses": [(0.5, 0.3, 0.6, 0.4)], "randomize": True},
    "diverging": {"max_velocity": 4.0},
}


def _env_outputs() -> dict[str, str]:
    out = {}
    for name, kw in ENV_CASES.items():
        # the single env: 300 steps, reset at step 150
        env = gym.make(SWING, **kw)
        obs_l, x_l, tau_l, r_l, ext_l = [], [], [], [], []
        obs, info = env.reset(seed=11)
        obs_l.append(obs)
        for k in range(300):
            if k == 150:
                obs, info = env.reset(seed=12)
            else:
                obs, r, terminated, truncated, info = env.step(_actions(k, 1)[0])
                r_l.append(r)
                if terminated:
                    obs, info = env.reset()
            obs_l.append(obs)
            x_l.append(info["state"])
            tau_l.append(info["torque"])
            ext_l.append(info["external_torque"])
        env.close()
        out[f"env/{name}/single"] = (np.concatenate([np.ravel(obs_l), np.ravel(x_l), np.ravel(tau_l),
                                                          np.ravel(r_l), np.ravel(ext_l)]))
        # the batched env: 3 rows, episodes of 120 steps (autoreset), 300 steps
        venv = gym.make_vec(SWING, num_envs=3, vectorization_mode="vector_entry_point", max_episode_steps=120,
                            parallel=False, **kw)
        obs, info = venv.reset(seed=21)
        parts = [obs.ravel()]
        for k in range(300):
            obs, r, term, trunc, info = venv.step(_actions(k, 3))
            parts += [obs.ravel(), r, term.astype(float), trunc.astype(float), info["state"].ravel(),
                      info["torque"], info["external_torque"].ravel()]
        venv.close()
        out[f"env/{name}/batched"] = (np.concatenate([np.asarray(p, dtype=np.float64).ravel() for p in parts]))
    return out


def _held(a: np.ndarray | None, length: np.ndarray) -> np.ndarray | None:
    """``a`` ``(B, T, ...)`` with each row's entries past its episode (``length``) replaced by its
    last one: what a rollout's docstring promises. The old lockstep loop left zeros two steps
    past the last episode's end and the policy's state running on, so both are compared in this form."""
    if a is None:
        return None
    a = np.array(a)
    for i, n in enumerate(np.asarray(length)):
        if 0 < n < a.shape[1]:
            a[i, n:] = a[i, n - 1]
    return a


def _rollout_fields(r: Any) -> dict[str, Any]:
    return {"upright": r.upright, "length": r.length, "diverged": r.diverged, "friction": r.friction,
            "states": _held(r.states, r.length), "torque": _held(r.torque, r.length),
            "external": _held(r.external, r.length), "policy_state": _held(r.policy_state, r.length),
            "theta": r.theta, "final_policy_state": r.final_policy_state}


def _add(out: dict[str, str], prefix: str, fields: dict[str, Any]) -> None:
    for key, value in fields.items():
        if value is not None:
            out[f"{prefix}/{key}"] = (value)


def _lockstep_outputs(m: SimpleNamespace) -> dict[str, str]:
    out: dict[str, str] = {}
    env = gym.make(SWING)
    ref = m.load_policy("reference", env)
    env.close()
    r = m.loop.run_lockstep(SWING, ref, [0, 1], n_steps=400, record=True)
    _add(out, "lockstep/reference", _rollout_fields(r))
    success, t = m.loop.success_and_time(r, hold=1.0)
    out["lockstep/reference/success"] = (np.concatenate([success.astype(float), t]))
    # early ends: a fall in the balance task (terminated), one row with another start
    r = m.loop.run_lockstep(BALANCE, Constant(0.3), [3, 4, 5], n_steps=300, record=True,
                            options=[None, {"state": (math.pi / 2, 0.0, 0.0, 0.0)}, None])
    _add(out, "lockstep/falls", _rollout_fields(r))
    # a divergence (speed limit) and a truncation before n_steps
    r = m.loop.run_lockstep(lambda: gym.make(SWING, max_velocity=4.0, max_episode_steps=250), Constant(1.0), [6, 7],
                            n_steps=300, record=True)
    _add(out, "lockstep/diverges", _rollout_fields(r))
    return out


def _elbow_outputs(m: SimpleNamespace) -> dict[str, str]:
    out: dict[str, str] = {}
    e = m.elbow
    r = e.run_episodes(lambda env: m.elbow_policy("extended", env), e.scenario_kwargs(), [0, 1], duration=1.5,
                       keep_policy_state=True)
    _add(out, "elbow/extended", _rollout_fields(r))
    out["elbow/extended/score"] = ({k: v.tolist() for k, v in e.score(r).items()})
    r = e.run_episodes(lambda env: m.elbow_policy("paper", env), e.scenario_kwargs(), [2, 3], duration=1.0,
                       options=[{"state": (math.pi / 2, 0.01, 0.0, 0.0)}, None])
    _add(out, "elbow/paper_options", _rollout_fields(r))
    r = e.run_episodes(Constant(1.0), {**e.scenario_kwargs(), "max_velocity": 4.0}, [0, 1], duration=1.0)
    _add(out, "elbow/diverging", _rollout_fields(r))
    return out


def _evaluate_outputs(m: SimpleNamespace) -> dict[str, str]:
    out: dict[str, str] = {}
    ev = m.evaluate
    report = ev.evaluate("reference", SWING, episodes=2, seed=3)
    out["evaluate/reference"] = (report)
    report = ev.evaluate(Constant(0.2), BALANCE, episodes=3, seed=5, name="constant")
    out["evaluate/falls"] = (report)
    report = ev.evaluate(Constant(1.0), SWING, episodes=2, seed=1, env_kwargs={"max_velocity": 4.0}, name="diverges")
    out["evaluate/diverges"] = (report)
    rollout, returns = ev.run_episodes(Constant(0.2), BALANCE, [5, 6], {})
    _add(out, "evaluate/run_episodes", {"upright": rollout.upright, "length": rollout.length,
                                        "diverged": rollout.diverged, "friction": rollout.friction,
                                        "returns": returns})
    with tempfile.TemporaryDirectory() as tmp:
        text = io.StringIO()
        with contextlib.redirect_stdout(text):
            m.rollout.main(["--env", SWING, "--seconds", "1.5", "--frames", "2", "--seed", "4",
                            "--out", str(Path(tmp) / "r.png")])
        lines = [line for line in text.getvalue().splitlines() if not line.startswith("saved ")]
        out["rollout/main"] = (lines)
    return out


def _category_fields(res: Any) -> dict[str, Any]:
    fields = {"success": res.success, "time_to_balance": res.time_to_balance, "diverged": res.diverged,
              "states": res.states, "torque": res.torque}
    for key, value in sorted(res.metrics.items()):
        fields[f"metric_{key}"] = value
    if res.fell is not None:
        fields["fell"] = res.fell
    if res.held is not None:
        fields["held"] = res.held
    return fields


def _comparison_outputs(m: SimpleNamespace) -> dict[str, str]:
    out: dict[str, str] = {}
    c = m.comparison
    for plant_name, steps in (("eom2015", 250), ("dfki_c1", 600)):
        plant = c.PLANTS[plant_name]
        cats = c.build_categories(plant, episodes=2, levels=3, repeats=2, pulse_runs=2,
                                  duration=steps * plant.control_dt)
        env = gym.make(plant.env_id, **plant.env_kwargs)
        policy = m.compare_policy("reference", env, plant.reference_overrides)
        env.close()
        robust = [cat for cat in cats if cat.name in c.ROBUSTNESS]
        rest = [cat for cat in cats if cat.name not in c.ROBUSTNESS]
        for batch in (robust, rest):
            results = c.run_categories(policy, batch, plant, n_steps=steps, keep=10 ** 6)
            for name, res in results.items():
                _add(out, f"comparison/{plant_name}/{name}", _category_fields(res))
        # the one-env-at-a-time loop: two runs of each robustness category
        for cat in robust:
            rows = [0, len(cat.runs) - 1]
            success, _ = c.run_loop(policy, cat, plant, rows, n_steps=steps)
            out[f"comparison/{plant_name}/{cat.name}/run_loop"] = (np.asarray(success))
    # whole episodes (successes and their times), and runs that diverge (the records after it)
    plant = c.PLANTS["eom2015"]
    env = gym.make(plant.env_id, **plant.env_kwargs)
    policy = m.compare_policy("reference", env, plant.reference_overrides)
    env.close()
    cats = c.build_categories(plant, episodes=2, levels=2, repeats=1, only=("nominal", "torque_noise", "balance"))
    for name, res in c.run_categories(policy, cats, plant, keep=10 ** 6).items():
        _add(out, f"comparison/eom2015_full/{name}", _category_fields(res))
    fast = {"max_velocity": 6.0}
    cats = [c.Category("nominal", "", [c.Run(0.0, 5, env_kwargs=fast), c.Run(0.0, 6)]),
            c.Category("torque_noise", "", [c.Run(0.5, 7, env_kwargs=fast, perturb={"torque_noise": 0.5})]),
            c.Category("balance", "", [c.Run(0.0, 8, env_kwargs={**c.BALANCE_KWARGS, **fast})], task="balance")]
    for name, res in c.run_categories(Constant(1.0), cats, plant, n_steps=300, keep=10 ** 6).items():
        _add(out, f"comparison/diverging/{name}", _category_fields(res))
        success, _ = c.run_loop(Constant(1.0), [cat for cat in cats if cat.name == name][0], plant,
                                range(len(res.runs)), n_steps=300)
        out[f"comparison/diverging/{name}/run_loop"] = (np.asarray(success))
    return out


def _realaigym_outputs(m: SimpleNamespace) -> dict[str, str]:
    out: dict[str, str] = {}
    rp = m.realaigym
    policy = rp.make_policy("reference")
    runs = rp.robustness_runs(seed=0)
    pick = [runs[i] for i in rp.sample_rows(runs, 3)]
    res = rp.simulate(policy, pick, record=True)
    _add(out, "realaigym/simulate", {"x_final": res.x_final, "diverged": res.diverged, "success": res.success,
                                     "t": res.t, "x": res.x, "u": res.u, "u_con": res.u_con})
    one_rows = [runs[i] for i in rp.sample_rows(runs, 1)]
    for r in one_rows:
        one = rp.simulate_one(policy, r, record=True)
        _add(out, f"realaigym/simulate_one/{r.category}", {"x_final": one.x_final, "success": one.success,
                                                            "x": one.x, "u": one.u, "u_con": one.u_con})
    # the stepper with restarts (the residual's training env)
    st = rp.Stepper(pick[:4], 400, max_delay_steps=30)
    xs, us, ms = [], [], []
    for k in range(300):
        if k == 120:
            st.restart(np.array([1, 3]), [pick[5], pick[7]])
        meas = st.measure()
        cmd = 3.0 * np.sin(0.05 * k + np.arange(4))
        us.append(st.step(cmd))
        xs.append(st.x.copy())
        ms.append(meas)
    out["realaigym/stepper"] = (np.concatenate([np.ravel(xs), np.ravel(us), np.ravel(ms)]))
    return out


def outputs(old: bool = False, only: str | None = None) -> dict[str, Any]:
    """Every result by name (``only``: the group of that prefix); :func:`digest` of each is recorded."""
    import pendubot_gym  # noqa: F401  (registers the ids)

    m = layout(old)
    groups = {"env": lambda: _env_outputs(), "lockstep": lambda: _lockstep_outputs(m),
              "elbow": lambda: _elbow_outputs(m), "evaluate": lambda: _evaluate_outputs(m),
              "comparison": lambda: _comparison_outputs(m), "realaigym": lambda: _realaigym_outputs(m)}
    out: dict[str, Any] = {}
    for name, fn in groups.items():
        if only is None or name == only:
            out.update(fn())
    return out


if __name__ == "__main__":
    import torch

    torch.set_num_threads(1)
    if "--numbers" in sys.argv:
        import golden_numbers

        old = json.loads(GOLDEN.read_text())
        values = {k: v for k, v in outputs().items() if k in old}
        fixed = json.loads((GOLDEN.parent / "golden_rollout_fixed.json").read_text())["digests"]
        golden_numbers.write(NUMBERS, values, "fingerprints of the old code's results (the fixed ones: the new "
                             "code's): python tests/golden_rollout.py --numbers; the results in not_reproduced_here "
                             "run DFKI's friction law, fitted at run time (dynamics.friction.atan_law_coefficients: "
                             "least squares, whose last digits depend on the machine) or exactly (RealAIGym's "
                             "simulator, the atan Coulomb form since the digests were recorded): those fingerprints "
                             "are today's code's on the machine that wrote this file",
                             {k: digest(v) for k, v in values.items()}, {**old, **fixed},
                             allowed=[k for k in old if FITTED_FRICTION(k)])
        print(f"wrote {NUMBERS}")
        sys.exit(0)
    result = {k: digest(v) for k, v in outputs(old="--old" in sys.argv).items()}
    GOLDEN.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(result)} digests to {GOLDEN}")
