"""The `handbench` command: `handbench hands`, `handbench check PATH.urdf`, `handbench serve`."""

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
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    raise SystemExit(main())
