"""Synthetic recordings from a known model: a method's ground truth.

:func:`synthetic_recording` drives a :class:`~pendubot_gym.dynamics.model_file.ModelFile` (rigid body,
rotors, friction on both joints, actuation delay) with random multi-sine torques on both joints
(or the shoulder only), integrates it through the kernel (:func:`pendubot_gym.sysid.replay.simulate`,
the env's dynamics) at jittered sample times, and reports what a rig's sensors would: angles with
Gaussian noise and encoder quantisation, the commanded torques and the measured ones (the acting,
delayed torque plus noise). The true states are in ``meta["true_state"]``.
"""

from __future__ import annotations

import numpy as np

from pendubot_gym.dynamics.model_file import ModelFile
from pendubot_gym.sysid.recordings import Recording
from pendubot_gym.sysid.replay import simulate

__all__ = ["multisine", "synthetic_recording"]


def multisine(t: np.ndarray, amplitude: float, rng: np.random.Generator, n: int = 5,
              band: tuple[float, float] = (0.2, 2.5)) -> np.ndarray:
    """A sum of ``n`` sines with random frequencies in ``band`` (Hz) and phases, scaled to peak
    ``amplitude`` (N m), at times ``t`` (s)."""
    f = rng.uniform(*band, n)
    ph = rng.uniform(0, 2 * np.pi, n)
    w = rng.uniform(0.5, 1.0, n)
    s = (w[:, None] * np.sin(2 * np.pi * f[:, None] * t[None, :] + ph[:, None])).sum(axis=0)
    return amplitude * s / np.abs(s).max()


def synthetic_recording(model: ModelFile, duration: float, rng: np.random.Generator, dt: float = 0.002,
                        jitter: tuple[float, float] = (0.002, 0.0015), amplitude: tuple[float, float] = (0.6, 0.5),
                        angle_noise: float = 2e-4, quantum: float = 2 * np.pi / 16384, torque_noise: float = 0.01,
                        x0: np.ndarray | None = None, name: str = "synthetic") -> Recording:
    """A recording of ``duration`` s of ``model`` (see the module docstring). ``jitter`` =
    (probability, extra seconds) of a late sample; ``amplitude`` = peak torques (N m) of the
    shoulder and elbow (0: no torque on that joint); ``angle_noise`` (rad, std) and ``quantum``
    (rad, encoder resolution; 0 for none); ``torque_noise`` (N m, std) on the measured torque."""
    n = int(round(duration / dt)) + 1
    steps = dt + np.where(rng.random(n - 1) < jitter[0], jitter[1], 0.0)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    tau = np.column_stack([multisine(t, amplitude[0], rng) if amplitude[0] else np.zeros(n),
                           multisine(t, amplitude[1], rng) if amplitude[1] else np.zeros(n)])
    x0 = np.array([-np.pi / 2, 0.0, 0.0, 0.0]) if x0 is None else np.asarray(x0, dtype=np.float64)
    # commands from before t = 0 (at rest, zero torque) so that the delay has a history
    t_cmd = np.concatenate([[-1.0], t])
    tau_cmd = np.vstack([[0.0, 0.0], tau])
    sim = simulate(model.model_vector(), x0[None], t[None], t_cmd[None], tau_cmd[None], delay=model.actuation_delay,
                   sim_dt=5e-4)
    if sim.diverged.any():
        raise ValueError("the synthetic run diverged: lower the torque amplitudes")
    true = sim.states[0]
    q = true[:, :2] + angle_noise * rng.standard_normal((n, 2))
    if quantum:
        q = quantum * np.round(q / quantum)
    # the measured torque: what acts at each sample time (the delayed command) plus noise
    acting = tau_cmd[np.searchsorted(t_cmd, t - model.actuation_delay + 1e-12, side="right") - 1]
    meas = acting + torque_noise * rng.standard_normal((n, 2))
    return Recording(t, q, tau, meas, None, name=name, meta={"true_state": true, "model": model.name})
