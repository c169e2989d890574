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

:func:`model_from_dfki_yaml` reads RealAIGym's ``model_parameters.yml`` (their plant: inertias
about the joints, one motor type with ``Ir`` and ``gr`` at both joints, friction
``b q' + cf atan(100 q')``) into the same form, with their friction exactly: the ``atan``
Coulomb form with the coefficients ``(0, 0, 0, cf, 100, b)``
(:func:`pendubot_gym.dynamics.friction.atan_law`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pendubot_gym import data
from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.friction import (
    ATAN_K,
    JOINTS,
    atan_law,
    atan_law_torque,
    friction_torque,
    resolve_friction,
    validate_coulomb,
)
from pendubot_gym.dynamics.params import PendubotParams, resolve_params

__all__ = ["ModelFile", "load_model", "model_path", "save_model", "model_from_dfki_yaml", "FORMAT"]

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


def model_path(spec: str | Path) -> Path:
    """The file of a model spec: a path, or the name of a shipped model (``dfki_c1_identified``)
    when no such file exists; ``ValueError`` naming the shipped models otherwise."""
    path = Path(spec)
    if path.exists():
        return path
    shipped = data.model_file(str(spec)) if path.name == str(spec) else None
    if shipped is not None:
        return shipped
    raise ValueError(f"model file {path} does not exist (the shipped models are {', '.join(data.model_names())})")


def load_model(path: str | Path) -> ModelFile:
    """Read a model file (a path or a shipped model's name, :func:`model_path`); ``ValueError``
    naming the file and the field for anything wrong."""
    path = model_path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"model file {path} does not exist") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"model file {path} is not valid YAML: {exc}") from None
    if not isinstance(data, Mapping):
        raise ValueError(f"model file {path} must hold a mapping with 'params' and 'friction'")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ValueError(f"model file {path}: unknown key(s) {unknown}; known: {sorted(_KEYS)}")
    if data.get("format", FORMAT) != FORMAT:
        raise ValueError(f"model file {path}: format {data.get('format')!r} is not {FORMAT!r}")
    for key in ("params", "friction"):
        if key not in data:
            raise ValueError(f"model file {path}: missing '{key}'")
    try:
        params = resolve_params(data["params"])
        friction = resolve_friction(data["friction"])
        coulomb = validate_coulomb(data.get("coulomb", "tanh"))
    except ValueError as exc:
        raise ValueError(f"model file {path}: {exc}") from None
    times = {}
    for key in ("actuation_delay", "torque_lag"):
        v = data.get(key, 0.0)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ValueError(f"model file {path}: {key} must be a number of seconds >= 0, got {v!r}")
        times[key] = float(v)
    friction.flags.writeable = False
    return ModelFile(params, friction, times["actuation_delay"], str(data.get("name", path.stem)),
                     data.get("torque_input"), dict(data.get("identification") or {}), times["torque_lag"], coulomb)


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
    ``v_max`` (rad/s): the speed range over which the recorded check of the friction (the
    kernel's law against ``b v + cf atan(100 v)``) runs."""
    path = Path(path)
    data = yaml.safe_load(Path(path).read_text())
    need = ["m1", "m2", "l1", "l2", "r1", "r2", "I1", "I2", "g"]
    missing = [k for k in need if k not in (data or {})]
    if missing:
        raise ValueError(f"{path}: not a double_pendulum model_parameters.yml, missing {missing}")
    m1, m2, r1, r2 = (float(data[k]) for k in ("m1", "m2", "r1", "r2"))
    ir, gr = float(data.get("Ir", 0.0)), float(data.get("gr", 1.0)) or 1.0
    params = PendubotParams(m1=m1, m2=m2, l1=float(data["l1"]), lc1=r1, lc2=r2, I1=float(data["I1"]) - m1 * r1**2,
                            I2=float(data["I2"]) - m2 * r2**2, g=float(data["g"]), l2=float(data["l2"]),
                            Ir1=ir, gr1=gr, Ir2=ir, gr2=gr)
    b = [float(data.get("b1", 0.0)), float(data.get("b2", 0.0))]
    cf = [float(data.get("cf1", 0.0)), float(data.get("cf2", 0.0))]
    friction = np.vstack([atan_law(b[j], cf[j], ATAN_K) for j in range(2)])
    v = np.linspace(-v_max, v_max, 40001)
    worst = [float(np.abs(friction_torque(v, friction[j], "atan") - atan_law_torque(v, b[j], cf[j])).max())
             for j in range(2)]
    return ModelFile(params, friction, 0.0, path.stem, None,
                     {"source": str(path), "friction_law": "b v + cf atan(100 v), exact (Coulomb form atan)",
                      "b": b, "cf": cf, "friction_map_worst_error_Nm": worst, "friction_map_v_max": v_max},
                     coulomb="atan")
