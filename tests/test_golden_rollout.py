"""The one rollout loop and the one realism pipeline reproduce the seven loops and three realism
steps they replaced, bit for bit (digests recorded by ``tests/golden_rollout.py`` with the code
before the redesign, commit d2c80a8).

Why bit for bit and not a tolerance: the recording and this test run on the same machine with
the same compiled code (numba's kernels, numpy, torch), and the unified code makes the same
floating-point operations in the same order as the code it replaced, so every array must have
the same bytes. A last-bit difference means an operation changed (order, fusion, dtype).
"""

from __future__ import annotations

import json

import golden_rollout as golden
import pytest

GROUPS = ("env", "lockstep", "elbow", "evaluate", pytest.param("comparison", marks=pytest.mark.slow),
          pytest.param("realaigym", marks=pytest.mark.slow))


@pytest.fixture(scope="module")
def stored() -> dict[str, str]:
    """The old code's digests, with the few a fix changed replaced by the new code's (each of
    them listed with the reason in ``tests/data/golden_rollout_fixed.json``)."""
    old = json.loads(golden.GOLDEN.read_text())
    fixed = json.loads((golden.GOLDEN.parent / "golden_rollout_fixed.json").read_text())
    assert set(fixed["digests"]) <= set(old) and fixed["why"]
    return {**old, **fixed["digests"]}


@pytest.mark.parametrize("group", GROUPS)
def test_reproduces_the_code_before_the_redesign(group, stored):
    import torch

    torch.set_num_threads(1)
    got = golden.outputs(only=group)
    want = {k: v for k, v in stored.items() if k.split("/")[0] == group or (group == "evaluate" and
                                                                              k.startswith("rollout/"))}
    assert sorted(set(want) - set(got)) == []  # the new code may record more, never less
    assert [k for k in want if got[k] != want[k]] == []
