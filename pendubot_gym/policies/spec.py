"""Every policy of the project from its spec, behind one interface (``agents.policy``).

``load_policy(spec, env, reference_overrides=None)`` builds any spec of the grammar
(:mod:`pendubot_gym.policies.grammar`, parsed by :func:`parse_spec`), with model and controller
folders found on the search path (:mod:`pendubot_gym.policies.search`):

* ``reference`` (``reference:paper``, ``reference:observer``), ``reference:lqr``,
  ``reference:plain``: :class:`agents.reference.ReferencePolicy` with the observer-based or the
  LQR balancing, the robust or (``plain``) the plain energy swing-up;
* ``reference:extended``: :class:`agents.extended.ExtendedReferencePolicy` (plants with an
  ``extended`` design only, or with ``@<design>``);
* a model folder (``model.zip``, ``:best`` for ``best_model.zip``, or a ``.zip`` in it):
  :class:`pendubot_gym.policies.sb3.SB3ModelPolicy`;
* a controller folder (``controller.yaml``): :func:`pendubot_gym.policies.controller_folder.
  load_controller`, a fallback it names built by this function on the same env;
* ``hybrid:<folder>``: :class:`pendubot_gym.policies.hybrid.HybridPolicy` (the model's swing-up,
  the reference's supervisor and balancing); ``extended-hybrid:<folder>``: the model in the
  extended reference's energy mode;
* a :class:`PolicySpec`, or an object with ``predict`` (returned as a policy).

``env`` is any env (or wrapper, or the batched env) of the id the policy will run on; the
reference parts read only its nominal description (preset, torque limit, control period).
``reference_overrides`` (a comparison plant's): for the paper's controller and the hybrid
(never the extended reference, whose designs are its own) its ``"design"`` key is the design when
the spec names none and the other keys are deep-merged into the settings; a spec's ``@<design>``
takes that design as configured, without the plant's overrides.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from agents.extended import ExtendedReferencePolicy
from agents.policy import Policy, as_policy
from agents.reference import ReferencePolicy
from pendubot_gym.policies.controller_folder import load_controller
from pendubot_gym.policies.grammar import DEFAULT_FILE, PolicySpec
from pendubot_gym.policies.hybrid import HybridPolicy
from pendubot_gym.policies.sb3 import SB3ModelPolicy
from pendubot_gym.policies.search import locate

__all__ = ["load_policy"]


def _reference_kwargs(design: str | None, reference_overrides: dict[str, Any] | None) -> dict[str, Any]:
    """``ReferencePolicy`` keyword arguments of a spec's design and a plant's overrides."""
    if design is not None:
        return {"design": design}
    overrides = dict(reference_overrides or {})
    plant_design = overrides.pop("design", None)
    kw: dict[str, Any] = {"overrides": overrides} if overrides else {}
    if plant_design is not None:
        kw["design"] = plant_design
    return kw


def load_policy(spec: Any, env: Any, reference_overrides: dict[str, Any] | None = None) -> Policy:
    """The policy named by ``spec`` for ``env`` (see the module docstring). A bad spec raises a
    one-line ``ValueError``; a folder not found a one-line ``FileNotFoundError``."""
    if isinstance(spec, Path):
        spec = str(spec)
    if not isinstance(spec, str | PolicySpec):
        return as_policy(spec)
    found = locate(spec)
    kw = _reference_kwargs(found.design, reference_overrides)
    if found.kind == "reference":
        if found.variant == "extended":
            return ExtendedReferencePolicy.from_env(env, design=found.design)
        return ReferencePolicy.from_env(env, use_observer=found.variant == "paper",
                                        robust_swing_up=found.variant != "plain", **kw)
    if found.kind == "controller":
        return load_controller(found.folder, lambda fallback: load_policy(fallback, env, reference_overrides))
    model = SB3ModelPolicy.load(found.folder, found.file or DEFAULT_FILE)
    if found.kind == "hybrid":
        return HybridPolicy.from_env(model, env, **kw)
    if found.kind == "extended-hybrid":
        return ExtendedReferencePolicy.from_env(env, design=found.design, swing_up_policy=model)
    return model
