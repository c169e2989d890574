"""Recordings: the CSV layouts, coordinate conventions, the writer and the env recorder."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from pendubot_gym.sysid import LAYOUTS, Recording, load_recording, record_episode, write_recording
from pendubot_gym.sysid.recordings import ROUND_TRIP_ULPS, resolve_layout

EXCERPT = Path(__file__).parent / "data" / "dfki_c1_excerpt" / "20230629-143601_rows1500-2099.csv"


def _raw(path: Path) -> tuple[list[str], np.ndarray]:
    header = path.read_text().splitlines()[0].split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1)


def test_dfki_layout_reads_the_excerpt_into_paper_coordinates():
    rec = load_recording(EXCERPT, layout="dfki")
    header, raw = _raw(EXCERPT)
    col = {h: raw[:, i] for i, h in enumerate(header)}
    assert rec.n == 600 and rec.name == EXCERPT.stem
    np.testing.assert_array_equal(rec.t, col["time"])
    # their q1 is from hanging: qa = q1 - pi/2; q2 relative as ours
    np.testing.assert_array_equal(rec.q[:, 0], col["pos_meas1"] - math.pi / 2)
    np.testing.assert_array_equal(rec.q[:, 1], col["pos_meas2"])
    np.testing.assert_array_equal(rec.dq, np.column_stack([col["vel_meas1"], col["vel_meas2"]]))
    np.testing.assert_array_equal(rec.tau_cmd, np.column_stack([col["tau_con1"], col["tau_con2"]]))
    np.testing.assert_array_equal(rec.tau_meas, np.column_stack([col["tau_meas1"], col["tau_meas2"]]))
    # a real rig: jitter-free here but not uniform to the bit, both joints driven
    assert np.all(np.diff(rec.t) > 0) and np.abs(rec.tau_cmd[:, 1]).max() > 0.3


def test_round_trip_every_layout_and_convention(tmp_path):
    rec = load_recording(EXCERPT)
    layouts = [
        "dfki", "pendubot_gym",
        {"preset": "pendubot_gym", "unit": "deg"},
        {"preset": "dfki", "elbow": "absolute", "unit": "deg", "time_unit": "ms"},
        {"columns": {"time": "t", "qa": "a", "qu": "b", "tau_cmd_a": "u"}},
    ]
    for i, layout in enumerate(layouts):
        path = write_recording(rec if i < 4 else Recording(rec.t, rec.q, rec.tau_cmd * [1, 0]), tmp_path / f"{i}.csv",
                               layout)
        back = load_recording(path, layout)
        np.testing.assert_allclose(back.t, rec.t, rtol=1e-15, atol=0)
        np.testing.assert_allclose(back.q, rec.q, rtol=0, atol=1e-14)
        if i < 4:
            np.testing.assert_allclose(back.dq, rec.dq, rtol=1e-14, atol=1e-14)
            np.testing.assert_array_equal(back.tau_meas, rec.tau_meas)
        np.testing.assert_array_equal(back.tau_cmd[:, 0], rec.tau_cmd[:, 0])
    # rad in, rad out: the default layouts are exact to the bit
    back = load_recording(write_recording(rec, tmp_path / "x.csv", "pendubot_gym"), "pendubot_gym")
    assert back.q.tobytes() == rec.q.tobytes() and back.t.tobytes() == rec.t.tobytes()


def test_conventions_degrees_horizontal_absolute(tmp_path):
    """One hand-made row per convention: the same physical pose (qa = 30 deg above the horizontal,
    link 2 bent 45 deg further) written three ways."""
    files = {
        "paper_rad": ("t,q1,q2,u\n0,0.5235987755982988,0.7853981633974483,0.1\n1,0,0,0\n",
                      {"zero": "horizontal", "unit": "rad", "elbow": "relative"}),
        "hanging_deg": ("t,q1,q2,u\n0,120,45,0.1\n1,90,0,0\n", {"zero": "hanging", "unit": "deg"}),
        "hanging_deg_abs": ("t,q1,q2,u\n0,120,165,0.1\n1,90,90,0\n",
                            {"zero": "hanging", "unit": "deg", "elbow": "absolute"}),
    }
    for name, (text, conv) in files.items():
        (tmp_path / f"{name}.csv").write_text(text)
        rec = load_recording(tmp_path / f"{name}.csv",
                             {"columns": {"time": "t", "qa": "q1", "qu": "q2", "tau_cmd_a": "u"}, **conv})
        np.testing.assert_allclose(rec.q[0], [math.pi / 6, math.pi / 4], atol=1e-15)
        np.testing.assert_allclose(rec.tau_cmd[0], [0.1, 0.0])  # a passive elbow: zero torque


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("time,pos_meas1\n0,1\n", r"pos_meas2"),
        ("time,pos_meas1,pos_meas2,tau_con1\n0,1,1,0\n0,1,1,0\n",
         r"time must increase strictly; at line 3 it repeats 0.0 s"),
        ("time,pos_meas1,pos_meas2,tau_con1\n0,1,1,0\n1,nan,1,0\n", r"line 3, column 'pos_meas1': not finite"),
        ("time,pos_meas1,pos_meas2,tau_con1\n0,1,x,0\n", r"line 2.*not a number"),
        ("time,pos_meas1,pos_meas2\n0,1,1\n1,1,1\n", r"tau_cmd or tau_meas"),
        ("", r"empty"),
        ("\n\n \n", r"empty file \(no header line\)"),
        ("time,pos_meas1,pos_meas2,tau_con1\n", r"no data rows"),
        ("time,pos_meas1,pos_meas1,pos_meas2,tau_con1\n0,1,1,1,0\n", r"column 'pos_meas1' appears twice"),
        ("time,pos_meas1,pos_meas2,tau_con1\n0,1_0,1,0\n0.1,1,1,0\n", r"line 2, column 'pos_meas1': '1_0' is not"),
        ("time,pos_meas1,pos_meas2,tau_con1\n0,\u0661,1,0\n0.1,1,1,0\n", r"line 2.*is not a number"),
        ("time,pos_meas1,pos_meas2,tau_con1\n0,1,1,0\n0.002,1,1,0\n0.001,1,1,0\n",
         r"at line 4 it goes back from 0.002 s"),
        ("time,pos_meas1,pos_meas2,tau_con1\n0,1,1,0\n0.002,1,1,0\ninf,1,1,0\n", r"line 4, column 'time': not fin"),
        ("time,pos_meas1,pos_meas2,tau_con1\n" + "".join(f"{0.002 * k},1,1,0\n" for k in range(20)) + "1e6,1,1,0\n",
         r"line 22 comes 1e\+06 s after .* median interval 0.002 s"),
    ],
)
def test_bad_files_raise_naming_the_problem(tmp_path, text, match):
    (tmp_path / "bad.csv").write_text(text)
    with pytest.raises(ValueError, match=match):
        load_recording(tmp_path / "bad.csv", "dfki")


def test_bad_layouts_raise_naming_the_field():
    with pytest.raises(ValueError, match="unknown layout"):
        resolve_layout("realaigym")
    with pytest.raises(ValueError, match=r"layout\.zero"):
        resolve_layout({"preset": "dfki", "zero": "up"})
    with pytest.raises(ValueError, match=r"\['qu'\]"):
        resolve_layout({"columns": {"time": "t", "qa": "a"}})
    with pytest.raises(ValueError, match="unknown quantities"):
        resolve_layout({"preset": "dfki", "columns": {"torque": "x"}})
    assert resolve_layout("dfki") is LAYOUTS["dfki"]


def test_record_episode_writes_the_env_in_dfki_layout(tmp_path):
    """An env episode as data: what the sensors saw, the commanded and the applied torque; the
    CSV in DFKI's layout reads back to the same recording."""
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", params="dfki_c1_hw", control_dt=0.002,
                   torque_limit=6.0, torque_response=0.5, measurement_noise=(1e-3, 0.0), max_episode_steps=5000)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, (400, 1)).astype(np.float32)
    rec = record_episode(env, actions, seed=4, options={"torque_pulses": [(0.2, 0.1, 0.0, 0.5)]})
    assert rec.n == 400
    np.testing.assert_allclose(np.diff(rec.t), 0.002, rtol=1e-9)
    np.testing.assert_allclose(rec.tau_cmd[:, 0], actions[:, 0].astype(np.float64) * 6.0, rtol=1e-12)
    pulse = (rec.t > 0.2 + 1e-9) & (rec.t < 0.3 - 1e-9)
    assert np.all(rec.tau_cmd[pulse, 1] == 0.5) and np.all(rec.tau_cmd[~pulse & (rec.t > 0.31), 1] == 0.0)
    # torque response: the applied torque lags the command
    assert np.abs(rec.tau_meas[:, 0] - rec.tau_cmd[:, 0]).max() > 0.1
    # the measured angles carry the noise around the true state
    true = rec.meta["true_state"]
    err = rec.q - true[:, :2]
    assert 5e-4 < err.std() < 2e-3
    back = load_recording(write_recording(rec, tmp_path / "ep.csv", "dfki"), "dfki")
    np.testing.assert_allclose(back.q, rec.q, atol=1e-14)
    np.testing.assert_array_equal(back.tau_cmd, rec.tau_cmd)
    np.testing.assert_array_equal(back.tau_meas, rec.tau_meas)


def test_a_column_the_mapping_names_must_be_in_the_file(tmp_path):
    """A preset's own optional columns may be missing; one the mapping names itself may not."""
    with pytest.raises(ValueError, match=r"20230629-143601_rows1500-2099.csv: missing column.*'tau_command1'"):
        load_recording(EXCERPT, {"preset": "dfki", "columns": {"tau_cmd_a": "tau_command1"}})
    with pytest.raises(ValueError, match=r"missing column.*'speed'"):
        load_recording(EXCERPT, {"columns": {"time": "time", "qa": "pos_meas1", "qu": "pos_meas2",
                                             "tau_cmd_a": "tau_con1", "dqa": "speed"}})
    # the preset's tau_meas columns are optional: a file without them reads
    rec = load_recording(EXCERPT)
    path = write_recording(Recording(rec.t, rec.q, rec.tau_cmd, dq=rec.dq), tmp_path / "x.csv", "dfki")
    assert load_recording(path, "dfki").tau_meas is None
    with pytest.raises(ValueError, match=r"layout.optional"):
        resolve_layout({"preset": "dfki", "optional": ["time"]})


def test_encodings_byte_order_mark_and_broken_files(tmp_path):
    text = "time,pos_meas1,pos_meas2,tau_con1\n0,1,2,3\n0.1,1,2,3\n"
    (tmp_path / "bom.csv").write_text("\ufeff" + text, encoding="utf-8")
    assert load_recording(tmp_path / "bom.csv").n == 2
    (tmp_path / "latin.csv").write_bytes((text + "0.2,1,2,3 \u00e9\n").encode("latin-1"))
    (tmp_path / "binary.csv").write_bytes(bytes(range(256)) * 4)
    (tmp_path / "fake.csv.gz").write_text(text)
    (tmp_path / "long.csv").write_text("time,pos_meas1,pos_meas2,tau_con1\n" + "1" * 200_000 + ",1,2,3\n")
    for name, match in (("latin.csv", "not a UTF-8 text file"), ("binary.csv", "not a UTF-8 text file"),
                        ("fake.csv.gz", "not a gzip file"), ("long.csv", "not a readable CSV")):
        with pytest.raises(ValueError, match=rf"{name}: {match}"):
            load_recording(tmp_path / name)
    with pytest.raises(ValueError, match="a folder"):
        load_recording(tmp_path)


def test_write_refuses_what_it_could_not_read_back(tmp_path):
    rec = load_recording(EXCERPT)
    huge = Recording(rec.t, rec.q * 1e307, rec.tau_cmd, dq=rec.dq)
    with pytest.raises(ValueError, match=r"qa at row 0 is not finite in layout column 'pos_meas1'"):
        write_recording(huge, tmp_path / "deg.csv", {"preset": "dfki", "unit": "deg"})
    wide = Recording(rec.t, np.full((rec.n, 2), 1e308), rec.tau_cmd)
    with pytest.raises(ValueError, match=r"qu at row 0 is not finite in layout column 'qu'"):
        write_recording(wide, tmp_path / "abs.csv", {"preset": "pendubot_gym", "elbow": "absolute"})
    assert not (tmp_path / "deg.csv").exists() and not (tmp_path / "abs.csv").exists()


def test_converting_layouts_round_trip_within_the_documented_ulps(tmp_path):
    """rad / s / horizontal / relative is exact; every conversion within ROUND_TRIP_ULPS of the
    magnitudes it is computed from (write_recording's docstring)."""
    rng = np.random.default_rng(3)
    n = 2000
    t = np.cumsum(rng.uniform(1e-3, 3e-3, n)) * 1e3
    q = rng.uniform(-30, 30, (n, 2))
    dq = rng.uniform(-80, 80, (n, 2))
    rec = Recording(t, q, rng.normal(size=(n, 2)), dq=dq)
    for layout in ({"preset": "pendubot_gym", "unit": "deg"}, {"preset": "pendubot_gym", "time_unit": "ms"},
                   {"preset": "pendubot_gym", "time_unit": "us"}, {"preset": "pendubot_gym", "elbow": "absolute"},
                   {"preset": "dfki", "unit": "deg", "elbow": "absolute", "time_unit": "us"}):
        back = load_recording(write_recording(rec, tmp_path / "r.csv", layout), layout)
        lay = resolve_layout(layout)
        q1 = np.abs(q[:, 0]) + lay.offset
        size_q = np.column_stack([q1, q1 + np.abs(q[:, 1])])
        size_dq = np.column_stack([np.abs(dq[:, 0]), np.abs(dq).sum(axis=1)])
        assert np.all(np.abs(back.t - t) <= ROUND_TRIP_ULPS * np.spacing(t)), layout
        assert np.all(np.abs(back.q - q) <= ROUND_TRIP_ULPS * np.spacing(size_q)), layout
        assert np.all(np.abs(back.dq - dq) <= ROUND_TRIP_ULPS * np.spacing(size_dq)), layout
        np.testing.assert_array_equal(back.tau_cmd, rec.tau_cmd)
    exact = load_recording(write_recording(rec, tmp_path / "e.csv", "pendubot_gym"), "pendubot_gym")
    assert exact.t.tobytes() == t.tobytes() and exact.q.tobytes() == q.tobytes()
    assert exact.dq.tobytes() == dq.tobytes()
