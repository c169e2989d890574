"""``pendubot benchmark``'s work: the envs' steps per second (:mod:`pendubot_gym.benchmarks.speed`)
or the start-up and error-answer times (:mod:`pendubot_gym.benchmarks.startup`), printed with the
targets and written as JSON. Its arguments and their checks: :mod:`pendubot_gym.cli.args.benchmark`."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

from pendubot_gym.benchmarks import speed, startup
from pendubot_gym.cli import common as cli
from pendubot_gym.cli.args import benchmark as command_args
from pendubot_gym.envs.registry import ENV_IDS

__all__ = ["IMPORT_RATIO_TARGET", "MISTAKE_SECONDS_TARGET", "main", "run"]

#: Targets of ``startup``: the import ratio and the seconds to answer a mistake.
IMPORT_RATIO_TARGET = 1.5
MISTAKE_SECONDS_TARGET = 2.0


def _env(args: argparse.Namespace) -> dict[str, Any]:
    load_start = os.getloadavg()[0]
    swing_up, substeps = speed.SWING_UP, speed.SUBSTEPS
    rows: dict[str, float] = {"Acrobot-v1": speed.steps_per_second("Acrobot-v1", args.steps, repeats=args.repeats)}
    for env_id in ENV_IDS:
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
        results = startup.time_mistakes()
        for res in results:
            flag = "" if res.one_line and res.seconds <= MISTAKE_SECONDS_TARGET else "  <-- ABOVE TARGET" \
                if res.one_line else "  <-- NOT ONE LINE"
            print(f"{res.mistake.kind:20s} {res.seconds:6.2f} {res.code:4d}  pendubot {cli.quoted(res.mistake.argv)}"
                  f" -> {cli.one_line(res.stderr)[:110]}{flag}")
            out["mistakes"].append({"kind": res.mistake.kind, "argv": list(res.mistake.argv), "code": res.code,
                                    "seconds": res.seconds, "one_line": res.one_line, "stderr": res.stderr})
        slow = startup.worst(results)
        bad = sum(not r.one_line for r in results)
        verdict = "ok" if slow.seconds <= MISTAKE_SECONDS_TARGET and not bad else "NOT MET"
        print(f"worst case of the {len(results)} mistakes: {slow.seconds:.2f} s, pendubot "
              f"{cli.quoted(slow.mistake.argv)}; {bad} not answered in one line with exit code 2 "
              f"(target <= {MISTAKE_SECONDS_TARGET:g} s, all one line: {verdict})")
        out["worst"] = {"argv": list(slow.mistake.argv), "seconds": slow.seconds, "not_one_line": bad}
    load_end = os.getloadavg()[0]
    print(f"\nload average {load_start:.2f} at start, {load_end:.2f} at end, {os.cpu_count()} cores")
    out["load_average"] = {"start": load_start, "end": load_end, "cores": os.cpu_count()}
    return out


def run(args: argparse.Namespace, argv: list[str]) -> dict[str, Any]:
    """The benchmark of checked ``args`` (:func:`pendubot_gym.cli.args.benchmark.parse`)."""
    out = _env(args) if args.what == "env" else _startup(args)
    if args.json is not None:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {args.json}")
    return out


def main(argv: list[str]) -> dict[str, Any]:
    """``pendubot benchmark ARGV``: parse and check, then run."""
    return run(command_args.parse(argv), argv)
