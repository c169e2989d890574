"""How fast the identification replays recordings (``pendubot identify --benchmark``): the
batched replay of many short windows, the refinement's inner loop."""

from __future__ import annotations

import time

import numpy as np

from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.params import PRESETS
from pendubot_gym.sysid.replay import simulate

__all__ = ["replay_benchmark"]


def replay_benchmark(n_windows: int = 1000, duration: float = 0.5, repeats: int = 3) -> dict[str, float]:
    """Best-of-``repeats`` seconds to replay ``n_windows`` windows of ``duration`` s (2 ms samples
    with jitter, torques on both joints, DFKI's C.1 hardware with friction on both joints), with
    and without a 4 ms actuation delay; the first run (compilation) is not timed."""
    hw = PRESETS["dfki_c1_hw"]
    p = kernel.model_vector(hw.theta, np.array([[0.05, 100, 10, 0.2, 100, 0.002], [0, 0, 0, 0.15, 60, 0.001]]),
                            hw.rotor)
    rng = np.random.default_rng(0)
    k = int(round(duration / 0.002)) + 1
    dt = 0.002 + rng.choice([0.0, 0.0, 0.0, 0.0015], size=(n_windows, k + 3))
    t = np.cumsum(dt, axis=1) + rng.uniform(0, 10, (n_windows, 1))
    times = t[:, 3:]
    tau = np.stack([0.5 * np.sin(6 * t), 0.4 * np.sin(9 * t + 1)], axis=-1)
    x0 = np.column_stack([rng.uniform(-2.5, -0.5, n_windows), rng.uniform(-1, 1, n_windows),
                          rng.uniform(-3, 3, (n_windows, 2))])
    out = {}
    for delay in (0.0, 0.004):
        simulate(p, x0[:8], times[:8], t[:8], tau[:8], delay=delay)
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            sim = simulate(p, x0, times, t, tau, delay=delay)
            best = min(best, time.perf_counter() - t0)
        assert not sim.diverged.any()
        out[f"delay_{delay * 1e3:g}ms"] = best
    return out
