"""``pendubot compare``'s arguments (also ``scripts/compare.py`` and ``pendubot-compare``): the
parser, the default policies, and the checks before the protocol loads (each policy's folder
found, the fixed options of ``--protocol realaigym-v2``, the extras, the output folder). The run:
:mod:`pendubot_gym.cli.compare`."""

from __future__ import annotations

import argparse

from pendubot_gym.cli import common as pcli
from pendubot_gym.policies.grammar import PolicySpec, parse_spec
from pendubot_gym.policies.search import ENV_VAR, locate, model_folders

__all__ = ["C1_MODELS", "DESCRIPTION", "HYBRID_LEARNER", "PLANT_NAMES", "PROTOCOLS", "REFERENCE_SPECS",
           "build_parser", "check", "default_policies", "parse"]

REFERENCE_SPECS = ["reference", "reference:lqr", "reference:plain"]
#: ``--plant`` choices: the names of ``pendubot_gym.benchmarks.comparison.PLANTS`` (a test keeps them
#: equal), written out so that the arguments are checked before that module loads.
PLANT_NAMES = ("dfki_c1", "eom2015")
#: ``--protocol`` choices, the default first.
PROTOCOLS = ("project", "realaigym-v2")
#: Options fixed by ``--protocol realaigym-v2`` (their levels, repeats, plant and run length).
_REALAIGYM_FIXED = ("plant", "episodes", "levels", "repeats", "pulse_runs", "duration")
#: The extended reference and the models trained on the C.1 rig: dfki_c1 only.
C1_MODELS = ("ppo_PendubotC1SwingUpFriction-v0", "sac_dfki_c1_PendubotSwingUp-v0")
#: The learner of the default hybrid (eom2015).
HYBRID_LEARNER = "ppo_PendubotSwingUp-v0"


def default_policies(plant: str) -> list[str]:
    """The reference, its ablations, each model folder on the search path
    (:mod:`pendubot_gym.policies.search`, named ``models/<name>``) and the hybrid (eom2015 only
    for the learners trained there at 10 ms); on dfki_c1 also the extended reference, the models
    trained on the C.1 rig and their extended hybrid."""
    specs = list(REFERENCE_SPECS)
    names = list(model_folders())
    if plant == "eom2015":
        specs += [f"models/{name}" for name in names if name not in C1_MODELS]
        if HYBRID_LEARNER in names:
            specs.append(f"hybrid:models/{HYBRID_LEARNER}")
    if plant == "dfki_c1":
        specs.append("reference:extended")
        for name in names:
            if name in C1_MODELS:
                specs += [f"models/{name}", f"extended-hybrid:models/{name}"]
    return specs


DESCRIPTION = """Compare the project's policies under one seeded protocol and write the report.

  python scripts/compare.py --out results/compare           # all policies on eom2015
  python scripts/compare.py --plant dfki_c1 --out results/compare_dfki
  python scripts/compare.py --quick --out /tmp/cmp          # a tiny budget (smoke test)
  python scripts/compare.py --policies reference models/ppo_PendubotSwingUp-v0 --out results/two
  python scripts/compare.py --protocol realaigym-v2 --out results/realaigym

Policies: reference (the paper's controller), reference:lqr (no observer), reference:plain (the
plain energy swing-up and LQR), a model folder with model.zip (models/<name>, or <folder>:best for
best_model.zip), hybrid:<model folder> (the learner's swing-up, the reference's balancing);
on --plant dfki_c1 also reference:extended (the extended reference for friction on the elbow) and
extended-hybrid:<model folder> (the learner in its energy mode). A folder is looked for as written,
then in --models DIR, in each directory of $PENDUBOT_MODELS and in ./models; the default policies
are the model folders found there.
Writes report.md, results.json, CSV tables and PNG plots into --out. The protocol (nominal and
randomised-friction swing-ups, then the robustness benchmark) is
pendubot_gym/benchmarks/comparison.py; the report pendubot_gym/reporting/comparison.py.

--protocol realaigym-v2 runs RealAIGym's simulation and robustness leaderboards v2 exactly
(pendubot_gym/benchmarks/realaigym; their plant, levels, repeats and success rules, so --plant, --episodes,
--levels, --repeats, --pulse-runs and --duration do not apply) and puts the policies in one table
with the published leaderboard rows; its default policies are reference,
models/realaigym_trajopt_tvlqr and models/realaigym_residual_ppo; with --quick the robustness
benchmark runs a sample of each category (marked: not the leaderboard's scores)."""


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``pendubot-compare`` / ``scripts/compare.py``."""
    p = pcli.ArgumentParser(prog="pendubot compare", description=DESCRIPTION)
    pcli.add_out(p, "results/compare")
    p.add_argument("--protocol", choices=PROTOCOLS, default=PROTOCOLS[0],
                   help="project: this project's protocol on --plant; realaigym-v2: RealAIGym's simulation and "
                        "robustness leaderboards v2 as published (their C.1 plant), beside their published rows")
    p.add_argument("--plant", choices=PLANT_NAMES, default="eom2015",
                   help="the plant and success rule of the protocol")
    p.add_argument("--policies", nargs="+", default=None, metavar="SPEC",
                   help="policy specs (default: reference, reference:lqr, reference:plain, every models/* folder "
                        "and hybrid:models/ppo_PendubotSwingUp-v0; the learners on eom2015 only; realaigym-v2: "
                        "reference, models/realaigym_trajopt_tvlqr and models/realaigym_residual_ppo)")
    pcli.add_episodes(p, help="episodes of the nominal and of the randomised-friction swing-up")
    p.add_argument("--levels", type=pcli.int_at_least(2), default=21,
                   help="levels per robustness sweep (the friction category's elbow sweeps have a fixed 11)")
    p.add_argument("--repeats", type=pcli.positive_int, default=10, help="runs per noise level")
    p.add_argument("--pulse-runs", type=pcli.positive_int, default=50, help="runs with random torque pulses")
    pcli.add_seed(p, help="seed of the first run of each category")
    p.add_argument("--duration", type=pcli.positive_float, default=None,
                   help="episode length in s (default: the plant's, 10 s)")
    p.add_argument("--loop-runs", type=pcli.positive_int, default=14,
                   help="runs stepped one env at a time to time the batched speed-up (and, realaigym-v2, to check "
                        "its successes)")
    p.add_argument("--quick", action="store_true",
                   help="tiny budget: 3 episodes, 3 levels, 2 repeats, 2 pulse runs, 5 s episodes (realaigym-v2: 2 "
                        "robustness runs per category, marked as a sample)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    pcli.add_models(p)
    p.add_argument("--serial", action="store_true",
                   help="step the batched envs serially (otherwise each env measures whether numba's threads "
                        "are faster and uses them if so; --protocol realaigym-v2 always steps serially: its one RK4 "
                        "step per row and control step is too short for threads)")
    return p


def _located(spec: str, plant: str) -> PolicySpec:
    """``spec`` parsed and its folder found (:func:`pendubot_gym.policies.search.locate`), or a
    :class:`pendubot_gym.cli.common.UsageError` naming the valid specs, the models found and
    every place looked."""
    try:
        parsed = parse_spec(spec)
    except ValueError as exc:
        raise pcli.UsageError(pcli.one_line(exc)) from exc
    if parsed.kind == "reference" and parsed.variant == "extended" and parsed.design is None and plant != "dfki_c1":
        raise pcli.UsageError(f"policy {spec!r} has gains for --plant dfki_c1 only (got {plant})")
    try:
        return locate(parsed)
    except FileNotFoundError as exc:
        # the hybrids of the models found are left to the forms: the line stays short
        valid = [s for s in default_policies(plant) if "hybrid:" not in s]
        kinds = "hybrid:<model folder>" + (", extended-hybrid:<model folder>" if plant == "dfki_c1" else "")
        raise pcli.UsageError(
            f"unknown policy {spec!r} (no such folder): on --plant {plant} use {', '.join(valid)}, another model "
            f"folder or {kinds} (more folders: --models DIR or ${ENV_VAR})") from exc


def check(args: argparse.Namespace) -> None:
    """Every check that needs neither the protocol nor a policy built: the policy specs parsed and
    their folders found (``specs`` and ``located`` set, ``--protocol project``), the options
    ``--protocol realaigym-v2`` fixes left alone, the optional packages, the output folder (left
    as it was). Raises :class:`pendubot_gym.cli.common.UsageError` with one line naming the problem."""
    pcli.use_models(args)
    if args.protocol == "realaigym-v2":
        parser = build_parser()
        for name in _REALAIGYM_FIXED:
            if getattr(args, name) != parser.get_default(name) and not (name == "plant" and args.plant == "dfki_c1"):
                raise pcli.UsageError(f"--{name.replace('_', '-')} does not apply to --protocol realaigym-v2 (its "
                                      "plant, levels, repeats and run length are RealAIGym's)")
        for spec in args.policies or ():
            pcli.check_policy(spec)
        pcli.probe_output_dir(args.out)
        pcli.available("matplotlib", "for the report's plots")
        return
    specs = list(args.policies) if args.policies else default_policies(args.plant)
    located = [_located(spec, args.plant) for spec in specs]
    learned = [spec for spec, found in zip(specs, located, strict=True) if found.kind != "reference"]
    pcli.probe_output_dir(args.out)
    pcli.available("matplotlib", "for the report's plots")
    if learned:
        pcli.available("stable_baselines3", f"to run {learned[0]}")
    args.specs, args.located = specs, located


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments (``--quick``'s budget applied, ``--protocol project``), :func:`check`-ed."""
    args = build_parser().parse_args(argv)
    if args.protocol == "project" and args.quick:
        args.episodes, args.levels, args.repeats, args.pulse_runs = 3, 3, 2, 2
        args.duration = args.duration or 5.0
        args.loop_runs = min(args.loop_runs, 7)
    check(args)
    pcli.status("pendubot compare: loading the protocol and the policies")  # the seconds before the work's first line
    return args
