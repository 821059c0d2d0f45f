"""Where a solver's compiled time goes, function by function: ``perf`` samples attributed to
the numba-compiled kernels.

``perf`` cannot name numba's functions: their code is generated in memory, with no symbol
table, and when it comes from numba's on-disk cache not even numba keeps their names. This
script therefore runs the solver in a child process with an empty, temporary
``NUMBA_CACHE_DIR`` (so every kernel is compiled there, from its LLVM module, a few minutes
on a cold machine), writes the address of every function of every compiled library it
finds in the ``uavplan`` modules, then solves the chosen instances in a loop while ``perf
record`` samples that process alone (``-p``, ``--seconds`` s at ``--frequency`` Hz). Each
sample is attributed to the compiled function whose code holds it (functions that numba
inlined count as their caller), or else to the symbol ``perf`` names (numba's reference
counting ``NRT_incref`` / ``NRT_decref``, libm, the interpreter), and the script prints
the share of the samples per function.

Run: ``python3 benchmarks/kernel_profile.py`` (``exact`` on the paper suite at n = 10;
``--method ils``, ``--suite scaling --sizes 30 --only pickup_M_A1``, ``--seconds 30``,
``--top 40``). Each solve gets ``--time-limit`` s (60 by default; the first, which
compiles, is not sampled), and the statuses of the solves run while sampling are printed,
so a profile of solves the limit cut short shows as one. Needs Linux ``perf``, allowed to
sample a process of the same user (``perf_event_paranoid`` 2 or lower). Figures in
docs/performance.md.
"""

from __future__ import annotations

import argparse
import bisect
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent
READY = "profile: ready"

sys.path.insert(0, str(ROOT))  # the instances of a suite, chosen as exact_labels.py does
from exact_labels import instances, size_list  # noqa: E402


def demangle(name: str) -> str:
    """A numba function's dotted name from its mangled symbol (``_ZN7uavplan5power...``:
    length-prefixed parts up to numba's ``B`` suffix); other names unchanged."""
    if not name.startswith("_ZN"):
        return name
    parts: list[str] = []
    i = 3
    while i < len(name) and name[i].isdigit():
        j = i
        while j < len(name) and name[j].isdigit():
            j += 1
        size = int(name[i:j])
        parts.append(name[j : j + size])
        i = j + size
    return ".".join(parts) if parts else name


def compiled_functions() -> list[tuple[int, str]]:
    """(address, dotted name) of every function of every library compiled so far by the
    numba dispatchers of the imported ``uavplan`` modules, sorted by address."""
    from numba.core.registry import CPUDispatcher

    out: dict[int, str] = {}
    for mod_name, mod in list(sys.modules.items()):
        if not mod_name.startswith("uavplan") or mod is None:
            continue
        for obj in vars(mod).values():
            if not isinstance(obj, CPUDispatcher):
                continue
            for cres in obj.overloads.values():
                library: Any = getattr(cres, "library")  # noqa: B009 (untyped in numba)
                for fn in library._final_module.functions:
                    if fn.is_declaration:
                        continue
                    address = library.get_pointer_to_function(fn.name)
                    if address:
                        out[int(address)] = demangle(fn.name)
    return sorted(out.items())


def attribute(
    ips: list[tuple[int, str]], functions: list[tuple[int, str]], span: int = 1 << 20
) -> Counter[str]:
    """Samples per function: a sampled address with a symbol (``perf`` names the code of
    shared libraries and of the interpreter) goes to that symbol; one without (generated
    code) to the compiled function starting at or before it, at most ``span`` bytes before,
    else to ``[unknown]``."""
    starts = [a for a, _ in functions]
    counts: Counter[str] = Counter()
    for ip, symbol in ips:
        if symbol:
            counts[symbol] += 1
            continue
        k = bisect.bisect_right(starts, ip) - 1
        counts[functions[k][1] if k >= 0 and ip - starts[k] < span else "[unknown]"] += 1
    return counts


def read_map(path: Path) -> list[tuple[int, str]]:
    """The function map the worker wrote: (address, dotted name) per line, by address."""
    rows = [line.split(" ", 1) for line in path.read_text().splitlines() if line]
    return sorted((int(a, 16), name) for a, name in rows)


def parse_script(text: str) -> list[tuple[int, str]]:
    """(address, symbol) per sample of ``perf script -F ip,sym`` output."""
    out: list[tuple[int, str]] = []
    for line in text.splitlines():
        fields = line.split(maxsplit=1)
        if not fields:
            continue
        try:
            ip = int(fields[0], 16)
        except ValueError:
            continue
        symbol = fields[1].strip() if len(fields) > 1 else ""
        out.append((ip, "" if symbol.startswith("[unknown]") else symbol))
    return out


def worker(files: list[Path], method: str, limit: float, map_path: Path) -> None:
    """The child: solve each instance once (compiling), write the function map, say ready,
    solve them in a loop until stdin closes, then print the statuses of those solves."""
    import threading

    import uavplan
    from uavplan.problem import problem_from_dict

    problems = [problem_from_dict(json.loads(f.read_text())) for f in files]
    for p in problems:
        uavplan.solve(p, method, time_limit_s=limit)
    map_path.write_text("".join(f"{a:x} {name}\n" for a, name in compiled_functions()))
    stop = threading.Event()

    def wait_for_eof() -> None:
        sys.stdin.read()
        stop.set()

    threading.Thread(target=wait_for_eof, daemon=True).start()
    print(READY, flush=True)
    statuses: Counter[str] = Counter()
    while not stop.is_set():
        for p in problems:
            plan = uavplan.solve(p, method, time_limit_s=limit)
            statuses[str(plan.stats.get("status", "?"))] += 1
    print(", ".join(f"{k} {v}" for k, v in sorted(statuses.items())) or "none", flush=True)


def profile(args: argparse.Namespace, files: list[Path]) -> Counter[str]:
    """Run the worker, sample it with ``perf``, and return the samples per function."""
    with tempfile.TemporaryDirectory(prefix="uavplan-profile-") as tmp:
        work = Path(tmp)
        env = {**os.environ, "NUMBA_CACHE_DIR": str(work / "numba")}
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(work / "map.txt"),
               "--method", args.method, "--time-limit", str(args.time_limit),
               *[str(f) for f in files]]  # fmt: skip
        child = subprocess.Popen(
            cmd, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        assert child.stdin is not None and child.stdout is not None
        try:
            t0 = time.perf_counter()
            line = child.stdout.readline()
            if line.strip() != READY:
                raise SystemExit(f"the solver process stopped before it was ready: {line!r}")
            print(f"compiled in {time.perf_counter() - t0:.0f} s; sampling {args.seconds:g} s")
            data = work / "perf.data"
            rec = subprocess.run(
                ["perf", "record", "-q", "-F", str(args.frequency), "-p", str(child.pid),
                 "-o", str(data), "--", "sleep", str(args.seconds)],
                check=False, capture_output=True, text=True,
            )  # fmt: skip
            if rec.returncode != 0 or not data.exists():
                last = (rec.stderr.strip().splitlines() or ["no message"])[-1]
                raise SystemExit(f"perf record failed: {last}")
        finally:
            child.stdin.close()
            solved = child.stdout.read().strip()
            child.wait(timeout=600)
        print(f"statuses of the solves begun while sampling: {solved}")
        script = subprocess.run(
            ["perf", "script", "--no-inline", "-i", str(data), "-F", "ip,sym"],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        return attribute(parse_script(script.stdout), read_map(work / "map.txt"))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--method", default="exact", help="Solver (uavplan.solve's method).")
    ap.add_argument(
        "--time-limit", type=float, default=60.0, help="Seconds per solve (time_limit_s)."
    )
    ap.add_argument("--suite", choices=("paper", "scaling"), default="paper")
    ap.add_argument("--sizes", default="10", help="Comma-separated sizes n.")
    ap.add_argument("--only", default="", help="Comma-separated instance names.")
    ap.add_argument("--seconds", type=float, default=10.0, help="Seconds sampled.")
    ap.add_argument("--frequency", type=int, default=1000, help="Samples per second.")
    ap.add_argument("--top", type=int, default=25, help="Functions printed.")
    ap.add_argument("--worker", metavar="MAP", help=argparse.SUPPRESS)
    ap.add_argument("files", nargs="*", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker([Path(f) for f in args.files], args.method, args.time_limit, Path(args.worker))
        return
    if min(args.seconds, args.frequency, args.top, args.time_limit) <= 0:
        raise SystemExit("--seconds, --frequency, --top and --time-limit: must be positive")
    from uavplan.solvers import METHODS

    if args.method not in METHODS:
        raise SystemExit(f"--method: unknown {args.method!r} (known: {', '.join(METHODS)})")
    sizes = size_list(args.sizes)
    if shutil.which("perf") is None:
        raise SystemExit("perf: not found (Linux perf, e.g. Debian's linux-perf)")
    files = instances(args.suite, sizes, {x for x in args.only.split(",") if x})
    counts = profile(args, files)
    total = sum(counts.values())
    if total == 0:
        raise SystemExit("perf recorded no samples")
    print(f"{args.method}, {len(files)} instances: {total} samples")
    for name, k in counts.most_common(args.top):
        print(f"  {100 * k / total:5.1f} %  {name}")


if __name__ == "__main__":
    main()
