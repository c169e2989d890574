"""Speed benchmarks: the envs' steps per second, and the start-up and error-answer times of the package.

    pendubot benchmark env [--steps 20000] [--vector-steps 1000] [--json out.json]
    pendubot benchmark startup [--repeats 7] [--json out.json]

env: every env id stepped through gym.make and Acrobot-v1 the same way; gym.vector.SyncVectorEnv
of the single env (the baseline for batching); the batched env (gym.make_vec, PendubotVectorEnv) at
64 / 1024 / 4096 sub-envs, each a full 1000-step episode plus the autoreset, in env-steps per
second summed over sub-envs; the bare compiled RK4 loop over the same kernel, the limit (see
pendubot_gym.benchmarks.speed). Each row is the best of --repeats timed runs; 10 ms control steps
of ten 1 ms RK4 substeps with the shoulder friction on. The ratios at the end are the project's
targets; the load average is printed because other processes on the machine's cores slow the
threaded rows first.

startup: import pendubot_gym against import gymnasium in fresh interpreters (--repeats each, in
turn, the median counts; target: at most 1.5 times), then the wall time of each command of a list
of user mistakes until its one-line answer (target: at most 2 s, exit code 2); see
pendubot_gym.benchmarks.startup.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

from pendubot_gym.cli import common as cli

__all__ = ["build_parser", "build_env_parser", "build_startup_parser", "main"]

#: Targets of ``startup``: the import ratio and the seconds to answer a mistake.
IMPORT_RATIO_TARGET = 1.5
MISTAKE_SECONDS_TARGET = 2.0


def _env_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps", type=cli.positive_int, default=20_000,
                        help="env steps per timed run of a single env")
    parser.add_argument("--vector-steps", type=cli.positive_int, default=1000, help="batched steps per timed run")
    parser.add_argument("--sizes", type=cli.positive_int, nargs="+", default=[64, 1024, 4096],
                        help="batched env sizes")
    parser.add_argument("--sync-envs", type=cli.positive_int, default=64, help="sub-envs of the SyncVectorEnv baseline")
    parser.add_argument("--repeats", type=cli.positive_int, default=3, help="timed runs per row (the best counts)")
    cli.add_json(parser, help="also write the figures as JSON")


def _startup_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--repeats", type=cli.positive_int, default=7,
                        help="fresh interpreters per import (the median counts)")
    parser.add_argument("--imports-only", action="store_true", help="time the imports only, not the mistakes")
    cli.add_json(parser, help="also write the figures as JSON")


def build_env_parser(prog: str = "pendubot benchmark env") -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog=prog, description=__doc__)
    _env_options(parser)
    return parser


def build_startup_parser(prog: str = "pendubot benchmark startup") -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog=prog, description=__doc__)
    _startup_options(parser)
    return parser


def build_parser() -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog="pendubot benchmark", description=__doc__)
    sub = parser.add_subparsers(dest="what", required=True, metavar="{env,startup}",
                                help="env: steps per second; startup: import and error-answer times")
    _env_options(sub.add_parser("env", help="steps per second of the envs", formatter_class=cli.HelpFormatter,
                                description="Steps per second of the envs (see pendubot benchmark --help)."))
    _startup_options(sub.add_parser("startup", help="import and error-answer times",
                                    formatter_class=cli.HelpFormatter,
                                    description="Start-up cost (see pendubot benchmark --help)."))
    return parser


def _env(args: argparse.Namespace) -> dict[str, Any]:
    # after the checks (cli.common: start-up cost)
    import pendubot_gym
    from pendubot_gym.benchmarks import speed

    load_start = os.getloadavg()[0]
    swing_up, substeps = speed.SWING_UP, speed.SUBSTEPS
    rows: dict[str, float] = {"Acrobot-v1": speed.steps_per_second("Acrobot-v1", args.steps, repeats=args.repeats)}
    for env_id in pendubot_gym.ENV_IDS:
        rows[env_id] = speed.steps_per_second(env_id, args.steps, repeats=args.repeats)
    acrobot = rows["Acrobot-v1"]
    single = rows[swing_up]
    print(f"{'env (through gym.make)':48s} {'steps/s':>10s} {'x Acrobot-v1':>13s}")
    for env_id, rate in rows.items():
        print(f"{env_id:48s} {rate:10.0f} {rate / acrobot:13.2f}")

    bare = speed.bare_kernel_substep_seconds(args.steps)
    env_substep = 1.0 / (single * substeps)
    print(f"\nRK4 substep (10 per 10 ms step, friction on): bare kernel loop {bare * 1e9:.0f} ns, "
          f"inside PendubotSwingUp-v0 {env_substep * 1e9:.0f} ns ({env_substep / bare:.2f}x the bare loop)")

    # Batched: SyncVectorEnv of the single env, then the native batched env.
    sync_steps = max(50, args.vector_steps // 4)
    sync_rate, _ = speed.vector_steps_per_second(swing_up, args.sync_envs, sync_steps, mode="sync",
                                                 repeats=args.repeats)
    # (the Sync rows run a quarter episode: the single env's reset cost is in its own rows above)
    vector: dict[str, dict] = {}
    vector_label = f"SyncVectorEnv x{args.sync_envs} (single env)"
    print(f"\n{'batched ' + swing_up + ' (env-steps/s)':48s} {'steps/s':>10s} {'x Acrobot-v1':>13s} {'x Sync':>8s}")
    print(f"{vector_label:48s} {sync_rate:10.0f} {sync_rate / acrobot:13.2f} {1.0:8.2f}")
    vector[vector_label] = {"num_envs": args.sync_envs, "steps_per_second": sync_rate}
    for n in args.sizes:
        rate, parallel = speed.vector_steps_per_second(swing_up, n, args.vector_steps, repeats=args.repeats)
        label = f"PendubotVectorEnv x{n}"
        threads = "threads" if parallel else "serial"
        print(f"{label:48s} {rate:10.0f} {rate / acrobot:13.2f} {rate / sync_rate:8.2f}  ({threads})")
        vector[label] = {"num_envs": n, "steps_per_second": rate, "parallel": bool(parallel)}

    big = max(args.sizes)
    big_row = vector[f"PendubotVectorEnv x{big}"]
    bare_serial = speed.bare_batch_substep_seconds(big, args.vector_steps, parallel=False, repeats=1)
    bare_parallel = speed.bare_batch_substep_seconds(big, args.vector_steps, parallel=True, repeats=args.repeats)
    bare_batch = bare_parallel if big_row["parallel"] else bare_serial
    vec_substep = 1.0 / (big_row["steps_per_second"] * substeps)
    print(f"\nRK4 substep over {big} rows (wall time per row-substep): bare integrate_batch "
          f"{bare_serial * 1e9:.0f} ns, integrate_batch_parallel {bare_parallel * 1e9:.0f} ns; inside "
          f"PendubotVectorEnv x{big} {vec_substep * 1e9:.0f} ns "
          f"({vec_substep / bare_batch:.2f}x the bare loop run the same way)")

    ratios = {
        "single_env_vs_acrobot": single / acrobot,
        f"vector_{big}_vs_acrobot": big_row["steps_per_second"] / acrobot,
        f"vector_{big}_substep_vs_bare_loop": vec_substep / bare_batch,
        f"vector_{big}_vs_sync": big_row["steps_per_second"] / sync_rate,
    }
    load_end = os.getloadavg()[0]
    print("\ntargets: single env >= 2x Acrobot-v1 | batched x4096 >= 25x Acrobot-v1 | batched substep <= 2x bare loop")
    print(f"ratios:  single env {ratios['single_env_vs_acrobot']:.2f}x | batched x{big} "
          f"{ratios[f'vector_{big}_vs_acrobot']:.2f}x | batched substep "
          f"{ratios[f'vector_{big}_substep_vs_bare_loop']:.2f}x   (load average {load_start:.2f} at start, "
          f"{load_end:.2f} at end, {os.cpu_count()} cores)")
    return {
        "steps_per_second": rows,
        "ratio_to_acrobot": {k: v / acrobot for k, v in rows.items()},
        "bare_kernel_substep_ns": bare * 1e9,
        "env_substep_ns": env_substep * 1e9,
        "vector": vector,
        "bare_batch_substep_ns": {"serial": bare_serial * 1e9, "parallel": bare_parallel * 1e9, "rows": big},
        "vector_substep_ns": vec_substep * 1e9,
        "ratios": ratios,
        "load_average": {"start": load_start, "end": load_end, "cores": os.cpu_count()},
    }


def _startup(args: argparse.Namespace) -> dict[str, Any]:
    from pendubot_gym.benchmarks import startup  # after the checks (cli.common: start-up cost)

    load_start = os.getloadavg()[0]
    times = startup.compare_imports(repeats=args.repeats)
    med = {m: startup.median(v) for m, v in times.items()}
    ratio = med["pendubot_gym"] / med["gymnasium"]
    print(f"{'import (fresh interpreter, in-process time)':44s} {'median s':>9s}  repeats (s)")
    for module, values in times.items():
        print(f"{'import ' + module:44s} {med[module]:9.3f}  " + " ".join(f"{v:.3f}" for v in values))
    verdict = "ok" if ratio <= IMPORT_RATIO_TARGET else "ABOVE TARGET"
    print(f"ratio pendubot_gym / gymnasium: {ratio:.2f}x (target <= {IMPORT_RATIO_TARGET:g}x: {verdict})")
    out: dict[str, Any] = {"imports": times, "median_s": med, "ratio": ratio, "mistakes": []}
    if not args.imports_only:
        print(f"\n{'mistake':20s} {'s':>6s} {'exit':>4s}  command -> answer (wall time, interpreter included; "
              f"target <= {MISTAKE_SECONDS_TARGET:g} s, exit 2, one line)")
        for res in startup.time_mistakes():
            flag = "" if res.one_line and res.seconds <= MISTAKE_SECONDS_TARGET else "  <-- ABOVE TARGET" \
                if res.one_line else "  <-- NOT ONE LINE"
            print(f"{res.mistake.kind:20s} {res.seconds:6.2f} {res.code:4d}  pendubot {cli.quoted(res.mistake.argv)}"
                  f" -> {cli.one_line(res.stderr)[:110]}{flag}")
            out["mistakes"].append({"kind": res.mistake.kind, "argv": list(res.mistake.argv), "code": res.code,
                                    "seconds": res.seconds, "one_line": res.one_line, "stderr": res.stderr})
    load_end = os.getloadavg()[0]
    print(f"\nload average {load_start:.2f} at start, {load_end:.2f} at end, {os.cpu_count()} cores")
    out["load_average"] = {"start": load_start, "end": load_end, "cores": os.cpu_count()}
    return out


def main(argv: list[str]) -> dict[str, Any]:
    args = build_parser().parse_args(argv)
    if args.json is not None:
        cli.output_file(args.json, "--json")
    out = _env(args) if args.what == "env" else _startup(args)
    if args.json is not None:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {args.json}")
    return out
