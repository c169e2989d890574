"""One way to get every policy of the project behind the same interface (``agents.policy``).

``load_policy(spec, env)``:

* ``"reference"`` (alias ``"reference:paper"``): the paper's controller, observer-based balancing
  (``ReferencePolicy.from_env``); ``"reference:lqr"`` the same without the observer; either with
  ``@<design>`` (``"reference@dfki_c1"``) takes that design's gains (``configs/reference.yaml``),
  e.g. for a rig loaded from a model file;
* ``"reference:extended"``: the paper's controller extended to friction on the elbow
  (:class:`agents.extended.ExtendedReferencePolicy`; plants with an ``extended`` design only;
  ``"reference:extended@dfki_c1"`` takes that design for any plant);
* a model folder (``models/ppo_PendubotBalanceRandomized-v0``) or a ``.zip`` inside one: a saved
  SB3 model with its ``VecNormalize`` statistics (:class:`pendubot_gym.policies.sb3.SB3ModelPolicy`);
  ``<folder>:best`` takes ``best_model.zip``;
* ``"hybrid:<folder>"``: that model as the swing-up, handing over to the reference balancing
  (:class:`pendubot_gym.policies.hybrid.HybridPolicy`); ``"hybrid:<folder>@<design>"`` with that design;
* ``"extended-hybrid:<folder>"``: that model in the extended reference's energy mode, handing over
  to its rigid swing-up and balances (``ExtendedReferencePolicy(swing_up_policy=...)``); also
  with ``@<design>``;
* an object that already is a policy, or anything with ``predict``: returned as a policy.

``env`` is any env (or wrapper) of the id the policy will run on; the reference parts read only
its nominal description (preset, torque limit, control period).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from agents.extended import ExtendedReferencePolicy
from agents.policy import Policy, as_policy
from agents.reference import ReferencePolicy
from pendubot_gym.policies.hybrid import HybridPolicy
from pendubot_gym.policies.sb3 import SB3ModelPolicy

__all__ = ["load_policy"]


def _model(spec: str) -> Policy:

    file = "model.zip"
    if spec.endswith(":best"):
        spec, file = spec[: -len(":best")], "best_model.zip"
    path = Path(spec)
    if path.suffix == ".zip":
        path, file = path.parent, path.name
    if not (path / file).exists():
        raise FileNotFoundError(f"no SB3 model at {path / file} (policy spec {spec!r})")
    return SB3ModelPolicy.load(path, file)


def _design_suffix(spec: str, text: str) -> tuple[str, str | None]:
    """``text`` without a trailing ``@<design>``, and the design (None without one)."""
    if "@" not in text:
        return text, None
    body, design = text.rsplit("@", 1)
    if not design:
        raise ValueError(f"policy spec {spec!r}: name a design after '@' (e.g. reference@dfki_c1)")
    return body, design


def load_policy(spec: Any, env: Any) -> Policy:
    """The policy named by ``spec`` for ``env`` (see the module docstring)."""
    if not isinstance(spec, str | Path):
        return as_policy(spec)
    spec = str(spec)
    if spec.startswith("extended-hybrid:"):

        folder, design = _design_suffix(spec, spec[len("extended-hybrid:"):])
        return ExtendedReferencePolicy.from_env(env, design=design, swing_up_policy=_model(folder))
    if spec.startswith("hybrid:"):

        folder, design = _design_suffix(spec, spec[len("hybrid:"):])
        return HybridPolicy.from_env(_model(folder), env, design=design)
    base, design = _design_suffix(spec, spec)
    if base in ("reference", "reference:paper", "reference:observer", "reference:lqr"):

        return ReferencePolicy.from_env(env, use_observer=base != "reference:lqr", design=design)
    if base == "reference:extended":

        return ExtendedReferencePolicy.from_env(env, design=design)
    return _model(spec)
