"""README.md and docs/ as a new user reads them: every Python block runs on its own in a fresh
interpreter, and CI (.ci/run) runs exactly the two commands at the top of the README."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
READMES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def fenced_blocks(path: Path, language: str) -> list[tuple[int, str]]:
    """``(line number, code)`` of every ```<language> block of a Markdown file."""
    blocks, lines = [], path.read_text().splitlines()
    i = 0
    while i < len(lines):
        if lines[i].strip() == f"```{language}":
            start, body = i + 1, []
            i += 1
            while not lines[i].startswith("```"):
                body.append(lines[i])
                i += 1
            blocks.append((start + 1, "\n".join(body) + "\n"))
        i += 1
    return blocks


PYTHON_BLOCKS = [(path, line, code) for path in READMES for line, code in fenced_blocks(path, "python")]


def test_the_readmes_have_python_blocks():
    per_file = {path.relative_to(ROOT).as_posix(): 0 for path in READMES}
    for path, _, _ in PYTHON_BLOCKS:
        per_file[path.relative_to(ROOT).as_posix()] += 1
    assert per_file["README.md"] >= 3  # the quick start, the batched env, the reference policy
    # the reference material's examples: the envs (batched, SB3), both references, RealAIGym, sysid
    for doc, n in (("docs/env.md", 2), ("docs/reference-policy.md", 1), ("docs/extended-reference.md", 1),
                   ("docs/realaigym.md", 1), ("docs/identification.md", 1)):
        assert per_file[doc] >= n, doc
    assert sum(per_file.values()) >= 9


@pytest.mark.parametrize("path, line, code", PYTHON_BLOCKS,
                         ids=[f"{p.relative_to(ROOT)}:{line}" for p, line, _ in PYTHON_BLOCKS])
def test_python_block_runs_on_its_own(tmp_path, path, line, code):
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    # run from an empty folder, as pasted into a fresh interpreter
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                            timeout=600)
    assert result.returncode == 0, f"{path.name}:{line} failed:\n{result.stderr[-3000:]}"


def readme_commands() -> list[str]:
    """The first two lines of README.md's first ```bash block, without their trailing comments."""
    _, code = fenced_blocks(ROOT / "README.md", "bash")[0]
    return [re.sub(r"\s+#.*$", "", line) for line in code.splitlines()[:2]]


def test_ci_runs_the_readmes_two_commands():
    first, second = readme_commands()
    # the first command: install what the main job needs, then the main job (the report)
    assert first.startswith('pip install -e ".[') and " -c constraints.txt && python scripts/compare.py --out " in first
    assert second.startswith('pip install -e ".[') and second.endswith("&& python -m pytest -q")
    printed = subprocess.run(["bash", str(ROOT / ".ci" / "run"), "--print"], capture_output=True, text=True,
                             timeout=60, check=True).stdout.splitlines()
    assert printed == [first, second]
    script = (ROOT / ".ci" / "run").read_text()
    # nothing installed by CI itself: what the commands install is all the user gets
    code = [ln for ln in script.splitlines() if not ln.lstrip().startswith("#")]
    assert not any("pip install" in ln for ln in code)
    assert any("-m venv" in ln for ln in code) and "SDL_VIDEODRIVER=dummy" in script


def test_the_readmes_first_command_installs_what_the_report_needs():
    """The first command names the extras of every optional package compare uses: rl (the models)
    and render (matplotlib, the plots). .ci/run fails when rl is dropped (compare stops with
    "stable_baselines3 is needed ..."), but stable-baselines3 itself depends on matplotlib, so a
    dropped render would go unnoticed by the run alone: this test is what fails then."""
    from pendubot_gym.cli import common as cli

    first, _ = readme_commands()
    extras = set(re.search(r'"\.\[([^\]]*)\]"', first)[1].split(","))
    needed = {cli.EXTRAS[module] for module in ("stable_baselines3", "torch", "matplotlib")}
    assert needed == {"rl", "render"} and needed <= extras, needed - extras


#: The command lines of the docs' bash blocks that run on the repository's own data, each with the
#: exit code a fresh checkout gets (a sweep report of a study not run yet is refused: nothing to
#: report, and no shipped report is touched).
RUNNABLE = {
    "python scripts/realaigym.py score tests/data/realaigym/": 0,
    "python scripts/sweep.py status configs/sweep/ppo_swingup.yml": 0,
    "python scripts/sweep.py report configs/sweep/ppo_swingup.yml --report-out results/": 2,
    "pendubot identify tests/data/dfki_c1_excerpt/": 0,
}


def bash_commands() -> list[tuple[str, int, str]]:
    """``(page, line, command)`` of every command of a ```bash block of the README and docs/, a
    backslash-continued command joined and its trailing comment dropped."""
    out = []
    for path in READMES:
        for start, code in fenced_blocks(path, "bash"):
            joined, first = "", None
            for k, line in enumerate(code.splitlines()):
                first = start + k if first is None else first
                joined += re.sub(r"\s+#.*$", "", line).rstrip()
                if joined.endswith("\\"):
                    joined = joined[:-1].rstrip() + " "
                    continue
                if joined.strip():
                    out.append((path.relative_to(ROOT).as_posix(), first, " ".join(joined.split())))
                joined, first = "", None
    return out


RUNNABLE_LINES = [(page, line, cmd) for page, line, cmd in bash_commands()
                  if any(cmd.startswith(prefix) for prefix in RUNNABLE)]


def test_the_docs_blocks_on_the_repositorys_data_are_there():
    for prefix in RUNNABLE:
        assert any(cmd.startswith(prefix) for _, _, cmd in RUNNABLE_LINES), prefix
    # no block reads files beside the checkout, which a clone does not have
    assert not [c for _, _, c in bash_commands() if "../" in c]


@pytest.mark.slow
@pytest.mark.parametrize("page, line, cmd", RUNNABLE_LINES, ids=[f"{p}:{n}" for p, n, _ in RUNNABLE_LINES])
def test_a_docs_block_runs_as_pasted_on_the_repositorys_data(tmp_path, page, line, cmd):
    """Run from a folder holding the checkout's scripts, configs and test data (as a clone does),
    so that what the command writes lands in that folder's results/, never in the repository."""
    for name in ("scripts", "configs", "tests", "models"):
        (tmp_path / name).symlink_to(ROOT / name)
    shipped = {p: p.read_bytes() for p in (ROOT / "reports").rglob("*") if p.is_file()}
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    words = cmd.split()
    words = [sys.executable, *words[1:]] if words[0] == "python" else [sys.executable, "-m", "pendubot_gym", *words[1:]]
    expanded = subprocess.run(["bash", "-c", 'printf "%s\\n" ' + " ".join(words[1:])], cwd=tmp_path,
                              capture_output=True, text=True, check=True).stdout.splitlines()  # the shell's glob
    result = subprocess.run([words[0], *expanded], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    expected = next(code for prefix, code in RUNNABLE.items() if cmd.startswith(prefix))
    assert result.returncode == expected, f"{page}:{line}: {cmd}\n{result.stderr[-2000:]}"
    if expected == 2:
        assert result.stderr.count("\n") == 1 and "nothing to report" in result.stderr
    assert not (tmp_path / "runs").exists(), "a read-only command created a study"
    assert {p: p.read_bytes() for p in (ROOT / "reports").rglob("*") if p.is_file()} == shipped
