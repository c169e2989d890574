"""Reading a model file's YAML within bounds: UTF-8 text of at most :data:`MAX_MODEL_BYTES` bytes
and :data:`MAX_MODEL_NODES` YAML nodes, with libyaml's parser when PyYAML has it, no anchors or
aliases, and a number with an exponent and no dot (``6e-5``) read as a float, as in YAML 1.2 (YAML
1.1 reads it as a string). Every error is a ``ValueError`` naming the file. With nothing heavier
than PyYAML imported, so that a command line can refuse a broken file before the simulator loads;
what the document must hold: :mod:`pendubot_gym.dynamics.model_file`.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import yaml

__all__ = ["read_yaml", "MAX_MODEL_BYTES", "MAX_MODEL_NODES"]

#: Largest model file read (bytes, 256 KiB); a rig's model is a few kB. With the node budget below,
#: the densest file of this size (every value explicitly tagged, which the parser builds before any
#: check can run) loads or is refused in under 0.4 s at a load of 19 on 2 cores.
MAX_MODEL_BYTES = 1 << 18
#: Most YAML nodes (scalars, lists, mappings) read from one file, each costing some Python time
#: (about 10 us under load); a rig's model has a few hundred.
MAX_MODEL_NODES = 10_000

#: A float with an exponent and no dot (``6e-5``, ``1E+3``): YAML 1.2 reads it as a number, YAML 1.1
#: (PyYAML) as a string.
_EXPONENT_FLOAT = re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")
_BaseLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml's parser when PyYAML was built with it


class _TooLarge(yaml.YAMLError):
    """A file with more than :data:`MAX_MODEL_NODES` nodes."""


class _Loader(_BaseLoader):
    """PyYAML's safe loader with exponent floats, a node budget and no aliases."""

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self.resolved = self.built = 0

    def resolve(self, kind: Any, value: Any, implicit: Any) -> Any:
        # called for each node without an explicit tag as the parser builds it: a huge file stops early
        self.resolved += 1
        if self.resolved > MAX_MODEL_NODES:
            raise _TooLarge(f"more than {MAX_MODEL_NODES} YAML values")
        return super().resolve(kind, value, implicit)

    def construct_object(self, node: Any, deep: bool = False) -> Any:
        # a node met twice is an alias: walking the data would repeat it (exponentially, nested)
        if node in self.constructed_objects:
            raise yaml.constructor.ConstructorError(None, None, "anchors and aliases (*name) are not supported",
                                                    node.start_mark)
        self.built += 1  # every node, those with an explicit tag (which resolve never sees) too
        if self.built > MAX_MODEL_NODES:
            raise _TooLarge(f"more than {MAX_MODEL_NODES} YAML values")
        return super().construct_object(node, deep)


_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789"))


def read_yaml(path: str | os.PathLike, what: str = "model file") -> Any:
    """The YAML document of the file ``path`` (see the module docstring for the limits); a
    ``ValueError`` starting ``"{what} {path}"`` when it cannot be read or parsed."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_MODEL_BYTES + 1)
    except FileNotFoundError:
        raise ValueError(f"{what} {path} does not exist") from None
    except IsADirectoryError:
        raise ValueError(f"{what} {path} is a directory, not a file") from None
    except OSError as exc:
        raise ValueError(f"{what} {path} cannot be read: {exc.strerror or exc}") from None
    if len(raw) > MAX_MODEL_BYTES:
        raise ValueError(f"{what} {path} is larger than {MAX_MODEL_BYTES} bytes (a rig's model is a few kB)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} {path} is not UTF-8 text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r})"
                         ) from None
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 (a safe loader)
    except _TooLarge as exc:
        raise ValueError(f"{what} {path} holds {exc}") from None
    except RecursionError:
        raise ValueError(f"{what} {path} is nested too deeply") from None
    except Exception as exc:  # noqa: BLE001 - PyYAML's constructors raise more than YAMLError (int digits, dates)
        message = " ".join(str(exc).split())
        raise ValueError(f"{what} {path} is not valid YAML: {message}") from None
