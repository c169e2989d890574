"""What every command line of the project shares (``pendubot <command>`` and ``scripts/*.py``).

* :class:`ArgumentParser`: argparse with each option's default in its help, descriptions printed
  as written, a ``--debug`` switch, and parse errors as one line (``prog: error: ...``), exit 2.
* argparse types that refuse a bad value while parsing: :func:`int_at_least` (``positive_int``,
  ``nonnegative_int``), :func:`float_above` (``positive_float``), :func:`finite_float`,
  :func:`yaml_mapping`, :func:`env_id`.
* Checks to run before any long work: :func:`require` (an optional dependency, naming the extra
  that installs it), :func:`output_dir` / :func:`output_file` (can be written), :func:`check_env`
  (the env builds with these kwargs), :func:`user_errors` (turns given exception types raised by a
  step into a :class:`UsageError`).
* The options several commands take, each declared once here with one type and default:
  :func:`add_seed`, :func:`add_episodes`, :func:`add_json`, :func:`add_out`, :func:`add_models`
  (with :func:`use_models`), and the check of a policy spec before the policies load,
  :func:`check_policy`.
* :func:`run`: calls a command's ``main(argv)``; a :class:`UsageError` becomes one line on stderr
  and exit code 2; ``--debug`` or ``PENDUBOT_DEBUG=1`` shows the traceback instead.
  :func:`command_line` gives the command as it was typed, for the records a command writes.

A user's mistake raises :class:`UsageError`; any other exception is a bug and keeps its traceback.

Start-up cost: a command checks its arguments before the layers below load (they import scipy,
numba, python-control, torch: seconds). So this module and each command's arguments module
(:mod:`pendubot_gym.cli.args`) import nothing heavy, and :mod:`pendubot_gym.cli.main` imports a
command's work module only after its arguments are checked.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import importlib.util
import math
import os
import re
import shlex
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from types import ModuleType
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from pendubot_gym.policies.search import ENV_VAR, locate, use_models_dir

__all__ = [
    "DEBUG_ENV", "EXTRAS", "add_episodes", "add_json", "add_models", "add_out", "add_seed", "ArgumentParser",
    "available", "check_env", "check_policy", "command_line", "env_id", "finite_float", "float_above",
    "HelpFormatter", "install_hint", "installed", "int_at_least", "json_default", "nonnegative_int", "one_line",
    "one_torch_thread", "output_dir", "output_file", "positive_float", "positive_int", "probe_output_dir", "quoted",
    "require", "run", "UsageError", "use_models", "user_errors", "yaml_mapping",
]

#: Environment variable that shows tracebacks of usage errors (like ``--debug``).
DEBUG_ENV = "PENDUBOT_DEBUG"
#: The pyproject extra that installs each optional top-level module (kept equal to pyproject.toml by a test).
EXTRAS = {
    "stable_baselines3": "rl", "torch": "rl", "tensorboard": "rl", "tqdm": "rl", "rich": "rl",
    "pygame": "render", "moviepy": "render", "matplotlib": "render",
    "rl_zoo3": "zoo", "sb3_contrib": "zoo",  # sb3_contrib comes with rl_zoo3
    # optuna also comes with rl_zoo3; pandas: rl_zoo3 -optimize writes its trials table with it
    "optuna": "sweep", "sqlalchemy": "sweep", "psycopg": "sweep", "pandas": "sweep",
    "can": "rig",  # python-can
    "pytest": "dev", "hypothesis": "dev",
    "motor_driver": "dev",  # mini-cheetah-motor-driver-socketcan: the codec's reference in the tests
}


#: The command as typed before its arguments (``pendubot train``, ``python scripts/train.py``),
#: set by :func:`run` for :func:`command_line`.
_INVOCATION: ContextVar[tuple[str, ...] | None] = ContextVar("pendubot_invocation", default=None)
#: The name :func:`run` runs a command as (``train.py``, ``pendubot train``), for the parsers' messages.
_PROG: ContextVar[str | None] = ContextVar("pendubot_prog", default=None)


class UsageError(Exception):
    """A user's mistake (bad option, missing file, missing extra): one line on stderr, exit code 2."""


def one_line(text: Any) -> str:
    """``text`` (or an exception's message) on one line."""
    return " ".join(str(text).split())


def install_hint(extra: str) -> str:
    return f"pip install -e '.[{extra}]' -c constraints.txt"


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Descriptions as written; ``(default: x)`` after every option's help, except for flags (off
    unless given) and ``None`` defaults (the help then says in words what happens by default)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or (action.nargs == 0 and action.default is False):
            return action.help
        return super()._get_help_string(action)


class ArgumentParser(argparse.ArgumentParser):
    """The project's parser: :class:`HelpFormatter`, ``--debug``, one-line errors with exit code 2."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        prog, running = kwargs.get("prog"), _PROG.get()
        if running and isinstance(prog, str) and prog.startswith("pendubot "):
            # run as another name (a script, an alias): `pendubot train` -> `train.py`
            kwargs["prog"] = " ".join([running, *prog.split(" ")[2:]])
        super().__init__(*args, **kwargs)
        self.add_argument("--debug", action="store_true",
                          help=f"show the full traceback of an error (also {DEBUG_ENV}=1)")

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {one_line(message)} (see --help)\n")


# -- argparse types ---------------------------------------------------------------------------------


def int_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse type: an integer ``>= minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


positive_int = int_at_least(1)
nonnegative_int = int_at_least(0)


def finite_float(text: str) -> float:
    """An argparse type: a finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def float_above(minimum: float, inclusive: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number ``> minimum`` (``>=`` with ``inclusive``)."""

    def parse(text: str) -> float:
        value = finite_float(text)
        if value < minimum or (value == minimum and not inclusive):
            raise argparse.ArgumentTypeError(f"must be {'>=' if inclusive else '>'} {minimum:g}, got {text}")
        return value

    parse.__name__ = f"number {'>=' if inclusive else '>'} {minimum:g}"
    return parse


positive_float = float_above(0.0)


def yaml_mapping(text: str) -> dict[str, Any]:
    """An argparse type: a YAML (or JSON) mapping such as ``'{reward_weights: {upright: 5}}'``."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or one_line(exc)
        raise argparse.ArgumentTypeError(f"not valid YAML ({problem}): {text!r}") from None
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"must be a mapping such as '{{key: value}}', got {text!r}")
    return value


def env_id(text: str) -> str:
    """An argparse type: a registered Gymnasium id (the pendubot ids are registered first)."""
    if text in gym.registry:
        return text
    ids = sorted(gym.registry)
    close = difflib.get_close_matches(text, ids, n=3, cutoff=0.6)
    ours = [i for i in ids if i.startswith("pendubot_gym/")]
    hint = f"did you mean {', '.join(close)}?" if close else f"the pendubot ids are {', '.join(ours)}"
    raise argparse.ArgumentTypeError(f"unknown env id {text!r}; {hint}")


# -- checks before the work -------------------------------------------------------------------------


def installed(module: str) -> bool:
    """Whether the top-level package of ``module`` is installed (nothing is imported)."""
    try:
        return importlib.util.find_spec(module.split(".")[0]) is not None
    except (ImportError, ValueError):
        return False


def available(module: str, purpose: str = "") -> None:
    """Raise :class:`UsageError` naming the extra that installs ``module`` when it is not
    installed; nothing is imported (a check that costs milliseconds, before the work)."""
    top = module.split(".")[0]
    if not installed(top):
        extra = EXTRAS.get(top)
        hint = f": {install_hint(extra)}" if extra else ""
        raise UsageError(f"{top} is needed{' ' + purpose if purpose else ''}{hint}")


def require(module: str, purpose: str = "") -> ModuleType:
    """Import ``module``, or raise :class:`UsageError` naming the extra that installs it."""
    available(module, purpose)
    return importlib.import_module(module)


def output_dir(path: str | Path, flag: str = "--out") -> Path:
    """``path`` as a folder that exists (created) and can be written, else :class:`UsageError`."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{flag} {path} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise UsageError(f"{flag} {path}: cannot create or write this folder ({exc.strerror or one_line(exc)})"
                         ) from exc
    return path


def probe_output_dir(path: str | Path, flag: str = "--out") -> None:
    """:func:`output_dir`'s check of ``path``, leaving nothing behind (the folders it had to make
    are removed again): a bad output path is refused before a long validation, and a refusal after
    it leaves no empty folder."""
    path = Path(path)
    made, folder = [], path
    while not folder.exists() and folder != folder.parent:
        made.append(folder)
        folder = folder.parent
    output_dir(path, flag)
    for folder in made:  # the deepest first
        folder.rmdir()


def output_file(path: str | Path, flag: str, suffixes: Sequence[str] = ()) -> Path:
    """``path`` as a file that can be written (its folder is created), else :class:`UsageError`;
    with ``suffixes`` (e.g. ``(".png", ".pdf")``) its extension must be one of them, checked first
    so that a picture's wrong format stops the command before the work, not after it."""
    path = Path(path)
    if path.is_dir():
        raise UsageError(f"{flag} {path} is a folder, not a file")
    if suffixes and path.suffix.lower() not in suffixes:
        raise UsageError(f"{flag} {path}: the extension must be one of {', '.join(suffixes)}"
                         f" (got {path.suffix or 'none'})")
    output_dir(path.parent if str(path.parent) else ".", flag=f"{flag}'s folder")
    if path.exists() and not os.access(path, os.W_OK):
        raise UsageError(f"{flag} {path} cannot be written: permission denied")
    return path


_GYM_SUFFIX = re.compile(r" was raised from the environment creator for .*$")


def check_env(env_id: str, env_kwargs: dict[str, Any] | None = None, flag: str = "--env-kwargs") -> None:
    """Build and reset ``env_id`` once with ``env_kwargs``: a bad argument (the env's ``ValueError``
    or ``TypeError`` naming it) becomes a :class:`UsageError` before any long work.
    ``max_episode_steps`` (Gymnasium's own argument) must be an integer >= 1: Gymnasium reads a
    negative one as no limit, and the evaluations need episodes that end."""
    steps = (env_kwargs or {}).get("max_episode_steps")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps < 1):
        raise UsageError(f"{flag}: max_episode_steps must be an integer >= 1 (the steps of an episode), got {steps!r}")
    try:
        env = gym.make(env_id, **(env_kwargs or {}))
        try:
            env.reset(seed=0)
        finally:
            env.close()
    except (ValueError, TypeError) as exc:
        # gym.make re-raises a creator's TypeError with the id and every kwarg appended: the
        # env's own message already names the bad argument
        message = _GYM_SUFFIX.sub("", one_line(exc))
        raise UsageError(f"{flag}: {message}") from exc


@contextmanager
def user_errors(*types: type[BaseException], prefix: str = "") -> Iterator[None]:
    """Inside the block, an exception of one of ``types`` becomes a :class:`UsageError` (``prefix``
    + its message); use it around a step whose failures are the user's input (a model file, a
    config), not around the work itself. A message that starts with ``prefix`` already keeps it once."""
    try:
        yield
    except types as exc:
        message = one_line(exc)
        raise UsageError(message if prefix and message.startswith(prefix) else f"{prefix}{message}") from exc


def one_torch_thread() -> None:
    """Run torch (when installed: the rl extra) on one thread: a learner's small network per step
    is fastest so, and on few cores torch's threads fight the envs' for them."""
    if installed("torch"):
        import torch  # optional dependency (the rl extra)

        torch.set_num_threads(1)


# -- the shared options -----------------------------------------------------------------------------


def add_seed(parser: argparse.ArgumentParser, help: str = "seed of the first episode (episode i uses seed + i)"
             ) -> None:
    """``--seed``: an integer >= 0, default 0."""
    parser.add_argument("--seed", type=nonnegative_int, default=0, help=help)


def add_episodes(parser: argparse.ArgumentParser, help: str = "seeded episodes") -> None:
    """``--episodes``: an integer >= 1, default 100."""
    parser.add_argument("--episodes", type=positive_int, default=100, help=help)


def add_json(parser: argparse.ArgumentParser, help: str = "also write the results to this JSON file") -> None:
    """``--json FILE``: a path, default none (check it with :func:`output_file` before the work)."""
    parser.add_argument("--json", type=Path, default=None, help=f"{help} (default: print only)")


def add_out(parser: argparse.ArgumentParser, default: str | None, help: str = "output folder (created)",
            required: bool = False) -> None:
    """``--out``: a path (a folder unless the command says otherwise), the command's default
    results folder (check it with :func:`output_dir` or :func:`output_file` before the work)."""
    if required:
        parser.add_argument("--out", type=Path, required=True, help=help)
    else:
        parser.add_argument("--out", type=Path, default=None if default is None else Path(default), help=help)


def add_models(parser: argparse.ArgumentParser) -> None:
    """``--models DIR``: a folder of model and controller folders searched before
    ``$PENDUBOT_MODELS`` and ``./models`` (:mod:`pendubot_gym.policies.search`); default none."""
    parser.add_argument("--models", type=Path, default=None, metavar="DIR",
                        help=f"a folder of model and controller folders, searched before ${ENV_VAR} and ./models "
                             "(default: those two)")


def use_models(args: argparse.Namespace) -> None:
    """Put ``--models DIR`` first on the search path (for this process and those it starts), or
    :class:`UsageError` when it is not a folder."""
    if getattr(args, "models", None) is not None:
        with user_errors(ValueError):
            use_models_dir(args.models)


def check_policy(spec: str, prefix: str = "") -> None:
    """The folder a policy spec names is found on the search path, before the policies load
    (a missing model answered in milliseconds), else :class:`UsageError` naming the spec and every
    place looked, after ``prefix``. A malformed spec is left to the loader's message."""
    try:
        locate(spec)
    except FileNotFoundError as exc:
        raise UsageError(f"{prefix}{one_line(exc)}") from exc
    except ValueError:
        pass


# -- running ----------------------------------------------------------------------------------------


def command_line(name: str, argv: Sequence[str]) -> list[str]:
    """The command that was run: its invocation (``pendubot <name>`` unless :func:`run` was told
    another, e.g. ``python scripts/train.py`` by a script) and ``argv``, as a list of words."""
    return [*(_INVOCATION.get() or ("pendubot", name)), *argv]


def quoted(words: Sequence[str]) -> str:
    """``words`` as one shell command line."""
    return " ".join(shlex.quote(w) for w in words)


def debug_requested(argv: list[str]) -> bool:
    return "--debug" in argv or os.environ.get(DEBUG_ENV, "") not in ("", "0")


_STATUS = {"shown": False}


def status(text: str) -> None:
    """A transient status line on stderr while a command checks its input (loading the policies):
    on a terminal one line rewritten in place and erased before an error line (so that a mistake
    still reads as one line), elsewhere nothing."""
    if sys.stderr.isatty():
        sys.stderr.write(f"\r\033[K{text}")
        sys.stderr.flush()
        _STATUS["shown"] = True


def clear_status() -> None:
    """Erase the line :func:`status` left, if any."""
    if _STATUS["shown"]:
        sys.stderr.write("\r\033[K")
        sys.stderr.flush()
        _STATUS["shown"] = False


def run(main: Callable[[list[str]], Any], argv: list[str] | None = None, prog: str | None = None,
        invocation: Sequence[str] | None = None) -> int:
    """``main(argv)`` as a command: 0 when it returns (or the exit status it returns as an
    ``int``: ``pendubot run-rig``'s 1 after a safety stop), 2 and one line on stderr for a
    :class:`UsageError` (the traceback with ``--debug`` or ``PENDUBOT_DEBUG=1``), 130 on Ctrl-C.
    ``invocation``: the words that ran it (for :func:`command_line`; default ``pendubot <name>``)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    prog = prog or Path(sys.argv[0]).name
    token = _INVOCATION.set(tuple(invocation) if invocation else None)
    prog_token = _PROG.set(prog)
    try:
        result = main(argv)
    except UsageError as exc:
        clear_status()
        if debug_requested(argv):
            raise
        print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if debug_requested(argv):
            raise
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    finally:
        _INVOCATION.reset(token)
        _PROG.reset(prog_token)
    return result if type(result) is int else 0


def json_default(obj: Any) -> Any:
    """``json.dump(..., default=json_default)``: numpy scalars as Python numbers, arrays as lists."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
