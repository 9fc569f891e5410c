"""The direction of the arrows (DESIGN.md, "The house"): core <- storage <- {api, workbench} <- main <- cli.

Every module of `app/` is parsed with `ast` and every import statement in it is read, at module level or
inside a function, relative ones resolved, so an arrow cannot be dodged by importing late. Dynamic
imports (`importlib`, `__import__`) are refused outright: they would hide an arrow from this test.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

APP = Path(__file__).resolve().parents[2] / "app"
WEB = ("fastapi", "viser", "uvicorn", "starlette", "pydantic", "pydantic_settings", "httpx", "websockets")
JOB_PARTS = ("sim", "synthesis", "design", "batch")  # job parts: they import core and storage only

# part -> the parts of `app` it may import (the package root's `__version__` is free to all)
ALLOWED = {
    "core": {"core"},
    "storage": {"core", "storage"},
    "api": {"core", "storage", "sim", "design", "synthesis", "api", "settings"},  # job parts run as REST jobs
    "workbench": {"core", "storage", "sim", "synthesis", "design", "workbench", "settings"},  # + the Design tab
    "main": {"core", "storage", "sim", "synthesis", "design", "api", "workbench", "settings", "main"},
    "cli": {"core", "storage", "sim", "synthesis", "design", "api", "workbench", "settings", "main", "batch", "cli"},
    "settings": {"settings"},
    **{part: {"core", "storage", part} for part in JOB_PARTS},
    "sim": {"core", "sim"},  # the simulation engine needs the core only
    "design": {"core", "design"},  # linkage design optimisation: pure numerics on the core, no storage
    "synthesis": {"core", "synthesis"},  # the grasp search sits on the core alone (issue 15): no storage either
    "batch": {"core", "storage", "sim", "synthesis", "batch"},  # the search on hands from files, its physics check
}
NO_WEB = {"core", "storage", *JOB_PARTS}  # parts that must not import a web package either


def module_name(path: Path) -> str:
    parts = path.relative_to(APP.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def part_of(module: str) -> str:
    """`app.core.gfo` -> core, `app.main` -> main, `app` -> app."""
    pieces = module.split(".")
    return pieces[1] if len(pieces) > 1 else "app"


def is_app_module(module: str) -> bool:
    base = APP.parent / module.replace(".", "/")
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def imports(path: Path, name: str | None = None) -> list[tuple[str, tuple[str, ...], int]]:
    """(imported module, the names taken from it, line) of every import in `path` (read as module `name`,
    default its own), at any depth, relative ones resolved; `from app.core import library` also counts as
    importing the module `app.core.library`."""
    name = name or module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found += [(alias.name, (), node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            names = tuple(alias.name for alias in node.names)
            found.append((module, names, node.lineno))
            found += [(f"{module}.{n}", (), node.lineno) for n in names if is_app_module(f"{module}.{n}")]
    return found


def violations(path: Path, name: str | None = None) -> list[str]:
    """Every import of `path` (as module `name`) that breaks an arrow, and every dynamic import."""
    name = name or module_name(path)
    me = part_of(name)
    allowed = ALLOWED.get(me, set(ALLOWED))
    bad, flagged = [], set()  # one message per import statement (its line)
    for module, names, line in imports(path, name):
        top = module.split(".")[0]
        if top == "importlib" or (module == "builtins" and "__import__" in names):
            bad.append(f"line {line}: dynamic import ({module})")
        elif top == "app":
            if module == "app":
                extra = [n for n in names if n != "__version__" and not is_app_module(f"app.{n}")]
                bad += [f"line {line}: from app import {n}" for n in extra]
            elif part_of(module) not in allowed and line not in flagged:
                flagged.add(line)
                bad.append(f"line {line}: {me} imports {module}")
        elif me in NO_WEB and top in WEB:
            bad.append(f"line {line}: {me} imports the web package {module}")
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call) and (
            (isinstance(node.func, ast.Name) and node.func.id == "__import__")
            or (isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
        ):
            bad.append(f"line {node.lineno}: dynamic import call")
    return bad


MODULES = sorted(APP.rglob("*.py"))


def test_design_imports_the_core_only(tmp_path):
    """app/design (pymoo on top of the core's linkage model) may not reach storage either."""
    assert (APP / "design" / "nsga.py").is_file()  # the part exists: the rule is also exercised on real modules
    probe = tmp_path / "probe.py"
    probe.write_text("from app.storage import store\nfrom app.core.linkage import finger\n")
    found = violations(probe, "app.design.probe")
    assert len(found) == 1 and "design imports app.storage" in found[0], found


def test_every_part_is_known():
    unknown = {part_of(module_name(p)) for p in MODULES} - set(ALLOWED) - {"app"}
    assert not unknown, f"parts without a rule in ALLOWED: {sorted(unknown)}; add their arrows to this test"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(APP.parent)))
def test_imports_follow_the_arrows(path):
    bad = violations(path)
    assert not bad, f"{path.relative_to(APP.parent)} breaks the arrows:\n" + "\n".join(bad)


def test_only_the_cli_imports_main():
    importers = sorted(
        str(p.relative_to(APP.parent))
        for p in MODULES
        if part_of(module_name(p)) not in ("cli", "main")
        and any(m == "app.main" or m.startswith("app.main.") for m, _, _ in imports(p))
    )
    assert importers == [], f"modules importing app.main: {importers}"
    assert any(m == "app.main" for m, _, _ in imports(APP / "cli.py"))  # the check reads the one allowed arrow


def test_the_app_asks_its_catalogue_not_the_seed_shortcuts():
    """`app.core.library.get_hand` / `list_hands` are for scripts and tests: in the app, one owner (the
    `HandCatalogue` the composition root builds) answers "id -> HandModel"."""
    users = []
    for path in MODULES:
        if path == APP / "core" / "library.py":
            continue
        for module, names, line in imports(path):
            if module == "app.core.library" and ({"get_hand", "list_hands"} & set(names) or not names):
                users.append(f"{path.relative_to(APP.parent)}:{line}")
    assert not users, f"modules using the seed-hand shortcuts instead of a HandCatalogue: {users}"


PROBE = """
import numpy
from app.core import geometry
def late():
    from app.api import deps
    from ..workbench import hands
    from . import library
    import fastapi
    importlib.import_module("app.main")
"""


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        (
            "app.core.probe",
            ["core imports app.api", "core imports app.workbench", "web package fastapi", "dynamic import call"],
        ),
        (
            "app.storage.probe",
            ["storage imports app.api", "storage imports app.workbench", "web package fastapi", "dynamic import call"],
        ),
        ("app.workbench.probe", ["workbench imports app.api", "dynamic import call"]),
        (
            "app.design.probe",
            ["design imports app.api", "design imports app.workbench", "web package fastapi", "dynamic import call"],
        ),
        (
            "app.synthesis.probe",
            [
                "synthesis imports app.api",
                "synthesis imports app.workbench",
                "web package fastapi",
                "dynamic import call",
            ],
        ),
        (
            "app.sim.probe",
            ["sim imports app.api", "sim imports app.workbench", "web package fastapi", "dynamic import call"],
        ),
    ],
)
def test_the_checker_finds_late_relative_and_dynamic_imports(tmp_path, name, expected):
    """The checker itself, on a module that breaks arrows inside a function and relatively: it must name
    each broken arrow once, and nothing else (numpy, a core import and `from . import` are fine)."""
    probe = tmp_path / "probe.py"
    probe.write_text(PROBE)
    bad = violations(probe, name)
    assert len(bad) == len(expected), bad
    for text in expected:
        assert any(text in b for b in bad), (text, bad)


def test_only_the_ray_engine_imports_ray():
    """Ray is an optional extra: one module of app/batch imports it (DESIGN.md's layout), late, so that the
    rest of handbench, the batch command's local engine included, runs without it."""
    importers = sorted(
        str(p.relative_to(APP.parent)) for p in MODULES if any(m.split(".")[0] == "ray" for m, _, _ in imports(p))
    )
    assert importers == ["app/batch/ray_engine.py"], importers
    body = ast.parse((APP / "batch" / "ray_engine.py").read_text()).body
    module_level = [n for n in body if isinstance(n, ast.Import)]
    assert not any(a.name.split(".")[0] == "ray" for n in module_level for a in n.names)


def test_batch_may_not_import_the_web_layers(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("from app.synthesis import search_grasps\nfrom app.api import deps\nimport fastapi\n")
    found = violations(probe, "app.batch.probe")
    assert len(found) == 2 and "batch imports app.api" in found[0] and "fastapi" in found[1], found
