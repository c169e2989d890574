"""PendubotParams validation, presets and the lumped parameters th1..th5."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pendubot_gym.dynamics.params import PRESETS, PendubotParams, resolve_params

FIELDS = ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g", "l2")


@pytest.fixture
def eom_numbers() -> dict[str, float]:
    """The paper's rig: the ``eom2015`` preset's numbers (docs/model.md)."""
    return {"m1": 0.09, "m2": 0.73, "l1": 0.15, "lc1": 0.09, "lc2": 0.08, "I1": 0.0073, "I2": 0.0001, "g": 9.8}


@pytest.fixture
def dfki_numbers() -> dict[str, tuple[float, float] | float]:
    """RealAIGym pendubot design C.1 model 1.0 (RealAIGym's ``model_parameters.yml``); inertias about the joints."""
    return {
        "m": (0.523, 0.626),
        "l": (0.2, 0.3),
        "r": (0.2, 0.256),
        "I_joint": (0.0319, 0.0509),
        "g": 9.81,
    }


def _names(message: str, field: str) -> bool:
    """The message names ``params.<field>`` as a whole word (``params.l1`` is not ``params.lc1``)."""
    return re.search(rf"params\.{re.escape(field)}\b", message) is not None


# --- validation -------------------------------------------------------------------------------


@pytest.mark.parametrize("field", FIELDS)
@pytest.mark.parametrize("bad", [0.0, -1.0, -1e-12, math.nan, math.inf, -math.inf])
def test_non_positive_or_non_finite_field_raises_naming_it(eom_numbers, field, bad):
    kwargs = dict(eom_numbers, l2=0.16)
    kwargs[field] = bad
    with pytest.raises(ValueError) as info:
        PendubotParams(**kwargs)
    assert _names(str(info.value), field), str(info.value)
    # and no other field is blamed
    others = [f for f in FIELDS if f != field and _names(str(info.value), f)]
    assert others == [], str(info.value)


NON_NUMBERS = ["0.1", None, True, [0.1]]


@pytest.mark.parametrize(
    ("field", "bad"),
    # None for l2 means "use 2 * lc2", so it is valid there
    [(f, b) for f in FIELDS for b in NON_NUMBERS if not (f == "l2" and b is None)],
)
def test_non_number_field_raises_value_error_naming_it(eom_numbers, field, bad):
    """A non-number (e.g. a YAML scalar like ``8e-2``, which PyYAML reads as a string) must give
    a ``ValueError`` naming the field, not a ``TypeError`` from arithmetic on it."""
    kwargs = dict(eom_numbers)  # l2 omitted: the default 2 * lc2 is computed from lc2
    kwargs[field] = bad
    with pytest.raises(ValueError) as info:
        PendubotParams(**kwargs)
    assert _names(str(info.value), field), str(info.value)


def test_l2_none_defaults_to_twice_lc2(eom_numbers):
    p = PendubotParams(**eom_numbers)
    assert p.l2 == 2.0 * eom_numbers["lc2"]
    assert PendubotParams(**eom_numbers, l2=None).l2 == 2.0 * eom_numbers["lc2"]


def test_lc1_beyond_l1_rejected(eom_numbers):
    with pytest.raises(ValueError) as info:
        PendubotParams(**dict(eom_numbers, lc1=eom_numbers["l1"] * 1.001))
    assert _names(str(info.value), "lc1")
    # on the tip is allowed (dfki_c1 has lc1 == l1)
    assert PendubotParams(**dict(eom_numbers, lc1=eom_numbers["l1"])).lc1 == eom_numbers["l1"]


def test_lc2_beyond_l2_rejected(eom_numbers):
    with pytest.raises(ValueError) as info:
        PendubotParams(**dict(eom_numbers, l2=0.079))
    assert _names(str(info.value), "lc2")
    assert PendubotParams(**dict(eom_numbers, l2=0.08)).l2 == 0.08


def test_fields_are_stored_as_float(eom_numbers):
    p = PendubotParams(**dict(eom_numbers, m1=np.float32(0.5), m2=1, g=np.int64(10)))
    for name in FIELDS:
        assert type(getattr(p, name)) is float
    assert p.m2 == 1.0 and p.g == 10.0


def test_replace_validates_again():
    base = PRESETS["eom2015"]
    assert base.replace(m2=0.8).m2 == 0.8
    with pytest.raises(ValueError, match=r"params\.m2\b"):
        base.replace(m2=-0.8)


# --- mappings and presets ---------------------------------------------------------------------


def test_from_mapping_unknown_key_named(eom_numbers):
    with pytest.raises(ValueError, match="mass_1"):
        PendubotParams.from_mapping(dict(eom_numbers, mass_1=0.1))


def test_from_mapping_missing_key_named(eom_numbers):
    mapping = dict(eom_numbers)
    del mapping["I2"]
    with pytest.raises(ValueError, match="I2"):
        PendubotParams.from_mapping(mapping)


def test_from_mapping_round_trip(eom_numbers):
    p = PendubotParams.from_mapping(eom_numbers)
    assert PendubotParams.from_mapping(p.as_dict()) == p
    assert resolve_params(eom_numbers) == p


def test_resolve_params_unknown_key_named(eom_numbers):
    with pytest.raises(ValueError, match="lenght1"):
        resolve_params(dict(eom_numbers, lenght1=0.2))
    with pytest.raises(ValueError, match="lenght1"):
        resolve_params({"preset": "eom2015", "lenght1": 0.2})


def test_resolve_params_preset_with_override():
    p = resolve_params({"preset": "dfki_c1", "m2": 0.7})
    base = PRESETS["dfki_c1"]
    assert p.m2 == 0.7
    for name in FIELDS:
        if name != "m2":
            assert getattr(p, name) == getattr(base, name)
    with pytest.raises(ValueError, match=r"params\.I1\b"):
        resolve_params({"preset": "dfki_c1", "I1": 0.0})


def test_preset_names_and_default():
    assert {"eom2015", "dfki_c1"} <= set(PRESETS)
    assert resolve_params(None) is PRESETS["eom2015"]
    for name, preset in PRESETS.items():
        assert resolve_params(name) is preset
        assert isinstance(preset, PendubotParams)
    p = PRESETS["eom2015"]
    assert resolve_params(p) is p


@pytest.mark.parametrize("name", ["eom2016", "EOM2015", "", "dfki"])
def test_unknown_preset_raises(name):
    with pytest.raises(ValueError, match="preset"):
        resolve_params(name)
    with pytest.raises(ValueError, match="preset"):
        resolve_params({"preset": name})


def test_resolve_params_wrong_type():
    with pytest.raises(ValueError):
        resolve_params(3.0)  # type: ignore[arg-type]


# --- lumped parameters ------------------------------------------------------------------------


def test_eom2015_theta_hand_formulas(eom_numbers):
    m1, m2, l1, lc1, lc2, I1, I2, g = (eom_numbers[k] for k in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g"))
    expected = np.array(
        [
            m1 * lc1**2 + m2 * l1**2 + I1,
            m2 * lc2**2 + I2,
            m2 * l1 * lc2,
            (m1 * lc1 + m2 * l1) * g,
            m2 * lc2 * g,
        ]
    )
    p = PRESETS["eom2015"]
    for name, value in eom_numbers.items():
        assert getattr(p, name) == value
    theta = p.theta
    assert theta.shape == (5,) and theta.dtype == np.float64
    np.testing.assert_allclose(theta, expected, rtol=1e-14, atol=0)
    # the same numbers written out (th1 = 0.000729 + 0.016425 + 0.0073 etc.)
    np.testing.assert_allclose(theta, [0.024454, 0.004772, 0.00876, 1.15248, 0.57232], rtol=1e-12)


def test_dfki_c1_inertias_about_com(dfki_numbers):
    m, r, Ij = dfki_numbers["m"], dfki_numbers["r"], dfki_numbers["I_joint"]
    p = PRESETS["dfki_c1"]
    assert p.I1 == pytest.approx(Ij[0] - m[0] * r[0] ** 2, rel=1e-14)
    assert p.I2 == pytest.approx(Ij[1] - m[1] * r[1] ** 2, rel=1e-14)
    assert (p.m1, p.m2) == m
    assert (p.l1, p.l2) == dfki_numbers["l"]
    assert (p.lc1, p.lc2) == r
    assert p.g == dfki_numbers["g"]


def test_dfki_c1_theta_from_joint_inertias(dfki_numbers):
    (m1, m2), (l1, _), (r1, r2), (I1j, I2j), g = (
        dfki_numbers["m"], dfki_numbers["l"], dfki_numbers["r"], dfki_numbers["I_joint"], dfki_numbers["g"],
    )
    expected = np.array([I1j + m2 * l1**2, I2j, m2 * l1 * r2, (m1 * r1 + m2 * l1) * g, m2 * r2 * g])
    np.testing.assert_allclose(PRESETS["dfki_c1"].theta, expected, rtol=1e-13, atol=0)


@settings(max_examples=60, deadline=None)
@given(
    m1=st.floats(0.01, 5.0), m2=st.floats(0.01, 5.0), l1=st.floats(0.05, 1.0),
    f1=st.floats(0.01, 1.0), lc2=st.floats(0.01, 1.0), I1=st.floats(1e-6, 0.1), I2=st.floats(1e-6, 0.1),
    g=st.floats(1.0, 20.0),
)
def test_theta_positive_and_mass_matrix_positive_definite(m1, m2, l1, f1, lc2, I1, I2, g):
    p = PendubotParams(m1=m1, m2=m2, l1=l1, lc1=f1 * l1, lc2=lc2, I1=I1, I2=I2, g=g)
    th1, th2, th3, th4, th5 = p.theta
    assert min(th1, th2, th3, th4, th5) > 0
    # Xi = th1 th2 - th3^2 cos^2 qu > 0 for all qu: th1 th2 > th3^2 (inertias I1, I2 > 0)
    assert th1 * th2 - th3**2 > 0
    assert th1 * th2 - th3**2 >= 0.5 * (I1 * th2 + I2 * m2 * l1**2)
