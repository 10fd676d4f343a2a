"""Fuzz campaign (issue 11, item 8): seeded random mutants of the shipped designs through the command line.

    python benchmarks/fuzz_campaign.py [-n 1000] [--seed 0] [--workers 2] [--timeout 60] [--keep DIR]

Mutant ``k`` is :func:`fuzzing.random_mutant(seed, k) <fuzzing.random_mutant>` (``tests/fuzzing.py``); it runs
as ``workbench analyse|tune MUTANT -o OUT --quiet`` (``workbench.cli.main``) in a process of its own, forked
from a multiprocessing fork server that has imported workbench once, and is killed after ``--timeout``
seconds. Each run is judged by :func:`fuzzing.problems` (exit 3, tracebacks, exit-2 messages that are not one
line naming the file and a key, non-finite claimed numbers, leftover temporary files) plus timeouts. Prints
the tallies, the slowest cases and every case that broke an invariant; ``--keep`` saves those designs.
"""

from __future__ import annotations

import argparse
import collections
import multiprocessing
import os
import resource
import shutil
import sys
import tempfile
import time
import traceback
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

import fuzzing  # noqa: E402  (tests/fuzzing.py, the mutator shared with tests/test_fuzz_cli.py)

#: a run's address space limit: a mutant that asks for more fails with MemoryError (exit 3) instead of the machine
MEMORY_LIMIT = 6 * 2**30
#: modules the fork server imports once, so a mutant's process starts warm
PRELOAD = ["__main__", "workbench.cli", "workbench.design", "workbench.run", "workbench.report",
           "workbench.comparison_run"]


def _child(argv: list[str], out: str, err: str) -> None:
    """Run the CLI with file descriptors 1 and 2 sent to the files ``out`` and ``err``; exit with its code."""
    for descriptor, path in ((1, out), (2, err)):
        os.dup2(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644), descriptor)
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    try:
        from workbench.cli import main
        code = main(argv)
    except BaseException:  # noqa: BLE001 -- anything escaping main() is a finding: print it, exit 99
        traceback.print_exc()
        code = 99
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def run_one(context, seed: int, index: int, timeout: float, keep: Path | None) -> dict:
    """Build mutant ``index``, run it, judge it; returns its record."""
    mutant = fuzzing.random_mutant(seed, index)
    folder = Path(tempfile.mkdtemp(prefix=f"fuzz-{index:05d}-"))
    design, output, log = folder / "design.toml", folder / "out", folder / "stderr.txt"
    design.write_text(mutant.text, encoding="utf-8")
    argv = [mutant.command, str(design), "-o", str(output), "--quiet"]
    process = context.Process(target=_child, args=(argv, os.devnull, str(log)))
    start = time.perf_counter()
    process.start()
    process.join(timeout)
    timed_out = process.is_alive()
    if timed_out:
        process.kill()
        process.join()
    seconds = time.perf_counter() - start
    stderr = log.read_text(encoding="utf-8", errors="replace") if log.exists() else ""
    found = [("timeout", f"killed after {timeout:g} s")] if timed_out else fuzzing.problems(
        mutant, design, output, process.exitcode, stderr)
    message = next((line for line in stderr.splitlines() if line.startswith("workbench: error:")), "")
    record = {"index": index, "base": mutant.base, "command": mutant.command, "label": mutant.label,
              "code": None if timed_out else process.exitcode, "seconds": seconds, "problems": found,
              "naming": fuzzing.names_key(message, mutant.keys, design) if message else "", "message": message}
    if found and keep is not None:
        keep.mkdir(parents=True, exist_ok=True)
        shutil.copy(design, keep / f"{index:05d}-{mutant.base}-{mutant.command}.toml")
        shutil.copy(log, keep / f"{index:05d}.stderr.txt")
    shutil.rmtree(folder, ignore_errors=True)
    return record


def report(records: list[dict], wall: float, slowest: int) -> str:
    """The tallies, the slowest cases and the cases that broke an invariant, as text."""
    lines = [f"{len(records)} mutants in {wall / 60:.1f} min", "", "exit code        count"]
    codes = collections.Counter("timeout" if r["code"] is None else str(r["code"]) for r in records)
    lines += [f"  {code:14s} {count:5d}" for code, count in sorted(codes.items())]
    lines += ["", "by base / command  count  exit 0  exit 1  exit 2   mean s"]
    groups = collections.defaultdict(list)
    for r in records:
        groups[(r["base"], r["command"])].append(r)
    for (base, command), group in sorted(groups.items()):
        count = collections.Counter(r["code"] for r in group)
        lines.append(f"  {base + ' ' + command:17s}{len(group):6d}{count[0]:8d}{count[1]:8d}{count[2]:8d}"
                     f"{sum(r['seconds'] for r in group) / len(group):9.2f}")
    naming = collections.Counter(r["naming"] or "none" for r in records if r["code"] == 2)
    lines += ["", "exit-2 messages name: " + ", ".join(f"{kind} {count}" for kind, count in sorted(naming.items()))
              + "  (mutated: a touched key; other: another key path; file: a whole-file error)"]
    lines += ["", "invariant broken              cases"]
    for category in ("timeout", "exit 3", "unexpected exit code", "traceback", "message not one line",
                     "message does not name the file", "message names no key", "no results.json",
                     "non-finite claimed number", "leftover temp file"):
        lines.append(f"  {category:28s} {sum(1 for r in records if any(c == category for c, _ in r['problems'])):5d}")
    lines += ["", f"slowest {slowest}:"]
    for r in sorted(records, key=lambda r: -r["seconds"])[:slowest]:
        lines.append(f"  {r['seconds']:6.1f} s  #{r['index']:<5d} exit {r['code']}  {r['base']} {r['command']}: "
                     f"{r['label'][:110]}")
    broken = [r for r in records if r["problems"]]
    lines += ["", f"{len(broken)} case(s) broke an invariant" + (":" if broken else "")]
    for r in broken:
        lines.append(f"  #{r['index']} {r['base']} {r['command']} ({r['label'][:120]}): "
                     + "; ".join(f"{c}: {d}" for c, d in r["problems"])[:400])
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=1000, help="number of mutants (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    parser.add_argument("--start", type=int, default=0, help="index of the first mutant (default 0)")
    parser.add_argument("--workers", type=int, default=2, help="runs at a time (default 2)")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds before a run is killed (default 60)")
    parser.add_argument("--slowest", type=int, default=15, help="slowest cases listed (default 15)")
    parser.add_argument("--keep", type=Path, help="folder to save the designs and logs of the broken cases in")
    arguments = parser.parse_args(argv)
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(PRELOAD)
    start, records = time.perf_counter(), []
    with ThreadPoolExecutor(max_workers=arguments.workers) as pool:
        futures = [pool.submit(run_one, context, arguments.seed, index, arguments.timeout, arguments.keep)
                   for index in range(arguments.start, arguments.start + arguments.n)]
        for done, future in enumerate(futures, 1):
            records.append(future.result())
            if done % 50 == 0 or records[-1]["problems"]:
                broken = sum(1 for r in records if r["problems"])
                print(f"[{done}/{arguments.n}] {time.perf_counter() - start:7.0f} s, {broken} broken"
                      + (f"; #{records[-1]['index']}: {records[-1]['problems'][0]}" if records[-1]["problems"] else ""),
                      file=sys.stderr, flush=True)
    print(report(records, time.perf_counter() - start, arguments.slowest))
    return 1 if any(r["problems"] for r in records) else 0


if __name__ == "__main__":
    sys.exit(main())
