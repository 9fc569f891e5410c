"""Document 003's study from the command line: several NSGA-II runs (one per seed), JSON and CSV per run.

python -m app.design --seeds 1-10 --out design-003        # 003's ten runs, 200 x 200 each
python -m app.design --seeds 1 --mu 5 175 --out relaxed   # the same with the transmission bound relaxed
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from app.design.evaluation import DesignCase
from app.design.export import result_csv, result_json
from app.design.nsga import Settings, optimise


def seeds(text: str) -> list[int]:
    """'3' -> [3]; '1-10' -> [1, …, 10]; '1,4,7' -> [1, 4, 7]."""
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m app.design", description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=seeds, default=seeds("1-10"))
    ap.add_argument("--population", type=int, default=200)
    ap.add_argument("--generations", type=int, default=200)
    ap.add_argument(
        "--mu",
        type=float,
        nargs=2,
        default=(40.0, 130.0),
        metavar=("LO", "HI"),
        help="transmission-angle bounds, degrees (003: 40 130)",
    )
    ap.add_argument("--free-angles", action="store_true", help="optimise δ and ψ3 too (003 leaves them undefined)")
    ap.add_argument("--out", type=Path, required=True, help="folder for run-<seed>.json / .csv")
    args = ap.parse_args(argv)
    case = DesignCase(
        transmission=(float(np.radians(args.mu[0])), float(np.radians(args.mu[1]))), free_angles=args.free_angles
    )
    args.out.mkdir(parents=True, exist_ok=True)
    for seed in args.seeds:
        r = optimise(Settings(args.population, args.generations, seed=seed), case)
        (args.out / f"run-{seed}.json").write_text(json.dumps(result_json(r), indent=1))
        (args.out / f"run-{seed}.csv").write_text(result_csv(r))
        best = (r.pareto or r.nearest)[0]
        angles = f", δ, ψ3 = {np.round(np.degrees(best.variables[6:]), 1)}°" if case.free_angles else ""
        print(
            f"seed {seed}: {'front of ' + str(len(r.pareto)) if r.feasible else 'infeasible'}; best a1..c2 = "
            f"{np.round(best.variables[:6] * 1e3, 2)} mm{angles}, forces {np.round(best.forces, 2)} N, "
            f"violation {best.violation:.3f}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
