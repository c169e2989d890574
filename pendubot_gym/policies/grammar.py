"""The policy spec grammar: one parser for every command and API (:func:`parse_spec`).

=====================================  ================================================================
spec                                   policy
=====================================  ================================================================
``reference`` (``reference:paper``,    the paper's controller, observer-based balancing
``reference:observer``)
``reference:lqr``                      the same with LQR balancing, no observer
``reference:plain``                    the plain energy swing-up (not the robust one) and LQR balancing
``reference:extended``                 the paper's controller extended to friction on the elbow
``<folder>``                           a saved SB3 model (``model.zip``) or a controller folder
                                       (``controller.yaml``)
``<folder>:best``                      that folder's ``best_model.zip``
``<folder>/<file>.zip``                that model zip
``hybrid:<folder>``                    that model's swing-up, the reference's supervisor and balancing
``extended-hybrid:<folder>``           that model in the extended reference's energy mode
=====================================  ================================================================

Every ``reference`` variant, ``hybrid:`` and ``extended-hybrid:`` takes ``@<design>`` at the end
(``reference@dfki_c1``, ``hybrid:models/ppo_PendubotSwingUp-v0@dfki_c1``): that design's gains
from the reference configuration. The folder of ``hybrid:`` and ``extended-hybrid:`` may carry
``:best`` or name a zip as above. A folder is found on the search path of
:mod:`pendubot_gym.policies.search` when loaded; parsing reads no file.

A folder's path may hold ``@``: in a hybrid, the text after the last ``@`` is the design only when
it cannot be the rest of the path, so ``hybrid:/runs/a@2/model.zip``, ``hybrid:/runs/a@2:best`` and
``hybrid:/runs/a@2/`` name the folder ``/runs/a@2``, while ``hybrid:/runs/a@2`` is the folder
``/runs/a`` with the design ``2`` (:meth:`PolicySpec.__str__` writes such a folder with the ``/``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import PurePath

__all__ = ["FORMS", "KINDS", "REFERENCE_VARIANTS", "PolicySpec", "parse_spec"]

#: Parsed kinds; a ``folder`` is an SB3 model or a controller folder, told apart by its files
#: (:func:`pendubot_gym.policies.spec.locate` gives ``sb3`` or ``controller``).
KINDS = ("reference", "folder", "hybrid", "extended-hybrid")
#: Located kinds of a ``folder`` spec.
FOLDER_KINDS = ("sb3", "controller")
#: The reference variants after ``reference:`` (``paper`` also written ``observer`` or left out).
REFERENCE_VARIANTS = ("paper", "lqr", "plain", "extended")
_VARIANT_ALIASES = {"paper": "paper", "observer": "paper", "lqr": "lqr", "plain": "plain",
                    "extended": "extended"}
#: The valid forms, for error messages.
FORMS = ("reference[:paper|:lqr|:plain|:extended][@<design>], <folder>[:best], <folder>/<file>.zip, "
         "hybrid:<folder>[@<design>], extended-hybrid:<folder>[@<design>]")
_DESIGN = re.compile(r"[A-Za-z0-9_.-]+")
# a word and a colon at the start: a kind prefix (one letter alone is a drive, ``C:\models``)
_PREFIX = re.compile(r"([A-Za-z][A-Za-z0-9_-]+):(.*)", re.DOTALL)
_HYBRIDS = ("hybrid", "extended-hybrid")
DEFAULT_FILE = "model.zip"
BEST_FILE = "best_model.zip"


@dataclass(frozen=True)
class PolicySpec:
    """A parsed policy spec.

    ``kind``: one of :data:`KINDS` (after :func:`pendubot_gym.policies.spec.locate` a ``folder``
    is ``sb3`` or ``controller``); ``variant``: the reference variant (:data:`REFERENCE_VARIANTS`,
    reference kind only); ``design``: the ``@<design>`` (None without); ``folder``: the folder as
    written (folder and hybrid kinds), or found (located); ``file``: the model zip in the folder
    (None: ``model.zip``, or the controller of a controller folder).
    """

    kind: str
    variant: str | None = None
    design: str | None = None
    folder: str | None = None
    file: str | None = None

    @property
    def needs_model(self) -> bool:
        """Whether the spec loads an SB3 model (and so needs stable_baselines3)."""
        return self.kind in ("sb3", "hybrid", "extended-hybrid") or (self.kind == "folder" and self.file is not None)

    def __str__(self) -> str:
        """The canonical spec (``parse_spec(str(s)) == s``)."""
        if self.kind == "reference":
            text = "reference" if self.variant == "paper" else f"reference:{self.variant}"
        else:
            folder = str(self.folder)
            if self.file == BEST_FILE:
                text = f"{folder}:best"
            elif self.file is not None:
                text = f"{folder.rstrip('/')}/{self.file}"
            else:
                text = folder
            if self.kind in _HYBRIDS:
                if self.design is None and self.file is None and "@" in text and _is_design(text.rsplit("@", 1)[1]):
                    text += "/"  # else its end would read as a design
                text = f"{self.kind}:{text}"
        return text if self.design is None else f"{text}@{self.design}"


def _bad(text: str, why: str) -> ValueError:
    return ValueError(f"policy {text!r}: {why}; valid forms: {FORMS}")


def _split_design(text: str, body: str) -> tuple[str, str | None]:
    """``body`` without a trailing ``@<design>``, and the design (None without one)."""
    if "@" not in body:
        return body, None
    body, design = body.rsplit("@", 1)
    if not design:
        raise _bad(text, "name a design after '@' (e.g. reference@dfki_c1)")
    if not _DESIGN.fullmatch(design):
        raise _bad(text, f"a design is a name of letters, digits, '_', '.', '-', got {design!r}")
    return body, design


def _is_design(tail: str) -> bool:
    """Whether the text after a hybrid's last ``@`` is a design, not the rest of the folder's path
    (a ``/``, or ``:best`` or ``<file>.zip`` at its end)."""
    return not ("/" in tail or "\\" in tail or tail.endswith((":best", ".zip")))


def _folder(text: str, body: str) -> tuple[str, str | None]:
    """``(folder, file)`` of a folder part: ``:best`` and a trailing ``<file>.zip`` split off."""
    file = None
    if body.endswith(":best"):
        body, file = body[: -len(":best")], BEST_FILE
    elif body.endswith(".zip"):
        path = PurePath(body)
        body, file = str(path.parent), path.name
    if not body:
        raise _bad(text, "name a folder")
    return body.rstrip("/") or body, file  # "runs/a/" is the folder "runs/a"


def parse_spec(text: str) -> PolicySpec:
    """The :class:`PolicySpec` of ``text`` (see the module docstring); a bad spec raises a one-line
    ``ValueError`` naming the valid forms. Reads no file."""
    if not isinstance(text, str):
        raise TypeError(f"a policy spec is a string, got {type(text).__name__}")
    if not text or text != text.strip() or "\n" in text:
        raise _bad(text, "empty, or blank at an end")
    if text == "reference" or text.startswith(("reference:", "reference@")):
        body, design = _split_design(text, text)
        if body != "reference" and not body.startswith("reference:"):
            raise _bad(text, "the design comes last")
        written = "paper" if body == "reference" else body[len("reference:"):]
        variant = _VARIANT_ALIASES.get(written)
        if variant is None:
            raise _bad(text, f"unknown reference variant {written!r}")
        return PolicySpec("reference", variant=variant, design=design)
    match = _PREFIX.fullmatch(text)
    if match and match.group(1) in _HYBRIDS:
        body = match.group(2)
        body, design = (_split_design(text, body) if "@" in body and _is_design(body.rsplit("@", 1)[1])
                        else (body, None))
        folder, file = _folder(text, body)
        return PolicySpec(match.group(1), design=design, folder=folder, file=file)
    if match and match.group(2) != "best":
        raise _bad(text, f"unknown kind {match.group(1)!r}")
    folder, file = _folder(text, text)
    return PolicySpec("folder", folder=folder, file=file)
