"""How often a preset evolves a held grasp (issue 24): its hit rate over seeds 0..N-1.

    python benches/quick_hit_rate.py --preset quick --seeds 10 --out DIR [--set KEY=VALUE]...

Runs ``evolve`` (the package's public API) once per seed, one run directory per seed in
``DIR/seed_XX``, one after the other on all cores, then evaluates each run's final champion
(the best genome of its last generation) again from its genes. A seed is a **hit** when that
champion holds the object in at least one trial (the project's ``held`` outcome). It prints
one row per seed (best F re-evaluated, trials held and grasped, wall time, the first
generation whose best genome held a trial, the share of the cores the run got) and the line
``hit rate: k/N held >= 1 trial; median wall time ...``.

``--at G,...`` also scores each run as if it had stopped after G generations: a run started
with G generations is the first G generations of a longer one, bit for bit (``evolve``
extends runs that way), so its champion is the best genome of generation G-1 and its wall
time the run's own ``wall_s`` at that row. That screens several budgets with one set of runs.

The wall time is what ``evolve`` logs (``history.csv``'s ``wall_s``); other processes on the
machine slow it, so the load average and the CPU share this process got are printed too. A
run directory that is already complete is reused, not run again (with the CPU share and load
saved in ``DIR/seed_XX.json`` when it ran, if that record is there). Nothing is asserted: it
is measured.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Optional

import numpy as np

from prehension_rs import Evaluator, PrehensionError, evolve, load_config
from prehension_rs._files import atomic_write_text
from prehension_rs.analysis import open_run
from prehension_rs.config import EvolutionSettings
from prehension_rs.run_dir import read_history


def _cpu_s() -> float:
    """CPU time of this process and all its threads (user + system, s)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _load() -> str:
    """The 1-minute load average, or '?' where /proc/loadavg is not readable."""
    try:
        return Path("/proc/loadavg").read_text(encoding="ascii").split()[0]
    except (OSError, IndexError):
        return "?"


def _run_seed(config: str, run_dir: Path, seed: int, threads: Optional[int]) -> Optional[float]:
    """Run (or finish) one seed's evolution; the CPU share it got of the cores (None if the
    run directory was already complete and nothing ran)."""
    generations = EvolutionSettings.from_config(config).generations
    rep_history = run_dir / "rep_00" / "history.csv"
    if rep_history.is_file() and len(read_history(rep_history)) >= generations:
        return None
    cpu0, wall0 = _cpu_s(), time.perf_counter()
    resume = (run_dir / "config.toml").is_file()
    evolve(config, run_dir, seed=seed, threads=threads, progress=False, resume=resume)
    wall = time.perf_counter() - wall0
    cores = threads or os.cpu_count() or 1
    return (_cpu_s() - cpu0) / (wall * cores)


def _measure(run_dir: Path, budgets: list[int], threads: Optional[int]) -> list[dict[str, Any]]:
    """The champion of ``run_dir`` after each budget (generations), evaluated again from its
    genes in one batch: F, trials held and grasped, wall time, first generation with a hold."""
    run = open_run(run_dir)
    rows = read_history(run.rep_dir(0) / "history.csv")
    best = np.load(run.rep_dir(0) / "best_genomes.npy")
    if best.shape[0] < max(budgets) or len(rows) < max(budgets):
        raise PrehensionError(
            f"{os.fspath(run_dir)!r} has {len(rows)} generations, fewer than --at asks "
            f"({max(budgets)})"
        )
    genes = np.ascontiguousarray(best[[g - 1 for g in budgets]], dtype=np.uint16)
    outcome = Evaluator(run.config, threads).evaluate_trials(genes)
    out = []
    for i, g in enumerate(budgets):
        first = next((int(r["generation"]) for r in rows[:g] if r["best_held_trials"] >= 1), None)
        out.append(
            {
                "generations": g,
                "fitness": float(outcome["total"][i]),
                "held": int(outcome["held"][i].sum()),
                "grasped": int((outcome["grasp_steps"][i] > 0).sum()),
                "trials": run.n_trials,
                "wall_s": float(rows[g - 1]["wall_s"]),
                "first_hold": first,
            }
        )
    return out


def _seed(args: argparse.Namespace, config: str, budgets: list[int], seed: int) -> dict[str, Any]:
    """Run (or reuse) one seed and measure it; the record also saved as ``seed_XX.json``
    (a reused run keeps the CPU share and load of the record saved when it ran)."""
    run_dir = args.out / f"seed_{seed:02d}"
    saved = args.out / f"seed_{seed:02d}.json"
    load_before = _load()
    share = _run_seed(config, run_dir, seed, args.threads)
    record = {"seed": seed, "cpu_share": share, "load_before": load_before, "load_after": _load()}
    if share is None:  # reused: the load now says nothing about the run
        record.update(load_before="?", load_after="?")
        try:
            old = json.loads(saved.read_text(encoding="utf-8")) if saved.is_file() else {}
            kept = ("cpu_share", "load_before", "load_after")
            record.update({k: old[k] for k in kept if k in old})
        except (OSError, ValueError, TypeError):
            pass  # an unreadable record: the share and the load are unknown
    record["rows"] = _measure(run_dir, budgets, args.threads)
    atomic_write_text(saved, json.dumps(record) + "\n")
    final = record["rows"][-1]
    print(f"seed {seed} done: {final['held']}/{final['trials']} held", flush=True)
    return record


def _wall(seconds: float) -> str:
    minutes, secs = divmod(round(seconds), 60)
    return f"{minutes} min {secs:02d} s"


def _summary(label: str, rows: list[dict[str, Any]]) -> str:
    hits = sum(r["held"] >= 1 for r in rows)
    walls = [r["wall_s"] for r in rows]
    return (
        f"{label}hit rate: {hits}/{len(rows)} held >= 1 trial; median wall time "
        f"{_wall(statistics.median(walls))} (range {_wall(min(walls))} - {_wall(max(walls))})"
    )


def _table(per_seed: list[tuple[int, dict[str, Any], Optional[float]]]) -> list[str]:
    lines = [
        "| seed | best F (re-evaluated) | trials held | trials grasped | wall time | "
        "first gen. held | CPU share |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for seed, row, share in per_seed:
        first = "-" if row["first_hold"] is None else str(row["first_hold"])
        cpu = "?" if share is None else f"{share:.0%}"
        lines.append(
            f"| {seed} | {row['fitness']:.5f} | {row['held']}/{row['trials']} | "
            f"{row['grasped']}/{row['trials']} | {_wall(row['wall_s'])} | {first} | {cpu} |"
        )
    return lines


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description="Evolve a preset once per seed 0..N-1 and print how many final champions, "
        "re-evaluated from their genes, hold the object in at least one trial.",
    )
    parser.add_argument("--preset", default="quick", help="the preset to measure (default: quick)")
    parser.add_argument(
        "--seeds", type=int, default=10, help="how many seeds, 0..N-1 (default: 10)"
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a config override over the preset, e.g. trials.count=2 (repeatable)",
    )
    parser.add_argument(
        "--out", required=True, type=Path, help="directory for the run directories (seed_XX)"
    )
    parser.add_argument(
        "--threads", type=int, default=None, help="evaluator threads (default: all cores)"
    )
    parser.add_argument(
        "--at",
        default="",
        metavar="G,...",
        help="also score each run as stopped after these generation counts (comma-separated)",
    )
    return parser


def _budgets(text: str, generations: int) -> list[int]:
    try:
        extra = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise PrehensionError(f"--at must be comma-separated integers, got {text!r}") from None
    if any(not 1 <= g <= generations for g in extra):
        raise PrehensionError(f"--at values must be in 1..{generations}, got {text!r}")
    return [*sorted(set(extra) - {generations}), generations]


def main(argv: Optional[list[str]] = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.seeds < 1:
            raise PrehensionError(f"--seeds must be an integer >= 1, got {args.seeds}")
        config = load_config(args.preset, None, args.overrides)
        generations = EvolutionSettings.from_config(config).generations
        budgets = _budgets(args.at, generations)
        measured: list[tuple[int, list[dict[str, Any]], Optional[float]]] = []
        loads: list[str] = []
        for seed in range(args.seeds):
            record = _seed(args, config, budgets, seed)
            measured.append((seed, record["rows"], record["cpu_share"]))
            loads += [record["load_before"], record["load_after"]]
    except PrehensionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    overrides = " ".join(f"--set {o}" for o in args.overrides)
    title = f"preset {args.preset} {overrides}".rstrip() + f", seeds 0-{args.seeds - 1}"
    for i, g in enumerate(budgets[:-1]):
        print(f"\n{title}, stopped after {g} generations (the first {g} of each run):\n")
        print("\n".join(_table([(s, rows[i], share) for s, rows, share in measured])))
        print(_summary(f"\nafter {g} generations: ", [rows[i] for _, rows, _ in measured]))
    print(f"\n{title}, {generations} generations:\n")
    print("\n".join(_table([(s, rows[-1], share) for s, rows, share in measured])))
    print(_summary("\n", [rows[-1] for _, rows, _ in measured]))
    shares = [share for _, _, share in measured if share is not None]
    share_text = f"; the runs got {min(shares):.0%}-{max(shares):.0%} of them" if shares else ""
    print(
        f"load: 1-min load average {loads[0]} before the first run, {loads[-1]} after the last, "
        f"on {os.cpu_count()} cores{share_text} (below 100%: other processes ran beside them)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
