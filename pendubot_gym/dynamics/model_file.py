"""The model file: one YAML that describes a rig for the env (``gym.make(id, model=path)``, or
``model=<name>`` for a model shipped in :mod:`pendubot_gym.data`, e.g. ``"dfki_c1_identified"``).

Layout (keys other than ``params`` and ``friction`` are optional)::

    format: pendubot_gym.model/1
    name: dfki_c1_identified
    params:            # PendubotParams fields (SI; link inertias about the centres of mass),
      m1: 0.52         # or {preset: dfki_c1_hw, ...overrides}
      ...
      Ir1: 6.3e-05     # rotors: inertia (kg m^2) and gear ratio per joint
      gr1: 6.0
    friction:          # eq. (7) per joint, g1..g6 (N m, s/rad, s/rad, N m, s/rad, N m s/rad)
      actuated: [0.01, 120.0, 12.0, 0.15, 120.0, 0.002]
      unactuated: [0.0, 0.0, 0.0, 0.1, 80.0, 0.001]
    coulomb: tanh      # the Coulomb term g4 tanh(g5 v) (default) or g4 atan(g5 v) ("atan")
    actuation_delay: 0.004   # s: the command reaches the joint this late
    torque_lag: 0.0          # s: the recorded torque trails the acting one (a measured torque's filter)
    torque_input: commanded  # which recorded torque the model was fitted to
    identification: {...}    # provenance and uncertainty, free-form
    notes: ...               # free-form

Reading (:func:`pendubot_gym.dynamics.yaml_file.read_yaml`, which :func:`load_model` and
:func:`model_from_dfki_yaml` share): UTF-8 text of at most :data:`MAX_MODEL_BYTES` bytes and
:data:`MAX_MODEL_NODES` YAML nodes, with libyaml's parser when PyYAML has it, so that ``gym.make``
never spends seconds in a model file; no anchors or aliases; a number with an exponent and no dot
(``6e-5``) is a float, as in YAML 1.2 (YAML 1.1 reads it as a string). Every error a file's
contents cause is a ``ValueError`` naming the file (and the field).

:func:`model_from_dfki_yaml` reads RealAIGym's ``model_parameters.yml`` (their plant: inertias
about the joints, one motor type with ``Ir`` and ``gr`` at both joints, friction
``b q' + cf atan(100 q')``) into the same form, with their friction exactly: the ``atan``
Coulomb form with the coefficients ``(0, 0, 0, cf, 100, b)``
(:func:`pendubot_gym.dynamics.friction.atan_law`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pendubot_gym import data
from pendubot_gym.dynamics import checks, kernel
from pendubot_gym.dynamics.friction import (
    ATAN_K,
    JOINTS,
    atan_law,
    atan_law_torque,
    friction_torque,
    resolve_friction,
    validate_coulomb,
)
from pendubot_gym.dynamics.params import PendubotParams, plant_problem, resolve_params
from pendubot_gym.dynamics.yaml_file import MAX_MODEL_BYTES, MAX_MODEL_NODES, read_yaml

__all__ = ["ModelFile", "load_model", "model_path", "save_model", "model_from_dfki_yaml", "read_yaml", "FORMAT",
           "MAX_MODEL_BYTES", "MAX_MODEL_NODES"]

FORMAT = "pendubot_gym.model/1"
_KEYS = {"format", "name", "params", "friction", "coulomb", "actuation_delay", "torque_lag", "torque_input",
         "identification", "notes"}


@dataclass(frozen=True)
class ModelFile:
    """A rig's model: physical parameters (rotors included), friction ``(2, 6)`` (rows: actuated,
    unactuated joint) in the Coulomb form ``coulomb`` (``"tanh"``: eq. (7); ``"atan"``), actuation
    delay (s; the command acts this late), the lag of the recorded torque behind the acting one
    (s; a model of a *measured* torque input, for replays) and free-form provenance."""

    params: PendubotParams
    friction: np.ndarray
    actuation_delay: float = 0.0
    name: str = "model"
    torque_input: str | None = None
    identification: Mapping[str, Any] = field(default_factory=dict)
    torque_lag: float = 0.0
    coulomb: str = "tanh"
    path: Path | None = None  # the file it was read from (None: built in code)

    @property
    def source(self) -> str:
        """How errors name this model: ``"model file <path>"``, or ``"model <name>"`` without a file."""
        return f"model file {self.path}" if self.path is not None else f"model {self.name}"

    @property
    def replay_delay(self) -> float:
        """The delay (s) of a replay with the recorded torque: ``actuation_delay - torque_lag``."""
        return self.actuation_delay - self.torque_lag

    def env_kwargs(self) -> dict[str, Any]:
        """The ``gym.make`` keyword arguments of this model's plant (``params``, ``friction``, ``coulomb``)."""
        return {"params": self.params,
                "friction": {joint: tuple(float(v) for v in self.friction[j]) for j, joint in enumerate(JOINTS)},
                "coulomb": self.coulomb}

    def model_vector(self) -> np.ndarray:
        """The kernel's model vector ``(21,)`` of this plant."""

        return kernel.model_vector(self.params.theta, self.friction, self.params.rotor, self.coulomb)


def _spec_path(spec: Any) -> Path:
    """A model spec as a path: ``TypeError`` unless a string or a path, ``ValueError`` when empty."""
    if not isinstance(spec, (str, os.PathLike)):
        raise TypeError(f"a model is the path of a model file or a shipped model's name, got {type(spec).__name__}: "
                        f"{spec!r}")
    if not os.fspath(spec):
        raise ValueError("model file path is empty")
    return Path(spec)


def model_path(spec: str | Path) -> Path:
    """The file of a model spec: a path, or the name of a shipped model (``dfki_c1_identified``)
    when no such file exists; ``ValueError`` naming the shipped models otherwise (``TypeError``
    for a spec that is not a string or a path)."""
    path = _spec_path(spec)
    if path.exists():
        return path
    shipped = data.model_file(str(spec)) if path.name == str(spec) else None
    if shipped is not None:
        return shipped
    raise ValueError(f"model file {path} does not exist (the shipped models are {', '.join(data.model_names())})")


def _seconds(path: Path, doc: Mapping, key: str) -> float:
    v = doc.get(key, 0.0)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise ValueError(f"model file {path}: {key} must be a number of seconds >= 0, got {v!r}")
    return float(v)


def load_model(path: str | Path) -> ModelFile:
    """Read a model file (a path or a shipped model's name, :func:`model_path`); ``ValueError``
    naming the file and the field for anything wrong (``TypeError`` when ``path`` is neither a
    string nor a path)."""
    path = model_path(path)
    doc = read_yaml(path)
    if not isinstance(doc, Mapping):
        raise ValueError(f"model file {path} must hold a mapping with 'params' and 'friction', "
                         f"got {type(doc).__name__}")
    unknown = checks.unknown_keys(doc, _KEYS)
    if unknown:
        raise ValueError(f"model file {path}: unknown key(s) {unknown}; known: {sorted(_KEYS)}")
    if doc.get("format", FORMAT) != FORMAT:
        raise ValueError(f"model file {path}: format {doc.get('format')!r} is not {FORMAT!r}")
    for key in ("params", "friction"):
        if key not in doc:
            raise ValueError(f"model file {path}: missing '{key}'")
    try:
        params = resolve_params(doc["params"])
        friction = resolve_friction(doc["friction"])
        coulomb = validate_coulomb(doc.get("coulomb", "tanh"))
    except ValueError as exc:
        raise ValueError(f"model file {path}: {exc}") from None
    problem = plant_problem(params)
    if problem:
        raise ValueError(f"model file {path}: params: {problem}")
    times = {key: _seconds(path, doc, key) for key in ("actuation_delay", "torque_lag")}
    name = doc.get("name", path.stem)
    if isinstance(name, bool) or not isinstance(name, (str, int, float)):
        raise ValueError(f"model file {path}: name must be a text, got {name!r}")
    torque_input = doc.get("torque_input")
    if torque_input is not None and not isinstance(torque_input, str):
        raise ValueError(f"model file {path}: torque_input must be a text (commanded or measured), "
                         f"got {torque_input!r}")
    identification = doc.get("identification")
    if identification is not None and not isinstance(identification, Mapping):
        raise ValueError(f"model file {path}: identification must be a mapping (free-form provenance), "
                         f"got {type(identification).__name__}: {identification!r}"[:300])
    friction.flags.writeable = False
    return ModelFile(params, friction, times["actuation_delay"], str(name), torque_input, dict(identification or {}),
                     times["torque_lag"], coulomb=coulomb, path=path)


def _plain(value: Any) -> Any:
    """numpy scalars and arrays to plain YAML types."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value)
    if isinstance(value, (np.integer, int)) and not isinstance(value, bool):
        return int(value)
    return value


def save_model(model: ModelFile, path: str | Path, header: str = "") -> Path:
    """Write ``model`` as a model file (floats with full precision, so it loads back equal)."""
    path = Path(path)
    data = {
        "format": FORMAT,
        "name": model.name,
        "params": {k: float(v) for k, v in model.params.as_dict().items()},
        "friction": {joint: [float(v) for v in model.friction[j]] for j, joint in enumerate(JOINTS)},
    }
    if model.coulomb != "tanh":
        data["coulomb"] = model.coulomb
    data["actuation_delay"] = float(model.actuation_delay)
    if model.torque_lag:
        data["torque_lag"] = float(model.torque_lag)
    if model.torque_input is not None:
        data["torque_input"] = model.torque_input
    if model.identification:
        data["identification"] = _plain(model.identification)
    text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110)
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(comment + text)
    return path


def model_from_dfki_yaml(path: str | Path, v_max: float = 20.0) -> ModelFile:
    """RealAIGym's ``model_parameters.yml`` as a :class:`ModelFile` (see the module docstring);
    ``ValueError`` naming the file and the field for anything wrong. ``Ir`` defaults to 0 and ``gr``
    to 1 only when absent: a gear ratio of 0 is refused, not replaced. ``v_max`` (rad/s): the speed
    range over which the recorded check of the friction (the kernel's law against
    ``b v + cf atan(100 v)``) runs."""
    path = Path(path)
    doc = read_yaml(path, what="RealAIGym model_parameters.yml")
    need = ["m1", "m2", "l1", "l2", "r1", "r2", "I1", "I2", "g"]
    missing = [k for k in need if k not in (doc if isinstance(doc, Mapping) else {})]
    if missing:
        raise ValueError(f"{path}: not a double_pendulum model_parameters.yml, missing {missing}")

    def number(key: str, default: float | None = None) -> float:
        value = doc.get(key, default)
        try:
            return checks.real(f"{path}: {key}", value)
        except ValueError as exc:
            raise ValueError(f"RealAIGym model_parameters.yml {exc}") from None

    m1, m2, r1, r2 = (number(k) for k in ("m1", "m2", "r1", "r2"))
    ir, gr = number("Ir", 0.0), number("gr", 1.0)
    try:
        params = PendubotParams(m1=m1, m2=m2, l1=number("l1"), lc1=r1, lc2=r2, I1=number("I1") - m1 * r1**2,
                                I2=number("I2") - m2 * r2**2, g=number("g"), l2=number("l2"),
                                Ir1=ir, gr1=gr, Ir2=ir, gr2=gr)
        b = [number("b1", 0.0), number("b2", 0.0)]
        cf = [number("cf1", 0.0), number("cf2", 0.0)]
        for name, value in (("b1", b[0]), ("b2", b[1]), ("cf1", cf[0]), ("cf2", cf[1])):
            if value < 0:  # friction dissipates (the env refuses negative coefficients too)
                raise ValueError(f"atan law: {name} must be >= 0, got {value!r}")
        friction = np.vstack([atan_law(b[j], cf[j], ATAN_K) for j in range(2)])
    except ValueError as exc:
        message = str(exc)
        raise ValueError(message if message.startswith("RealAIGym") else
                         f"RealAIGym model_parameters.yml {path}: {message} (gr sets gr1 and gr2, Ir sets Ir1 and Ir2; "
                         "I1, I2 are about the joints)") from None
    problem = plant_problem(params)
    if problem:
        raise ValueError(f"RealAIGym model_parameters.yml {path}: {problem}")
    v = np.linspace(-v_max, v_max, 40001)
    worst = [float(np.abs(friction_torque(v, friction[j], "atan") - atan_law_torque(v, b[j], cf[j])).max())
             for j in range(2)]
    return ModelFile(params, friction, 0.0, path.stem, None,
                     {"source": str(path), "friction_law": "b v + cf atan(100 v), exact (Coulomb form atan)",
                      "b": b, "cf": cf, "friction_map_worst_error_Nm": worst, "friction_map_v_max": v_max},
                     coulomb="atan", path=path)
