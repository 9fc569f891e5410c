"""Every benchmark, one after the other, each printing its own table (medians, p99, ratio to its baseline).

    python -m tests.benchmarks            # all of them (bench_load last: it starts servers, ~1 min)
    python -m tests.benchmarks gfo update # only these

Each benchmark is also a module of its own (`python -m tests.benchmarks.bench_gfo`). Run them on a quiet
machine: they measure wall time; on a shared 2-core box quote medians and ratios, not single runs.
"""

from __future__ import annotations

import importlib
import sys
import time

ORDER = (
    "core",
    "contact",
    "gfo",
    "quality",
    "update",
    "pins",
    "pick",
    "sim",
    "playback",
    "design",
    "synthesis",
    "batch",
    "request_cpu",
    "load",
)


def main(argv: list[str]) -> int:
    names = argv or list(ORDER)
    unknown = [n for n in names if n not in ORDER]
    if unknown:
        print(f"unknown benchmark(s) {', '.join(unknown)}; valid: {', '.join(ORDER)}", file=sys.stderr)
        return 2
    for name in names:
        module = importlib.import_module(f"tests.benchmarks.bench_{name}")
        print(f"\n=== bench_{name} ===", flush=True)
        t0 = time.perf_counter()
        result = module.main([]) if name == "load" else module.main()
        print(f"(bench_{name}: {time.perf_counter() - t0:.0f} s)", flush=True)
        if isinstance(result, int) and result != 0:
            return result
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
