"""The one rollout loop and the one realism pipeline reproduce the seven loops and three realism
steps they replaced (recorded by ``tests/golden_rollout.py`` with the code before the redesign,
commit d2c80a8).

The unified code makes the same floating-point operations in the same order as the code it
replaced: on the recording machine every array had the same bytes. On another machine NumPy's,
LAPACK's and torch's kernels round differently in the last bits, so the recording is compared
within the tolerances of ``tests/golden_numbers.py`` (a hundred times the spread seen across
CPUs, a million times below a change of the physics; the results of a friction law fitted at run
time, whose coefficients differ across machines, within 1e-6), every integer and flag exactly.
"""

from __future__ import annotations

import json

import golden_numbers
import golden_rollout as golden
import pytest

GROUPS = ("env", "lockstep", "elbow", "evaluate", pytest.param("comparison", marks=pytest.mark.slow),
          pytest.param("realaigym", marks=pytest.mark.slow))


@pytest.fixture(scope="module")
def stored() -> dict[str, dict]:
    """The old code's numbers, with the few a fix changed replaced by the new code's (each of
    them listed with the reason in ``tests/data/golden_rollout_fixed.json``)."""
    old = json.loads(golden.GOLDEN.read_text())
    fixed = json.loads((golden.GOLDEN.parent / "golden_rollout_fixed.json").read_text())
    assert set(fixed["digests"]) <= set(old) and fixed["why"]
    numbers = golden_numbers.read(golden.NUMBERS)
    assert sorted(numbers) == sorted(old)
    return numbers


@pytest.mark.parametrize("group", GROUPS)
def test_reproduces_the_code_before_the_redesign(group, stored):
    import torch

    torch.set_num_threads(1)
    got = golden.outputs(only=group)
    want = {k: v for k, v in stored.items() if k.split("/")[0] == group or (group == "evaluate" and
                                                                              k.startswith("rollout/"))}
    assert sorted(set(want) - set(got)) == []  # the new code may record more, never less
    assert golden_numbers.mismatches({k: got[k] for k in want}, want, golden.FITTED_FRICTION) == []
