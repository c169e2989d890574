"""The docs as a newcomer meets them: a short README with a table of contents, every relative link
and anchor of README.md, agents/README.md and docs/*.md resolving, every file under docs/ reachable
from the README, no pointer from code or docs to a docs/ file that does not exist, and no issue
numbers in code or docs, and no wording of the project's development where a user reads (the
pages, constraints.txt, every command's --help)."""

from __future__ import annotations

import importlib
import re
import unicodedata
from pathlib import Path

import pytest

from pendubot_gym.cli import main as cli_main
from pendubot_gym.cli.main import COMMANDS
from pendubot_gym.envs.settings import ARGUMENTS

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
PAGES = [README, ROOT / "agents" / "README.md", *DOCS]

LINK = re.compile(r"(?<!!)\[(?:[^\[\]]|\[[^\]]*\])*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^(```|~~~)")


def prose(text: str) -> str:
    """``text`` without fenced code blocks and inline code spans (links there are not links)."""
    kept, inside = [], False
    for line in text.splitlines():
        if FENCE.match(line.lstrip()):
            inside = not inside
            continue
        if not inside:
            kept.append(re.sub(r"`[^`]*`", "", line))
    return "\n".join(kept)


def headings(text: str) -> list[str]:
    """The ATX headings of a Markdown text, outside code blocks, as written."""
    return [m[2].strip() for m in (re.match(r"^(#{1,6})\s+(.*?)\s*#*\s*$", ln) for ln in prose_lines(text)) if m]


def prose_lines(text: str) -> list[str]:
    out, inside = [], False
    for line in text.splitlines():
        if FENCE.match(line.lstrip()):
            inside = not inside
            continue
        if not inside:
            out.append(line)
    return out


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: markup dropped, lower case, punctuation removed, spaces to '-'."""
    text = re.sub(r"`([^`]*)`", r"\1", heading)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = re.sub(r"[*_]{1,3}([^*_]+)[*_]{1,3}", r"\1", text).lower()
    kept = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LN")
    return kept.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for h in headings(path.read_text()):
        s = slug(h)
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else f"{s}-{n}")
    return out


def links(path: Path) -> list[str]:
    return LINK.findall(prose(path.read_text()))


def test_slug_matches_github():
    assert slug("Linearisation (35) and LQR (36)-(40)") == "linearisation-35-and-lqr-36-40"
    assert slug("The friction of the C.1 rig on eq. (7)") == "the-friction-of-the-c1-rig-on-eq-7"
    assert slug("Why `qa` — from the horizontal") == "why-qa--from-the-horizontal"


def test_the_link_finder_finds_links_and_skips_code():
    text = "see [a](x.md#b) and [[11]](y.md), `[c](z.md)`\n```\n[d](w.md)\n```\n![img](p.png)"
    assert LINK.findall(prose(text)) == ["x.md#b", "y.md"]


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_every_relative_link_and_anchor_resolves(page):
    assert page.exists(), page
    broken = []
    for target in links(page):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto: ...
            continue
        file, _, anchor = target.partition("#")
        dest = (page.parent / file).resolve() if file else page
        if not dest.exists():
            broken.append(f"{target}: no file {dest.relative_to(ROOT) if dest.is_relative_to(ROOT) else dest}")
        elif anchor and (dest.suffix != ".md" or anchor not in anchors(dest)):
            broken.append(f"{target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    assert not broken, f"{page.relative_to(ROOT)}: " + "; ".join(broken)


def test_readme_is_short_and_has_a_table_of_contents():
    text = README.read_text()
    assert len(text.splitlines()) <= 250
    lines = text.splitlines()
    assert "## Contents" in lines
    start = lines.index("## Contents") + 1
    toc = []
    for ln in lines[start:]:
        if ln.startswith("## "):
            break
        toc += re.findall(r"\]\(#([^)]+)\)", ln)
    sections = [slug(h[3:]) for h in prose_lines(text) if h.startswith("## ") and h != "## Contents"]
    assert toc == sections, "the table of contents lists every section of the README, in order"
    for needed in ("install", "quick-start", "the-environments", "policies", "main-commands", "where-to-read-more"):
        assert needed in sections, needed


#: A path into the repository as the docs write it (in prose, code spans or commands).
REPO_PATH = re.compile(r"(?<![\w/.:-])((?:configs|pendubot_gym|agents|scripts|models|tests|reports|docs)/[\w./-]*[\w/])"
                       r"(?![\w*<{])")
ENV_ID = re.compile(r"pendubot_gym/Pendubot\w+-v\d+")


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_every_repository_path_named_exists(page):
    """A file or folder the docs name (``configs/ppo.yml``, ``pendubot_gym/envs/env.py``, in prose or
    in a command) exists, so a moved file cannot leave the docs pointing at nothing."""
    named = {m for m in REPO_PATH.findall(page.read_text()) if not ENV_ID.fullmatch(m)}
    missing = sorted(m for m in named if not (ROOT / m.rstrip("/")).exists())
    assert not missing, f"{page.relative_to(ROOT)} names {missing}"


DOTTED = re.compile(r"(?<![\w/.])((?:pendubot_gym|agents)(?:\.\w+)+)")


def resolve(name: str) -> object:
    """The object a dotted name the docs write (``pendubot_gym.envs.sb3.make_sb3_vec_env``) stands
    for: its longest importable module prefix, then attributes."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError as exc:
            if exc.name and not exc.name.startswith(("pendubot_gym", "agents")):
                raise  # an optional dependency missing: not the docs' fault, but say so
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(name)


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_every_dotted_name_resolves(page):
    """A module, class or function the docs name by its dotted path exists there."""
    broken = []
    for name in sorted(set(DOTTED.findall(page.read_text()))):
        try:
            resolve(name)
        except (ModuleNotFoundError, AttributeError) as exc:
            broken.append(f"{name} ({exc})")
    assert not broken, f"{page.relative_to(ROOT)}: " + "; ".join(broken)


def test_every_doc_is_reachable_from_the_readme():
    linked = {(ROOT / t.partition("#")[0]).resolve() for t in links(README) if not t.startswith("#")}
    assert DOCS and not [d.name for d in DOCS if d.resolve() not in linked]


def test_docs_have_a_title_and_short_paragraphs():
    for page in [README, *DOCS]:
        text = page.read_text()
        assert text.startswith("# "), page.name
        for para in re.split(r"\n\s*\n", "\n".join(prose_lines(text))):
            if para.lstrip().startswith(("|", "-", "*", "1.", "2.", "3.", "4.")):
                continue  # tables and lists
            words = len(re.sub(r"`[^`]*`", "", para).split())  # prose words, code spans not counted
            assert words <= 150, f"{page.name}: a paragraph of {words} words: {para[:60]!r}"


SOURCES = [p for ext in ("py", "md", "yml", "yaml", "toml", "cfg", "sh") for p in ROOT.rglob(f"*.{ext}")
           if not {".git", "data", "results", "runs"} & set(p.relative_to(ROOT).parts)
           and not any(part.startswith(".venv") or part == "venv" for part in p.relative_to(ROOT).parts)]
SOURCES += [ROOT / ".ci" / "run", ROOT / ".importlinter"]


def test_pointers_to_docs_name_files_that_exist():
    missing = []
    for path in SOURCES:
        for name in re.findall(r"\bdocs/([\w.-]+\.md)", path.read_text(errors="replace")):
            if not (ROOT / "docs" / name).exists():
                missing.append(f"{path.relative_to(ROOT)}: docs/{name}")
    assert not missing, missing


def test_no_issue_numbers_in_code_or_docs():
    found = []
    for path in SOURCES:
        if path == Path(__file__).resolve():
            continue
        for i, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if re.search(r"\bissue\s?#?\d+", line, re.IGNORECASE):
                found.append(f"{path.relative_to(ROOT)}:{i}")
    assert not found, found


def test_the_env_reference_lists_every_argument():
    """docs/env.md's table of arguments: every keyword argument the env takes (the settings'
    arguments, ``render_mode`` and Gymnasium's ``max_episode_steps``), and no other."""
    text = (ROOT / "docs" / "env.md").read_text()
    table = text.split("\n## Arguments\n", 1)[1].split("\n## ", 1)[0]
    documented = {name for row in re.findall(r"^\| ((?:`\w+`(?:, )?)+) \|", table, re.MULTILINE)
                  for name in re.findall(r"`(\w+)`", row)}
    assert documented == {*ARGUMENTS, "render_mode", "max_episode_steps"}


#: Wording of the project's development, not of its use: a user reads none of it.
DEVELOPMENT_WORDING = re.compile(
    r"\bissues?\s?#?\d+|\(issue\b|\bthe issue'?s?\b|\bthe brief'?s?\b|\bthe seed's\b|\bthe seed paper\b|"
    r"\bdone[- ]when\b|this machine'?s\b|\bthe review\b|\bitem \d+ of\b|\bthe coordinator\b|\bround two\b",
    re.IGNORECASE)
#: Every ``pendubot`` command line with its own --help (a subcommand's subcommands included).
HELP_COMMANDS = [(name,) for name in COMMANDS] + [
    ("sweep", "run"), ("sweep", "status"), ("sweep", "report"), ("realaigym", "score"), ("realaigym", "benchmark"),
    ("benchmark", "env"), ("benchmark", "startup")]


def test_no_development_wording_where_a_user_reads():
    found = []
    for path in [*PAGES, ROOT / "constraints.txt"]:
        for i, line in enumerate(path.read_text().splitlines(), 1):
            if DEVELOPMENT_WORDING.search(line):
                found.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()[:100]}")
    assert not found, found
    numbered = "the paper (" + "issue" + " 12)"  # built, so that this file holds no such reference itself
    assert DEVELOPMENT_WORDING.search(numbered) and DEVELOPMENT_WORDING.search("the seed's code")
    assert not DEVELOPMENT_WORDING.search("every run has its own seed; the seeds differ")


@pytest.mark.parametrize("words", HELP_COMMANDS, ids=[" ".join(w) for w in HELP_COMMANDS])
def test_no_development_wording_in_the_help(words, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli_main.run_command(words[0], [*words[1:], "--help"], prog=f"pendubot {words[0]}",
                             invocation=("pendubot", words[0]))
    text = capsys.readouterr().out
    assert exit_.value.code == 0 and "usage:" in text
    assert not DEVELOPMENT_WORDING.search(text), DEVELOPMENT_WORDING.search(text)[0]
