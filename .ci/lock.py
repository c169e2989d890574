"""Print constraints.txt: the version of every installed distribution in pendubot-gym's dependency
tree (its requirements and those of all its extras, transitively), from this interpreter's
environment.

    python .ci/lock.py > constraints.txt     # in a venv where the project and its extras are installed
"""

from __future__ import annotations

import re
import sys
from importlib import metadata

PROJECT = "pendubot-gym"
HEADER = """\
# Pins what CI and the README's commands install: every package of pendubot-gym's dependency tree
# (its requirements and all its extras', transitively) at the version installed when this was made.
# torch is pinned to 2.13.0, a CPU build; any other torch request may pull a multi-GB
# CUDA build. Regenerate (in a venv with the project and every extra installed):
#   python .ci/lock.py > constraints.txt
"""


def canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def requirements(dist: metadata.Distribution, extras: set[str]) -> list[str]:
    """Names ``dist`` requires, with the markers evaluated for ``extras`` on this interpreter."""
    from packaging.requirements import Requirement

    names = []
    for text in dist.requires or []:
        req = Requirement(text)
        if req.marker is None or any(req.marker.evaluate({"extra": e}) for e in (extras or {""})):
            names.append((canonical(req.name), set(req.extras)))
    return names


def tree() -> dict[str, str]:
    """``{name: version}`` of the project's dependency tree (the project itself left out)."""
    project = metadata.distribution(PROJECT)
    todo = [(canonical(PROJECT), set(project.metadata.get_all("Provides-Extra") or []))]
    seen: dict[str, str] = {}
    while todo:
        name, extras = todo.pop()
        try:
            dist = metadata.distribution(name)
        except metadata.PackageNotFoundError:
            continue  # a requirement for another platform or Python
        if name != canonical(PROJECT):
            if name in seen and not extras:
                continue
            seen[name] = dist.version
        todo += [(n, e) for n, e in requirements(dist, extras) if n not in seen or e]
    return seen


def main() -> int:
    # a local label (torch's +cpu) is dropped: ==2.13.0 matches the CPU wheel on disk (pip's find-links)
    pins = {name: version.split("+")[0] for name, version in tree().items()}
    sys.stdout.write(HEADER + "".join(f"{name}=={version}\n" for name, version in sorted(pins.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
