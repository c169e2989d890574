"""Property-based fuzz of the recordings, the replay and RealAIGym's scorer, tried as a hostile
user would.

* loading: random CSV files (headers with missing, unknown and repeated columns, a byte-order
  mark, blank lines, fields that are junk, ``1_0``, non-ASCII digits, NaN or huge, time stamps
  that repeat, go back or jump, latin-1 bytes, fake gzip) in random layouts: either a
  ``ValueError`` naming the file, or a recording whose every array is finite and whose time
  increases strictly without gaps;
* writing: random recordings (extreme magnitudes, jittered times) in random layouts: either a
  ``ValueError`` naming the quantity, or the file reads back within the documented tolerance
  (bit-exact in the package's own conventions);
* replay: random windows, torques, delays, ``sim_dt``, ``v_max`` and start states of any number
  type or junk: either a ``ValueError`` naming the argument, or finite states up to a flagged
  divergence, and never a new compilation of the kernel;
* scoring: random trajectories with extreme, non-finite, complex, boolean or ragged values:
  either a ``ValueError`` naming ``t``, ``x`` or ``u``, or every criterion and score finite.

Derandomised for CI (``PENDUBOT_FUZZ_EXAMPLES`` as in tests/test_fuzz.py explores further:
``PENDUBOT_FUZZ_EXAMPLES=5000 python -m pytest tests/test_fuzz_sysid.py``).
"""

from __future__ import annotations

import functools
import gzip
import math
import os

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from pendubot_gym.benchmarks.realaigym import scoring as sc
from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.params import PRESETS
from pendubot_gym.sysid import Recording, load_recording, write_recording
from pendubot_gym.sysid.recordings import MAX_GAP, ROUND_TRIP_ULPS, resolve_layout
from pendubot_gym.sysid.replay import simulate

_EXPLORE = os.environ.get("PENDUBOT_FUZZ_EXAMPLES")
#: longest a generated case may take when exploring (ms)
DEADLINE = 2000
FUZZ = settings(
    # exploring, a case over 2 s fails (DEADLINE: a call of the library must answer within it); CI's
    # fixed cases are not timed (its machines' load varies, and the first case loads the simulator)
    max_examples=int(_EXPLORE) if _EXPLORE else 250, deadline=DEADLINE if _EXPLORE else None,
    derandomize=not _EXPLORE, database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
)

EXTREMES = [0.0, -0.0, 5e-324, 1e-300, 1e-9, 1e-3, 0.5, 1.0, 2.0, 1e3, 1e9, 1e30, 1e200, 1e300, 1.7e308, -1.0,
            -1e300, math.nan, math.inf, -math.inf]
JUNK = [None, "x", "0.5", True, False, [1, 2], {"a": 1}, 1 + 1j, (), [[1], [2, 3]], b"1", 10**400]

LAYOUT_CHOICES = [
    "dfki", "pendubot_gym",
    {"preset": "pendubot_gym", "unit": "deg"},
    {"preset": "pendubot_gym", "time_unit": "ms"},
    {"preset": "pendubot_gym", "time_unit": "us", "elbow": "absolute"},
    {"preset": "dfki", "unit": "deg", "elbow": "absolute", "time_unit": "ms"},
    {"preset": "dfki", "columns": {"tau_cmd_a": "tau_command1"}},
    {"columns": {"time": "t", "qa": "a", "qu": "b", "tau_cmd_a": "u"}},
]
layouts = st.sampled_from(LAYOUT_CHOICES)


def mostly(valid, bad, k=6):
    """``valid`` about ``k`` times in ``k + 1``, else ``bad``."""
    return st.sampled_from([True] * k + [False]).flatmap(lambda good: valid if good else bad)

# -- loading ---------------------------------------------------------------------------------------

COLUMN_NAMES = ["time", "pos_meas1", "pos_meas2", "vel_meas1", "vel_meas2", "tau_con1", "tau_con2", "tau_meas1",
                "tau_meas2", "t", "a", "b", "u", "qa", "qu", "dqa", "dqu", "tau_cmd_a", "extra"]
BAD_FIELDS = ["", "x", "1_0", "\u0661", " 2 ", "nan", "inf", "-inf", "1e400", "0x10", "1.2.3", "--1", "1e", "+.5",
              "Infinity", "\u00e9"]
field_value = st.one_of(
    st.floats(-10, 10).map(repr), st.integers(-5, 5).map(str), st.sampled_from(EXTREMES).map(repr),
    st.sampled_from(BAD_FIELDS),
)


@st.composite
def csv_files(draw, layout):
    """``(bytes, suffix)`` of a CSV file, mostly well-formed in ``layout`` and now and then broken."""
    lay = resolve_layout(layout)
    own = [lay.columns[q] for q in lay.columns if q not in lay.optional or draw(st.booleans())]
    names = draw(mostly(st.permutations(own), st.lists(st.sampled_from(COLUMN_NAMES), min_size=0, max_size=9), k=4))
    names = list(names)
    if names and draw(st.integers(0, 8)) == 0:
        names.append(names[0])  # a repeated column
    n = draw(st.integers(0, 40))
    dt = draw(st.sampled_from([0.002, 1e-3, 2.0, 1e-12]))
    times = [k * dt for k in range(n)]
    if n and draw(st.integers(0, 3)) == 0:  # a repeated, backward, huge or missing stamp
        k = draw(st.integers(0, n - 1))
        times[k] = draw(st.sampled_from([times[k - 1] if k else 0.0, -1.0, 1e6, 1e12, math.nan, math.inf]))
    bad = draw(st.tuples(st.integers(0, 3 * max(n, 1)), st.integers(0, 8), field_value))  # one odd field, maybe
    lines = [",".join(names)]
    for k in range(n):
        row = [repr(times[k]) if name in ("time", "t") else repr(draw(st.floats(-3, 3))) for name in names]
        if k == bad[0] and row:
            row[bad[1] % len(row)] = bad[2]
        if draw(st.integers(0, 80)) == 0:
            row = row[:-1]
        lines.append(",".join(row))
        if draw(st.integers(0, 20)) == 0:
            lines.append("")
    text = ("\ufeff" if draw(st.booleans()) else "") + "\n".join(lines) + "\n"
    kind = draw(st.sampled_from(["utf-8"] * 12 + ["latin-1", "gzip", "fake-gzip", "binary", "blank"]))
    if kind == "latin-1":
        return (text + "0.5,\u00e9\n").encode("latin-1", errors="replace"), ".csv"
    if kind == "gzip":
        return gzip.compress(text.encode()), ".csv.gz"
    if kind == "fake-gzip":
        return text.encode(), ".csv.gz"
    if kind == "binary":
        return bytes(draw(st.lists(st.integers(0, 255), max_size=200))), ".csv"
    if kind == "blank":
        return b"\n \n\n", ".csv"
    return text.encode("utf-8"), ".csv"


def _assert_sound(rec: Recording) -> None:
    for arr in (rec.t, rec.q, rec.dq, rec.tau_cmd, rec.tau_meas):
        assert arr is None or np.all(np.isfinite(arr))
    dt = np.diff(rec.t)
    assert np.all(dt > 0) and dt.max() <= MAX_GAP * np.median(dt)


@FUZZ
@given(layout_file=layouts.flatmap(lambda lay: st.tuples(st.just(lay), csv_files(lay))))
def test_loading_refuses_naming_the_file_or_gives_a_sound_recording(tmp_path_factory, layout_file):
    layout, (data, suffix) = layout_file
    path = tmp_path_factory.mktemp("load") / f"rec{suffix}"
    path.write_bytes(data)
    try:
        rec = load_recording(path, layout)
    except ValueError as exc:
        assert path.stem in str(exc) or path.name in str(exc), f"{exc!r} does not name the file"
        event("refused")
        return
    event("loaded")
    _assert_sound(rec)


# -- writing and reading back ------------------------------------------------------------------------

magnitude = st.one_of(st.floats(-10, 10), st.sampled_from(EXTREMES[:-3]), st.floats(-1e300, 1e300))


@st.composite
def recordings(draw):
    n = draw(st.integers(2, 30))
    t0 = draw(st.sampled_from([0.0, 3.0, -5.0, 1e6, 1e9, 1e-300]))
    dt = draw(st.sampled_from([0.002, 1e-3, 0.5, 1e-9]))
    jitter = draw(st.lists(st.floats(0.5, 1.5), min_size=n - 1, max_size=n - 1))
    t = t0 + np.concatenate([[0.0], np.cumsum(dt * np.array(jitter))])
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    scale = np.array([draw(magnitude) for _ in range(4)])
    q = rng.uniform(-1, 1, (n, 2)) * scale[:2]
    dq = rng.uniform(-1, 1, (n, 2)) * scale[2:] if draw(st.booleans()) else None
    with np.errstate(over="ignore"):  # an overflowing torque is the recording's to refuse
        tau = rng.normal(size=(n, 2)) * draw(magnitude)
    tau_meas = rng.normal(size=(n, 2)) if draw(st.booleans()) else None
    return t, q, dq, tau, tau_meas


def _within(back: np.ndarray, want: np.ndarray, size: np.ndarray) -> bool:
    return bool(np.all(np.abs(back - want) <= ROUND_TRIP_ULPS * np.spacing(size)))


@FUZZ
@given(parts=recordings(), layout=layouts)
def test_written_recordings_read_back_within_the_documented_tolerance(tmp_path_factory, parts, layout):
    t, q, dq, tau, tau_meas = parts
    try:
        rec = Recording(t, q, tau, tau_meas, dq, name="fuzzed")
    except ValueError as exc:
        assert "fuzzed" in str(exc)
        event("recording refused")
        return
    lay = resolve_layout(layout)
    path = tmp_path_factory.mktemp("write") / "rec.csv"
    try:
        write_recording(rec, path, lay)
    except ValueError as exc:
        assert "fuzzed" in str(exc) or "layout" in str(exc), f"{exc!r} names neither the recording nor the layout"
        assert not path.exists()
        event("write refused")
        return
    back = load_recording(path, lay)
    event("round trip")
    absolute = lay.elbow == "absolute"
    q1 = np.abs(rec.q[:, 0]) + lay.offset
    assert _within(back.t, rec.t, np.abs(rec.t))
    assert _within(back.q, rec.q, np.column_stack([q1, np.abs(rec.q[:, 1]) + (q1 if absolute else 0.0)]))
    if rec.dq is not None and "dqa" in lay.columns:
        size = np.abs(rec.dq) + (np.column_stack([0 * q1, np.abs(rec.dq[:, 0])]) if absolute else 0.0)
        assert _within(back.dq, rec.dq, size)
    if "tau_cmd_u" in lay.columns:
        np.testing.assert_array_equal(back.tau_cmd, rec.tau_cmd)
    native = lay.angle_scale == 1.0 and lay.offset == 0.0 and not absolute and lay.time_unit == "s"
    if native:
        assert back.t.tobytes() == rec.t.tobytes() and back.q.tobytes() == rec.q.tobytes()


# -- replay ------------------------------------------------------------------------------------------

P = kernel.model_vector(PRESETS["dfki_c1_hw"].theta, np.array([[0.01, 60.0, 8.0, 0.15, 80.0, 0.002],
                                                                [0.0, 0.0, 0.0, 0.1, 60.0, 0.001]]),
                        PRESETS["dfki_c1_hw"].rotor)
hostile_number = st.one_of(st.sampled_from(EXTREMES + JUNK), st.sampled_from(
    [np.float32(1e3), np.int32(1000), np.int64(7), np.float16(0.001), np.bool_(True), "1e3"]))


@functools.cache
def _compiled() -> None:
    """The kernel compiled (or loaded from numba's cache) for float64 arguments, once."""
    t = np.array([[0.0, 0.002]])
    simulate(P, np.zeros((1, 4)), t, t, np.zeros((1, 2, 2)))


number_types = st.sampled_from([float, np.float32, np.float64, lambda v: v])
REPLAY_NAMES = ("x0", "times", "torque_times", "torques", "delay", "sim_dt", "v_max", "p", "window")


@FUZZ
@given(w=st.integers(1, 3), k=st.integers(2, 10), seed=st.integers(0, 2**32 - 1),
       delay=mostly(st.floats(0, 0.006), hostile_number), sim_dt=mostly(st.floats(1e-4, 5e-3), hostile_number),
       v_max=mostly(st.sampled_from([1e3, 50.0, 1.0, math.inf]), hostile_number), cast=number_types,
       x0_kind=mostly(st.just("ok"), st.sampled_from(["huge", "complex", "nan", "ragged", "bool", "str"])),
       tau_scale=mostly(st.floats(0, 5), st.sampled_from([1e30, 1e300, math.nan])))
def test_replay_refuses_naming_the_argument_or_stays_finite_and_compiles_once(
        w, k, seed, delay, sim_dt, v_max, cast, x0_kind, tau_scale):
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(1e-3, 3e-3, (w, k)), axis=1)
    torque_times = times - 0.006  # a command acts at the first sample for delays up to 6 ms
    torques = rng.normal(size=(w, k, 2)) * tau_scale
    x0 = rng.uniform([-2.5, -1, -3, -3], [-0.5, 1, 3, 3], (w, 4))
    x0 = {"ok": x0, "huge": x0 * 1e300, "complex": x0 + 0j, "nan": x0 * np.nan, "ragged": [[1.0], [1.0, 2.0]],
          "bool": x0 > 0, "str": x0.astype(str)}[x0_kind]
    if isinstance(v_max, float):
        with np.errstate(over="ignore"):  # 1e300 as float32 is inf: a value to try too
            v_max = cast(v_max)
    _compiled()
    before = len(kernel.integrate_batch.signatures)
    try:
        sim = simulate(P, x0, times, torque_times, torques, delay=delay, sim_dt=sim_dt, v_max=v_max)
    except ValueError as exc:
        assert any(name in str(exc) for name in REPLAY_NAMES), f"{exc!r} names no argument"
        event("refused")
        return
    finally:
        assert len(kernel.integrate_batch.signatures) == before, "the kernel compiled again"
    event("diverged" if sim.diverged.any() else "finite")
    assert sim.states.shape == (w, k, 4)
    assert np.all(np.isfinite(sim.states[~sim.diverged]))
    assert np.all(np.isfinite(sim.states[:, 0]))


# -- scoring -----------------------------------------------------------------------------------------


@FUZZ
@given(n=st.integers(0, 30), seed=st.integers(0, 2**32 - 1),
       t_kind=mostly(st.just("ok"), st.sampled_from(["decreasing", "nan", "huge", "str", "bool", "short"])),
       x_scale=mostly(st.floats(0, 10), st.sampled_from(EXTREMES)),
       u_scale=mostly(st.floats(0, 10), st.sampled_from(EXTREMES)),
       x_kind=mostly(st.just("ok"), st.sampled_from(["complex", "bool", "ragged", "3cols", "junk"])),
       u_kind=mostly(st.just("ok"), st.sampled_from(["complex", "bool", "ragged", "1col", "junk", "int"])),
       batch=st.sampled_from([(), (2,), (2, 3)]))
def test_scoring_refuses_naming_the_input_or_is_finite(n, seed, t_kind, x_scale, u_scale, x_kind, u_kind, batch):
    rng = np.random.default_rng(seed)
    t = 0.002 * np.arange(n)
    t = {"ok": t, "decreasing": t[::-1], "nan": t * np.nan, "huge": t * 1e300, "str": t.astype(str),
         "bool": t > 0, "short": t[:-1]}[t_kind]
    with np.errstate(over="ignore"):  # overflowing values are the scorer's to refuse
        x = rng.normal(size=(*batch, n, 4)) * x_scale
        u = rng.normal(size=(*batch, n, 2)) * u_scale
    x = {"ok": x, "complex": x + 1e-3j, "bool": x > 0, "ragged": [[1.0] * 4, [1.0] * 3], "3cols": x[..., :3],
         "junk": "x"}[x_kind]
    u = {"ok": u, "complex": u + 0j, "bool": u > 0, "ragged": [[1.0], [1.0, 2.0]], "1col": u[..., :1], "junk": None,
         "int": np.ones(np.shape(u), dtype=np.int64)}[u_kind]
    try:
        res = sc.score_trajectory(t, x, u)
    except ValueError as exc:
        msg = str(exc)
        assert msg.split()[0] in ("t", "x", "u") or "trajectory" in msg, f"{exc!r} names no input"
        event("refused")
        return
    event("scored")
    for key, value in res.items():
        assert np.all(np.isfinite(value)), (key, value)
