"""The one spec grammar and loader build, for every default spec of the comparison (both plants),
RealAIGym's comparison and the elbow study, the policy the old parsers built: the same actions and
policy states bit for bit (digests recorded by ``tests/golden_policies.py`` with the code before
the redesign, commit d2c80a8), from the repository and, through ``PENDUBOT_MODELS``, from
another working directory."""

from __future__ import annotations

import json
from pathlib import Path

import golden_policies as golden
import pytest

from pendubot_gym.policies import search

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def stored() -> dict[str, str]:
    return json.loads(golden.GOLDEN.read_text())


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
    assert [k for k in stored if got[k] != stored[k]] == []


def test_the_same_from_another_directory_through_the_search_path(stored, tmp_path, monkeypatch):
    monkeypatch.setenv(search.ENV_VAR, str(Path(__file__).resolve().parents[1] / "models"))
    monkeypatch.chdir(tmp_path)
    got = golden.outputs()
    assert [k for k in stored if got.get(k) != stored[k]] == []
