"""The control loop against the software rig: the extended reference swings the identified C.1
rig up through the loop, and every fault ends in damping, then disabled motors, within the
stated time, with the recording saved and readable."""

from __future__ import annotations

import json
import math
import os
import signal
import threading
import time

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from pendubot_gym.benchmarks.realaigym.scoring import score_csv
from pendubot_gym.dynamics.model_file import load_model
from pendubot_gym.envs.realism import validate_compensation
from pendubot_gym.hardware.clock import RealClock, SteppedClock
from pendubot_gym.hardware.faults import Fault, parse_fault
from pendubot_gym.hardware.joints import Joint, Joints
from pendubot_gym.hardware.loop import LoopSettings, NotReadyError
from pendubot_gym.hardware.motors import motor_type
from pendubot_gym.hardware.record import run_metadata, save_run
from pendubot_gym.hardware.rig import RigSettings
from pendubot_gym.hardware.safety import Limits, limit_torque
from pendubot_gym.hardware.session import run_on_software_rig
from pendubot_gym.policies.spec import load_policy
from pendubot_gym.sysid.recordings import load_recording

pytest.importorskip("can", reason="the rig extra installs python-can")

MODEL = load_model("dfki_c1_identified")
DT = 0.002
#: The loaded test machine's stalls are no fault here: only the tests of a limit set it tight.
LENIENT = {"reply_timeout": 0.2, "max_overruns": 10**6}


class Constant:
    """A policy: a constant action; ``raise_after`` calls, it raises; ``sleep`` s per call."""

    def __init__(self, action: float = 0.0, raise_after: int | None = None, sleep: float = 0.0) -> None:
        self.action, self.raise_after, self.sleep, self.calls = action, raise_after, sleep, 0

    def reset(self) -> None:
        self.calls = 0

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        if self.raise_after is not None and self.calls > self.raise_after:
            raise RuntimeError("policy failure")
        if self.sleep:
            time.sleep(self.sleep)
        return np.array([self.action], dtype=np.float32), None


def _run(policy, duration=1.0, faults=(), clock=None, rig_kw=None, **limits):
    settings = LoopSettings(dt=DT, duration=duration, torque_limit=6.0, limits=Limits(**{**LENIENT, **limits}))
    rig = RigSettings(MODEL, faults=tuple(faults), **(rig_kw or {}))
    return run_on_software_rig(policy, settings, rig, clock or SteppedClock(), keep_states=True)


def _assert_damped_then_disabled(result, rig, latest_disable, stop_rows=True):
    """Events in order (stop, damping, disabled), both motors off at the end, the disable in time,
    the damping recorded (``stop_rows``: the motors answered it)."""
    kinds = [e.split(":")[0] for _, e in result.events]
    assert kinds[-3:] == ["stop", "damping", "disabled"], result.events
    assert not any(m.enabled for m in rig._motors.values())
    assert result.disable_time is not None and result.disable_time <= latest_disable + 1e-9, result.disable_time
    if stop_rows:
        assert result.stop_recording is not None and result.stop_recording.n >= 2


def _saved(result, tmp_path):
    settings = LoopSettings()
    paths = save_run(result, tmp_path / "run.csv", run_metadata(result, settings, Joints(), {"policy": "test"}))
    rec = load_recording(tmp_path / "run.csv", layout="dfki")
    meta = json.loads((tmp_path / "run.json").read_text())
    assert rec.n == result.recording.n and np.allclose(rec.q, result.recording.q)
    assert meta["stop"]["reason"] == result.reason and meta["policy"] == "test"
    assert {"latency_median_ms", "latency_p999_ms", "missed_deadlines"} <= set(meta["timing"])
    assert (tmp_path / "run_stop.csv").exists() == (result.stop_recording is not None)
    assert len(paths) == 2 + (result.stop_recording is not None)
    return rec, meta


def test_extended_reference_swings_up_the_identified_rig_through_the_loop(tmp_path):
    env = gym.make("pendubot_gym/PendubotC1SwingUpFriction-v0", model="dfki_c1_identified", params=None,
                   friction=None, randomize=None)
    policy = load_policy("reference:extended@dfki_c1", env)
    result, rig = _run(policy, duration=6.0)
    assert result.completed, result.reason
    save_run(result, tmp_path / "run.csv", {})
    score = score_csv(tmp_path / "run.csv")
    assert score["success"] and score["swingup_time"] < 5.0, score
    x = rig.states[-1]  # the true state at the last frame (after the damping)
    assert abs(math.remainder(x[1] - math.pi / 2, 2 * math.pi)) < 0.3


def test_dropped_replies_damp_then_disable(tmp_path):
    start = 0.3
    result, rig = _run(Constant(0.05), faults=[Fault("drop", "shoulder", start)], reply_timeout=0.02,
                       missed_replies=3)
    assert "missing reply" in result.reason
    lim = Limits()
    # stepped clock: the timeouts take no clock time; the stop at the third missed iteration
    assert start <= result.stop_time <= start + 3 * DT + 1e-9
    _assert_damped_then_disabled(result, rig, result.stop_time + lim.damp_time + DT, stop_rows=False)
    assert result.recording.t[-1] < start + 1e-9  # rows only with both replies
    _saved(result, tmp_path)


def test_stuck_encoder_is_a_stale_measurement(tmp_path):
    start = 0.2
    result, rig = _run(Constant(0.3), faults=[Fault("stuck", "shoulder", start)], stale_replies=25)
    assert "stale measurement: the shoulder motor" in result.reason
    assert start + 24 * DT <= result.stop_time <= start + 26 * DT + 1e-9
    _assert_damped_then_disabled(result, rig, result.stop_time + Limits().damp_time + DT)
    _saved(result, tmp_path)


def test_velocity_limit_breach_damps_then_disables(tmp_path):
    result, rig = _run(Constant(1.0), duration=3.0, velocity=4.0)
    assert "velocity" in result.reason and "past the limit 4" in result.reason
    speeds = np.abs(result.recording.dq).max(axis=1)
    assert speeds[-1] > 4.0 and speeds[:-1].max() <= 4.0  # stopped at the first row past it
    _assert_damped_then_disabled(result, rig, result.stop_time + Limits().damp_time + DT)
    # the damping slows the arm
    stop = result.stop_recording
    assert np.abs(stop.dq[-1]).max() < np.abs(stop.dq[0]).max()
    _saved(result, tmp_path)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_mid_run_damps_disables_and_keeps_the_recording(tmp_path, sig):
    timer = threading.Timer(0.5, os.kill, (os.getpid(), sig))
    timer.start()
    try:
        result, rig = _run(Constant(0.05), duration=600.0)
    finally:
        timer.cancel()
    assert result.reason == signal.Signals(sig).name
    _assert_damped_then_disabled(result, rig, result.stop_time + Limits().damp_time + DT)
    rec, _ = _saved(result, tmp_path)
    assert rec.n > 10
    assert signal.getsignal(sig) is not None  # the handlers are given back


def test_a_policy_that_raises_damps_then_disables(tmp_path):
    result, rig = _run(Constant(0.05, raise_after=100))
    assert result.reason == "RuntimeError: policy failure"
    assert result.stop_time == pytest.approx(100 * DT)
    _assert_damped_then_disabled(result, rig, result.stop_time + Limits().damp_time + DT)
    _saved(result, tmp_path)


def test_consecutive_overruns_stop_the_run(tmp_path):
    result, rig = _run(Constant(0.0, sleep=3 * DT), clock=RealClock(), max_overruns=5)
    assert result.reason == "5 consecutive deadlines missed"
    assert result.missed_deadlines == 5 and result.latency.size == 5
    kinds = [e.split(":")[0] for _, e in result.events]
    assert kinds[-3:] == ["stop", "damping", "disabled"] and not any(m.enabled for m in rig._motors.values())


def test_start_is_refused_unless_hanging_at_rest_or_forced():
    with pytest.raises(NotReadyError, match="not hanging: shoulder 0.300 rad from hanging"):
        _run(Constant(), rig_kw={"x0": (-math.pi / 2 + 0.3, 0.0, 0.0, 0.0)})
    settings = LoopSettings(dt=DT, duration=0.1, force=True, limits=Limits(**LENIENT))
    result, rig = run_on_software_rig(Constant(), settings, RigSettings(MODEL, x0=(-math.pi / 2 + 0.3, 0, 0, 0)),
                                      SteppedClock())
    assert result.completed


def test_dry_run_reads_and_records_but_never_enables(tmp_path):
    settings = LoopSettings(dt=DT, duration=0.5, dry_run=True, limits=Limits(**LENIENT))
    result, rig = run_on_software_rig(Constant(0.5), settings, RigSettings(MODEL), SteppedClock(), keep_states=True)
    assert result.completed and result.disable_time is None
    assert np.allclose(result.recording.tau_cmd[1:, 0], 3.0)  # computed (0.5 x 6 N m), never sent
    assert np.allclose(result.recording.tau_meas, 0.0, atol=24 / 4095)  # a disabled motor: no torque
    assert np.allclose(np.array(rig.states)[:, 1:], [-math.pi / 2, 0, 0, 0])  # the arm never moved


def test_elbow_compensation_and_mounting_directions():
    joints = Joints(Joint(3, motor_type("AK80_6_V1p1"), -1), Joint(4, motor_type("AK80_9_V2"), -1))
    x = (0.3, -0.2, 1.5, -2.0)
    assert joints.state(*joints.motor_state(x)) == pytest.approx(x)
    comp = validate_compensation(True, MODEL.friction[1])[0]
    settings = LoopSettings(dt=DT, duration=0.6, torque_limit=6.0, compensation=comp, limits=Limits(**LENIENT))
    result, _ = run_on_software_rig(Constant(0.4), settings, RigSettings(MODEL, joints=joints), SteppedClock())
    rec = result.recording
    assert result.completed and rec.dq[-1, 0] > 0.5  # a positive shoulder torque turns qa positive
    assert np.abs(rec.tau_cmd[:, 1]).max() > 0.05 and np.abs(rec.tau_cmd[:, 1]).max() <= 0.5
    # the motors report the torque they apply: the command, the model's actuation delay later
    assert rec.tau_meas[-1, 0] == pytest.approx(2.4, abs=24 / 4095) and abs(rec.tau_meas[1, 0]) < 24 / 4095


def test_torque_limits_clip_and_a_non_finite_torque_stops():
    lim = Limits(torque=6.0, torque_rate=1000.0)
    assert limit_torque(10.0, 5.5, lim, DT) == 6.0
    assert limit_torque(5.0, 0.0, lim, DT) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="not finite"):
        limit_torque(math.nan, 0.0, lim, DT)
    with pytest.raises(ValueError, match="limit velocity must be > 0"):
        Limits(velocity=0.0)
    assert parse_fault("slow:elbow:1.5:2") == Fault("slow", "elbow", 1.5, 2.0)
    with pytest.raises(ValueError, match="fault kind must be one of"):
        parse_fault("melt:elbow:1")


def test_a_slow_motor_controller_is_a_missing_reply(tmp_path):
    fault = Fault("slow", "shoulder", 0.1, duration=0.001, delay=0.1)
    result, rig = _run(Constant(0.05), faults=[fault], reply_timeout=0.02, missed_replies=1)
    assert "1 consecutive iterations with a missing reply" in result.reason
    assert result.stop_time == pytest.approx(0.1)
    _assert_damped_then_disabled(result, rig, result.stop_time + Limits().damp_time + DT)
    _saved(result, tmp_path)


def test_zeroing_makes_the_present_position_hanging():
    settings = LoopSettings(dt=DT, duration=0.1, zero=True, limits=Limits(**LENIENT))
    rig_settings = RigSettings(MODEL, x0=(-math.pi / 2 + 0.5, 0.3, 0.0, 0.0))  # refused without the zero
    result, rig = run_on_software_rig(Constant(), settings, rig_settings, SteppedClock())
    assert result.completed and result.events[0][1] == "zeroed"
    assert result.recording.q[0] == pytest.approx([-math.pi / 2, 0.0], abs=1e-3)
    assert [m.offset for m in rig._motors.values()] == pytest.approx([0.5, 0.3], abs=1e-3)
