"""The `handbench` command: `handbench hands`, `handbench check PATH.urdf`, `handbench serve`, `handbench batch
SPEC`."""

from __future__ import annotations

import argparse
import sys


def _cmd_hands(args: argparse.Namespace) -> int:
    from app.main import build_catalogue
    from app.settings import get_settings

    for entry in build_catalogue(get_settings()).list_hands():
        print(
            f"{entry.id:10s} {entry.actuated:3d} actuated / {entry.joints:3d} joints  {entry.title}  [{entry.source}]"
        )
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from pathlib import Path

    from app.core.errors import HandbenchError
    from app.core.hand import load_hand
    from app.core.report import describe, toml_line
    from app.storage.handfiles import hand_tables

    urdf = Path(args.path)
    if urdf.is_dir():  # a hand's folder (hands/<id>/): its one URDF
        found = sorted(urdf.glob("*.urdf"))
        if len(found) != 1:
            print(f"error: {urdf} holds {len(found)} .urdf files; name one", file=sys.stderr)
            return 2
        urdf = found[0]
    try:
        tables, toml_path = hand_tables(urdf, urdf.parent)  # a hand.toml beside the URDF, read as an upload's
        hand = load_hand(urdf, metadata=tables or None)
    except HandbenchError as exc:
        print(f"error: {exc.message}", file=sys.stderr)
        return 2
    print(describe(hand))
    print(f"\n{toml_line(str(toml_path) if toml_path else None)}")
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    from app.main import serve
    from app.settings import get_settings

    if args.workers < 1:
        print(f"error: --workers must be at least 1, got {args.workers}", file=sys.stderr)
        return 2
    serve(get_settings(host=args.host, port=args.port, hand=args.hand), workers=args.workers)
    return 0


def _cmd_batch(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from app.batch import BatchProgress, run_batch
    from app.core.errors import HandbenchError

    bar: tqdm | None = None

    def progress(p: BatchProgress) -> None:
        nonlocal bar
        if args.quiet:
            return
        if bar is None:
            bar = tqdm(total=p.total, initial=p.done, unit="job", desc="batch", dynamic_ncols=True)
        bar.update(p.done - bar.n)
        bar.set_postfix(grasps=p.grasps, refresh=False)

    try:
        summary = run_batch(
            args.spec, engine=args.engine, workers=args.workers, address=args.address, progress=progress
        )
    except HandbenchError as exc:
        print(f"error: {exc.message}" + (f" (field: {exc.field})" if exc.field else ""), file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # outside the jobs' loop (loading, the last write): what was written stays
        print("\nstopped: run the same command again to resume", file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
    line = (
        f"{summary.done}/{summary.total} jobs done ({summary.resumed} from an earlier run), {summary.grasps} grasps "
        f"written in {summary.elapsed:.1f} s to {summary.output}"
    )
    if summary.failed:
        line += f"; {summary.failed} jobs failed (their errors are in the done-log)"
    if summary.timed_out:
        line += f"; {summary.timed_out} jobs hit their time limit (their grasps depend on the machine's speed)"
    print(line)
    if summary.status != "done":
        print("stopped: run the same command again to resume", file=sys.stderr)
        return 130
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="handbench", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("hands", help="list the hand library").set_defaults(func=_cmd_hands)
    check = sub.add_parser("check", help="load any URDF and print what the workbench sees")
    check.add_argument(
        "path",
        help="a URDF file or a hand's folder holding one (meshes next to it, or in its ROS package: package://<name>/...)",
    )
    check.set_defaults(func=_cmd_check)
    serve = sub.add_parser("serve", help="run the web server: API, landing page and workbench on one port")
    serve.add_argument("--host", help="interface to bind (env HANDBENCH_HOST, default 127.0.0.1)")
    serve.add_argument("--port", type=int, help="port (env HANDBENCH_PORT, default 8000)")
    serve.add_argument("--hand", help="hand id new tabs start with (env HANDBENCH_HAND, default tri8)")
    serve.add_argument(
        "--workers",
        type=int,
        default=1,
        help="server processes sharing the port (default 1; each has its own workbench sessions)",
    )
    serve.set_defaults(func=_cmd_serve)
    batch = sub.add_parser("batch", help="search grasps for hands × objects × seeds of a spec file (resumable)")
    batch.add_argument("spec", help="a TOML spec (README, section Batch): output, hands, objects, seeds, [search]")
    batch.add_argument("--engine", choices=("local", "ray"), default="local", help="local processes or Ray")
    batch.add_argument("--workers", type=int, help="processes (local, default the CPU count) or Ray actors")
    batch.add_argument("--address", help='an existing Ray cluster ("auto", "ray://host:10001"); needs --engine ray')
    batch.add_argument("--quiet", action="store_true", help="no progress bar")
    batch.set_defaults(func=_cmd_batch)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    raise SystemExit(main())
