"""Property-based fuzz of model files (``gym.make(id, model=path)``), tried as a hostile user would.

The file's text is drawn from a mixture of valid model files (written in every way YAML allows a
number: ``6e-5``, ``1.5E+2``, ``.inf``; booleans as ``true`` or ``yes``), wrong values and types in
every field, unknown keys, free-form provenance of any shape, and broken files (cut short, binary
bytes, deep nesting, aliases, huge integers, wrong tags). Whatever is drawn, ``gym.make`` either
builds an env that resets and steps to finite numbers, or it raises a ``ValueError`` naming the
file; no other exception. The exploring profile (``PENDUBOT_FUZZ_EXAMPLES``, see
``tests/test_fuzz.py``) also holds every call to 2 s; the CI profile does not time (the machine may
be loaded), the bounds on what a file may hold (``MAX_MODEL_BYTES``, ``MAX_MODEL_NODES``) make the
time short by construction.
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from hypothesis import event, find, given, settings
from hypothesis import strategies as st
from test_fuzz import _EXPLORE, FUZZ

import pendubot_gym  # noqa: F401  (registers the ids)
from pendubot_gym.dynamics.params import PendubotParams

IDS = ["pendubot_gym/PendubotSwingUp-v0", "pendubot_gym/PendubotC1SwingUpFriction-v0"]
KEYS = ["format", "name", "params", "friction", "actuation_delay", "torque_lag", "torque_input", "identification",
        "notes"]

# -- YAML text, written by hand so that every spelling of a value can be drawn -------------------------


class Raw(str):
    """YAML text written as is (a scalar's spelling, a tag, an alias)."""


def _float_text(x: float, style: int) -> str:
    if math.isnan(x):
        return [".nan", ".NaN", "nan"][style % 3]
    if math.isinf(x):
        return ("-" if x < 0 else "") + [".inf", ".Inf", "inf"][style % 3]
    return [repr(x), f"{x:e}", f"{x:E}", f"{x:g}", f"{x:.3e}".replace("e", "E")][style % 5]


def emit(value) -> str:
    """Flow-style YAML of ``value`` (dicts, lists, strings, numbers, booleans, None, :class:`Raw`)."""
    if isinstance(value, Raw):
        return str(value)
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _float_text(value, 0)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a YAML double-quoted scalar
    if isinstance(value, dict):
        return "{" + ", ".join(f"{emit(k)}: {emit(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(emit(v) for v in value) + "]"
    raise TypeError(value)


def spelled(x: float) -> st.SearchStrategy:
    """``x`` in one of YAML's spellings of a float (an exponent without a dot among them)."""
    return st.integers(0, 4).map(lambda style: Raw(_float_text(x, style)))


EXTREMES = [0.0, -0.0, 5e-324, 1e-300, 1e-9, 1e-3, 0.5, 1.0, 2.0, 1e3, 1e9, 1e20, 1e300, 1.7e308, -1.0, -1e300,
            math.nan, math.inf, -math.inf]
JUNK = [None, True, False, "x", "0.5", "6e-5", Raw("yes"), Raw("off"), Raw("~"), [], [1, 2], {}, {"a": 1}, Raw("1_0"),
        Raw("0x1F"), Raw("0o17"), Raw("1:30"), Raw("2020-01-01"), Raw("!!binary aGVsbG8="), Raw("!!str 5"),
        Raw("!!timestamp nonsense"), Raw("!!float x"), Raw("!!int 1.5"), Raw("!!python/object:os.system {}"),
        Raw("9" * 5000), 10**30]


def mostly(valid: st.SearchStrategy, bad: st.SearchStrategy, k: int = 6) -> st.SearchStrategy:
    return st.sampled_from([True] * k + [False]).flatmap(lambda good: valid if good else bad)


junk = st.sampled_from(JUNK)
hostile = st.one_of(junk, st.sampled_from(EXTREMES).flatmap(spelled), st.floats().flatmap(spelled),
                    st.integers(-10, 10**6))


def number(lo: float, hi: float) -> st.SearchStrategy:
    """A number in [lo, hi] in any spelling (log-spread when lo > 0), now and then a hostile value."""
    sensible = st.floats(math.log(lo), math.log(hi)).map(math.exp) if lo > 0 else st.floats(lo, hi)
    return mostly(sensible.flatmap(spelled), hostile)


ROTOR = {"Ir1": number(1e-6, 1e-3), "gr1": number(1, 10), "Ir2": number(1e-6, 1e-3), "gr2": number(1, 10)}
LINKS = {name: number(0.05, 2) for name in ("m1", "m2", "l1", "l2", "I1", "I2")} | {
    "lc1": number(0.01, 0.1), "lc2": number(0.01, 0.1), "g": number(9, 10)}
params = mostly(
    st.one_of(
        st.sampled_from(["eom2015", "dfki_c1", "dfki_c1_hw"]),
        st.fixed_dictionaries({"preset": st.sampled_from(["eom2015", "dfki_c1", "dfki_c1_hw"])},
                              optional={**ROTOR, "m1": number(0.05, 1), "I2": number(1e-4, 0.05)}),
        st.fixed_dictionaries({k: LINKS[k] for k in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2")},
                              optional={"g": LINKS["g"], **ROTOR}),
    ),
    st.one_of(junk, st.just("nope"), st.just({"m1": 1.0}), st.just({"preset": "eom2015", "mass": 1}),
              st.just({1: 2, "m1": 1})),
)
coefficients = mostly(
    st.one_of(st.tuples(number(1e-3, 0.1), number(50, 400), number(1, 40), number(1e-3, 0.2), number(10, 200),
                        number(1e-4, 0.01)).map(list), st.none()),
    st.one_of(junk, st.lists(hostile, max_size=8), st.just([True, 0, 0, 0.1, 10, 0]),
              st.just([0, 0, 0, 0.1, 10, Raw("yes")]), st.just([[1, 2], [3]])),
)
friction = mostly(
    st.one_of(st.sampled_from(["none", "default", None]),
              st.fixed_dictionaries({}, optional={"actuated": coefficients, "unactuated": coefficients})),
    st.one_of(junk, st.just({"elbow": None}), st.just({1: None})),
)
seconds = mostly(number(0.0, 0.02), hostile)
free_form = st.recursive(st.one_of(junk, hostile, st.text(max_size=20)),
                         lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                 st.dictionaries(st.one_of(st.text(max_size=5), st.integers()), inner,
                                                                 max_size=4)),
                         max_leaves=12)
FIELDS = {
    "format": mostly(st.just("pendubot_gym.model/1"), st.one_of(junk, st.just("pendubot_gym.model/2"))),
    "name": mostly(st.text(max_size=12), junk),
    "params": params,
    "friction": friction,
    "actuation_delay": seconds,
    "torque_lag": seconds,
    "torque_input": mostly(st.sampled_from(["commanded", "measured"]), junk),
    "identification": mostly(st.dictionaries(st.text(max_size=8), free_form, max_size=4), free_form),
    "notes": free_form,
}
document = st.tuples(
    st.fixed_dictionaries({"params": params, "friction": friction},
                          optional={k: v for k, v in FIELDS.items() if k not in ("params", "friction")}),
    st.lists(st.sampled_from(["params", "friction"]), max_size=1),  # now and then one left out
    mostly(st.just({}), st.dictionaries(st.sampled_from(["speed", "Params", "1", "preset"]), free_form, max_size=2)),
).map(lambda t: {**{k: v for k, v in t[0].items() if k not in t[1]}, **t[2]})

BROKEN = [b"", b"\x00\xff\xfe\x89binary", b"params: {\n", b"- 1\n- 2\n", b"just text", b"\xef\xbb\xbfparams: x\n",
          b"params: " + b"[" * 5000 + b"]" * 5000 + b"\n", b"a: &a [1, 2]\nb: [*a, *a]\n",
          b"params: dfki_c1\nfriction: none\n" + b"\t\x07\n", b"params: dfki_c1\nparams: eom2015\nfriction: none\n",
          b"? [1, 2]\n: x\n", b"%YAML 9.9\n---\na: 1\n", b"--- 1\n--- 2\n"]


@st.composite
def file_bytes(draw) -> bytes:
    """A model file's bytes: mostly a drawn document, sometimes cut short, mangled or broken."""
    text = "\n".join(f"{emit(k)}: {emit(v)}" for k, v in draw(document).items()).encode() + b"\n"
    how = draw(st.sampled_from(["as is"] * 8 + ["cut", "bytes", "broken"]))
    if how == "cut":
        return text[: draw(st.integers(0, len(text)))]
    if how == "bytes":
        at = draw(st.integers(0, len(text)))
        return text[:at] + draw(st.binary(min_size=1, max_size=4)) + text[at:]
    if how == "broken":
        return draw(st.sampled_from(BROKEN))
    return text


def _build(env_id, model, path) -> bool:
    """Whether ``gym.make`` built an env (reset and stepped to finite numbers); else it raised a
    ValueError naming ``path``."""
    try:
        env = gym.make(env_id, model=model)
    except ValueError as exc:
        assert str(path) in str(exc), f"{exc!r} does not name the file {path}"
        return False
    obs, info = env.reset(seed=0)
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(info["state"]))
    config = env.unwrapped.config
    assert isinstance(config.params, PendubotParams) and np.all(np.isfinite(config.friction))
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and math.isfinite(reward) and np.all(np.isfinite(info["state"]))
        if terminated:
            break
    return True


@FUZZ
@given(content=file_bytes(), env_id=st.sampled_from(IDS))
def test_a_model_file_builds_an_env_or_is_refused_naming_the_file(tmp_path_factory, content, env_id):
    path = tmp_path_factory.mktemp("model") / "rig.yaml"
    path.write_bytes(content)
    start = time.perf_counter()
    built = _build(env_id, str(path), path)
    elapsed = time.perf_counter() - start
    event("built" if built else "refused")
    if _EXPLORE:
        assert elapsed <= 2.0, f"{elapsed:.2f} s for {content[:200]!r}"


def test_the_model_file_fuzz_builds_envs_and_refuses_files():
    """The strategy is neither all refused nor all accepted (else the property says little)."""
    quick = settings(derandomize=True, database=None, max_examples=500, deadline=None)
    for want in (True, False):
        def matches(content, want=want):
            with tempfile.TemporaryDirectory() as folder:
                path = Path(folder) / "rig.yaml"
                path.write_bytes(content)
                return _build(IDS[0], str(path), path) is want

        find(file_bytes(), matches, settings=quick)


def test_paths_that_are_no_model_file_are_refused_naming_them(tmp_path):
    for model, needle in ((str(tmp_path), "is a directory"), ("", "path is empty"),
                          (str(tmp_path / "none.yaml"), "does not exist")):
        for env_id in IDS:
            try:
                gym.make(env_id, model=model)
            except ValueError as exc:
                assert needle in str(exc), exc
            else:
                raise AssertionError(f"model={model!r} accepted")
