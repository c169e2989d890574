"""``pendubot run-rig``: its mistakes answered in one line with exit code 2, a run on the software
rig writing its recordings and metadata, a safety stop exiting with 1."""

from __future__ import annotations

import json

import pytest

from pendubot_gym.cli.main import main
from pendubot_gym.sysid.recordings import load_recording

pytest.importorskip("can", reason="the rig extra installs python-can")

#: The stepped clock takes no time while waiting for a reply; a loaded machine may still stall a reply
#: past the real rig's 10 ms timeout, so these runs give it 0.2 s.
RIG = ["--software-rig", "dfki_c1_identified", "--clock", "stepped", "--reply-timeout", "0.2"]


def _error(capsys, argv) -> str:
    try:
        code = main(["run-rig", *argv])
    except SystemExit as exc:  # argparse's exit on a parse error
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(("argv", "needle"), [
    (["--shoulder-id", "3", "--elbow-id", "3"], "--shoulder-id and --elbow-id are both 3"),
    (["--elbow-id", "200"], "--elbow-id must be a CAN motor id in 1..127, got 200"),
    (["--fault", "drop:shoulder:1"], "--fault and --clock stepped need --software-rig"),
    ([*RIG, "--fault", "melt:shoulder:1"], "fault kind must be one of ['drop', 'stuck', 'slow']"),
    ([*RIG, "--fault", "drop:knee:1"], "fault motor must be 'shoulder' or 'elbow'"),
    ([*RIG, "--max-torque", "9"], "--max-torque 9 exceeds --torque-limit 6"),
    ([*RIG, "--motor-type", "AK99"], "invalid choice: 'AK99'"),
    ([*RIG, "--velocity-limit", "30"], "--velocity-limit 30 must be below the AK80_6_V1p1's velocity range (22.5"),
    ([*RIG, "--shoulder-direction", "2"], "must be 1 or -1, got '2'"),
    (["no/such/model/folder", *RIG], "no/such/model/folder"),
    (["--interface", "nosuch"], "CAN interface 'nosuch', channel 'can0': cannot open it"),
    ([*RIG, "--model", "nosuch.yaml"], "--model: model file nosuch.yaml does not exist"),
])
def test_mistakes_are_one_line_exit_2(capsys, tmp_path, argv, needle):
    assert needle in _error(capsys, [*argv, "--out", str(tmp_path / "out")])


def test_a_start_away_from_hanging_is_refused_in_one_line(capsys, tmp_path):
    err = _error(capsys, [*RIG, "--start-noise", "1.0", "--seed", "3", "--out", str(tmp_path)])
    assert "run 0: not hanging" in err and "force the start" in err


def test_a_run_on_the_software_rig_writes_recording_and_metadata(capsys, tmp_path):
    assert main(["run-rig", *RIG, "--duration", "0.4", "--elbow-compensation", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "run_000: completed after 0.40 s" in out and "1/1 runs completed" in out
    rec = load_recording(tmp_path / "run_000.csv", layout="dfki")
    meta = json.loads((tmp_path / "run_000.json").read_text())
    assert rec.n == 200 and meta["policy"] == "reference:extended@dfki_c1" and meta["stop"]["completed"]
    assert meta["settings"]["elbow_compensation"]["bound"] == 0.5 and meta["limits"]["velocity"] == 20.0
    assert meta["joints"]["shoulder"] == {"motor_id": 1, "motor_type": "AK80_6_V1p1", "direction": 1}
    assert "score_v2_real_hardware" in meta["realaigym"] and meta["timing"]["iterations"] == 200


def test_a_fault_stops_the_run_with_exit_1_and_keeps_the_recording(capsys, tmp_path):
    argv = ["run-rig", *RIG, "--duration", "2", "--fault", "drop:elbow:0.3", "--reply-timeout", "0.05",
            "--out", str(tmp_path)]
    assert main(argv) == 1
    meta = json.loads((tmp_path / "run_000.json").read_text())
    assert "missing reply" in meta["stop"]["reason"] and meta["stop"]["events"][-1][1] == "disabled"
    assert meta["rig"]["faults"][0]["kind"] == "drop"
    assert load_recording(tmp_path / "run_000.csv").t[-1] < 0.3 + 1e-9
