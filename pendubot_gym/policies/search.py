"""Where model and controller folders are found: the search path.

A folder named in a policy spec (``models/ppo_PendubotSwingUp-v0``, ``ppo_PendubotSwingUp-v0``,
``/abs/path``) is looked for, in this order:

1. as written: an absolute path, or relative to the working directory;
2. in each directory of the environment variable ``PENDUBOT_MODELS`` (``os.pathsep``-separated;
   a command's ``--models DIR`` puts ``DIR`` first, :func:`use_models_dir`);
3. in ``./models`` of the working directory.

In a search directory a relative name is tried as written and, when it starts with ``models/``,
without that part, so the spec ``models/<name>`` of the shipped reports resolves from anywhere
once ``PENDUBOT_MODELS`` points at a folder of models. The first candidate that is a directory
holding the file the spec needs (``model.zip``, ``controller.yaml``, ...) wins; none: a one-line
``FileNotFoundError`` naming the spec and every place looked.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from pendubot_gym.policies.grammar import DEFAULT_FILE, FOLDER_KINDS, PolicySpec, parse_spec

__all__ = ["CONTROLLER_FILE", "ENV_VAR", "LOCAL_DIR", "RECORD_FILE", "candidates", "find_folder", "locate",
           "model_folders", "record_file", "search_dirs", "use_models_dir"]

#: The environment variable of extra search directories.
ENV_VAR = "PENDUBOT_MODELS"
#: The last search directory, relative to the working directory.
LOCAL_DIR = "models"
#: The file that makes a folder a controller folder.
CONTROLLER_FILE = "controller.yaml"
#: The training record a model folder may hold (``env_id``, ``algo``, ...).
RECORD_FILE = "record.json"


def search_dirs() -> list[Path]:
    """The search directories after the folder as written: ``PENDUBOT_MODELS``'s, then ``./models``
    (as given, not resolved; empty entries skipped)."""
    dirs = [Path(d).expanduser() for d in os.environ.get(ENV_VAR, "").split(os.pathsep) if d]
    return dirs + [Path(LOCAL_DIR)]


def use_models_dir(path: str | Path) -> Path:
    """Put ``path`` first among the search directories (a command's ``--models DIR``) for this
    process and the processes it starts, through ``PENDUBOT_MODELS``; returns it absolute.
    Raises ``ValueError`` (one line) when it is not a directory."""
    folder = Path(path).expanduser()
    if not folder.is_dir():
        raise ValueError(f"--models {path}: not a directory")
    folder = folder.resolve()
    rest = os.environ.get(ENV_VAR, "")
    os.environ[ENV_VAR] = os.pathsep.join([str(folder), rest]) if rest else str(folder)
    return folder


def candidates(folder: str | Path) -> list[Path]:
    """Every place ``folder`` is looked for, in order, without repeats (see the module docstring)."""
    written = Path(folder).expanduser()
    out = [written]
    if not written.is_absolute():
        parts = written.parts
        tails = [written] + ([Path(*parts[1:])] if len(parts) > 1 and parts[0] == LOCAL_DIR else [])
        out += [d / tail for d in search_dirs() for tail in tails]
    seen: set[str] = set()
    unique = []
    for path in out:
        key = os.path.normpath(os.path.abspath(path))
        if key not in seen:
            seen.add(key)
            unique.append(path)
    return unique


def find_folder(folder: str | Path, holds: Sequence[str] = (), label: str | None = None, what: str = "folder"
                ) -> Path:
    """The first of :func:`candidates` that is a directory holding one of the files ``holds``
    (any directory when empty), as an absolute path. None: a one-line ``FileNotFoundError``
    ``"<label>: no <what> at '<folder>': no folder with <holds> in <every place looked> ..."``
    (``label`` default: ``policy '<folder>'``)."""
    places = candidates(folder)
    for path in places:
        if path.is_dir() and (not holds or any((path / name).is_file() for name in holds)):
            return path.resolve()
    label = f"policy {str(folder)!r}" if label is None else label
    looked = ", ".join(str(p) for p in places)
    with_files = f" with {' or '.join(holds)}" if holds else ""
    raise FileNotFoundError(f"{label}: no {what} at {str(folder)!r}: no folder{with_files} in {looked} (add a "
                            f"directory to {ENV_VAR} or pass --models DIR)")


def model_folders(holds: Sequence[str] = ("model.zip",)) -> dict[str, Path]:
    """The folders in the search directories holding one of ``holds``, by name (a name found in
    two directories: the first), sorted by name."""
    found: dict[str, Path] = {}
    for d in search_dirs():
        if not d.is_dir():
            continue
        for path in sorted(d.iterdir()):
            if path.is_dir() and path.name not in found and any((path / n).is_file() for n in holds):
                found[path.name] = path
    return dict(sorted(found.items()))


def locate(spec: str | PolicySpec) -> PolicySpec:
    """``spec`` (parsed if a string) with its folder found on the search path (an absolute path)
    and a ``folder`` told apart: ``sb3`` (a model zip) or ``controller`` (``controller.yaml``;
    it wins when a folder holds both and no zip is named). A reference spec is returned as is.
    Raises ``FileNotFoundError`` (one line, every place looked) when no folder holds what the
    spec needs."""
    label = f"policy {str(spec)!r}"
    spec = spec if isinstance(spec, PolicySpec) else parse_spec(spec)
    if spec.kind == "reference" or spec.kind in FOLDER_KINDS:
        return spec
    if spec.kind == "folder" and spec.file is None:
        path = find_folder(spec.folder, (DEFAULT_FILE, CONTROLLER_FILE), label, "SB3 model")
        kind = "controller" if (path / CONTROLLER_FILE).is_file() else "sb3"
        return replace(spec, kind=kind, folder=str(path))
    try:
        path = find_folder(spec.folder, (spec.file or DEFAULT_FILE,), label, "SB3 model")
    except FileNotFoundError as exc:
        whole = f"{spec.folder}@{spec.design}"
        if spec.design is not None and any(p.is_dir() for p in candidates(whole)):
            raise FileNotFoundError(f"{exc}; the folder {whole!r} exists: a folder whose name ends in "
                                    f"'@{spec.design}' is written with a '/' after it ({spec.kind}:{whole}/)") from None
        raise
    return replace(spec, kind="sb3" if spec.kind == "folder" else spec.kind, folder=str(path))


def record_file(spec: str | PolicySpec) -> Path | None:
    """The ``record.json`` of the folder ``spec`` names (a folder or a hybrid's, found on the
    search path), None for a reference spec, a folder not found or one without a record."""
    spec = spec if isinstance(spec, PolicySpec) else parse_spec(spec)
    if spec.folder is None:
        return None
    try:
        return find_folder(spec.folder, (RECORD_FILE,)) / RECORD_FILE
    except FileNotFoundError:
        return None
