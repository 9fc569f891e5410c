"""Generate the handbench hand library: hands/<id>/{<id>.urdf, hand.toml, README.md}.

Run from the repository root:  python hands/generate.py [OUT_DIR]   (default: the folder of this file)
(`python -m hands.generate [OUT_DIR]` works too.)

Each hand is the `build()` function of its `hands/<id>/build.py`, found by folder; the shared builder
is `hands/_build/`. The output is deterministic (no clocks, no randomness, fixed float formatting), so
tests/core/test_hand_files.py can regenerate it and compare byte for byte. Plain Python + numpy only.
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path

HANDS = Path(__file__).resolve().parent
if str(HANDS.parent) not in sys.path:  # run as a script: make `hands._build` importable
    sys.path.insert(0, str(HANDS.parent))

from hands._build import Hand  # noqa: E402


def builders(hands_dir: Path = HANDS) -> dict[str, Callable[[], Hand]]:
    """The `build` function of every `<hands_dir>/<id>/build.py`, by folder name, sorted."""
    found = {}
    for path in sorted(hands_dir.glob("*/build.py")):
        spec = importlib.util.spec_from_file_location(f"hands.{path.parent.name}.build", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        found[path.parent.name] = module.build
    return found


def generate(out: Path, hands_dir: Path = HANDS) -> list[Hand]:
    """Build every hand found in `hands_dir` and write its files under `out`; returns the hands."""
    hands = []
    for folder, build in builders(hands_dir).items():
        h = build()
        if h.id != folder:
            raise ValueError(f"{hands_dir.name}/{folder}/build.py builds hand {h.id!r}; the id must be the folder name")
        h.write(out)
        hands.append(h)
    return hands


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else HANDS
    for h in generate(out):
        print(f"wrote {out / h.id}/ ({len(h.movable())} joints)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
