"""The one spec grammar and loader build, for every default spec of the comparison (both plants),
RealAIGym's comparison and the elbow study, the policy the old parsers built: the same actions and
policy states (recorded by ``tests/golden_policies.py`` with the code before the redesign, commit
d2c80a8, on another machine: compared within the tolerances of ``tests/golden_numbers.py``), from
the repository and, through ``PENDUBOT_MODELS``, from another working directory (bit for bit with
the repository's, within this run)."""

from __future__ import annotations

from pathlib import Path

import golden_numbers
import golden_policies as golden
import numpy as np
import pytest

from pendubot_gym.policies import search

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def stored() -> dict[str, dict]:
    return golden_numbers.read(golden.NUMBERS)


@pytest.fixture(autouse=True)
def one_torch_thread():
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def test_the_default_specs_build_the_policies_they_built_before(stored):
    got = golden.outputs()
    assert sorted(got) == sorted(stored)  # the same default specs on both plants
    assert golden_numbers.mismatches(got, stored) == []


def test_the_same_from_another_directory_through_the_search_path(stored, tmp_path, monkeypatch):
    monkeypatch.setenv(search.ENV_VAR, str(Path(__file__).resolve().parents[1] / "models"))
    monkeypatch.chdir(tmp_path)
    got = golden.outputs()
    assert golden_numbers.mismatches(got, stored) == []
    monkeypatch.undo()
    here = golden.outputs()
    for name, steps in here.items():  # the same policies, bit for bit
        for a, b in zip(steps, got[name], strict=True):
            np.testing.assert_array_equal(a, b, err_msg=name)
