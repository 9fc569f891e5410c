"""A batch spec: hands × objects × seeds under one set of search settings, read from TOML and checked up front.

    output = "grasps.parquet"        # relative to the spec file; .parquet (a folder of part files) or .jsonl
    hands = ["tri8", "dhmn5", "../hands/my_hand.urdf", "my_hand.zip"]   # library ids, URDF or zip paths
    seeds = [0, 1, 2]

    [[objects]]                      # one table per object, or a bare string: a preset name
    preset = "sphere60"              # app.core.objects.presets()
    [[objects]]
    primitive = "box"                # sphere | cylinder | box | capsule
    size = [0.06, 0.06, 0.12]        # m, as app.core.objects.primitive takes it
    mass = 0.2                       # kg (or density, kg/m^3)
    name = "box60"                   # optional, default the kind
    [[objects]]
    meshes = "meshes/"               # every STL / OBJ / PLY / GLB file of the folder, one object each (its stem)
    scale = 0.001                    # to m
    density = 1000.0                 # kg/m^3 (watertight meshes) or mass = ... kg

    [search]                         # app.synthesis.SearchSettings; every key optional
    metric = "epsilon"               # epsilon | payload | min_normal | torque_margin
    max_grasps = 10
    max_candidates = 200
    time_limit = 60.0                # s per job; the candidate budget should end a job, so that seeds reproduce
    fingers = ["thumb", "index"]     # close only these (every hand must have them)
    mu = 0.5                         # default: each object's
    gravity = [0.0, 0.0, -9.81]      # m/s^2, world (objects sit at the world origin)
    physics_check = 3                # hold each job's best N grasps in MuJoCo (app.sim.hold_test); default 0

`parse_spec` checks everything that can be checked without loading a file: unknown keys, types, ranges, the
job cap; an `InvalidInputError` names the field (`hands[2]`, `search.max_candidates`). Loading each hand and
object once, which finds bad files and missing fingers, is `app.batch.sources.check_sources`.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, cast

from app.core import defaults
from app.core.errors import InvalidInputError
from app.core.grasp import check_margin
from app.core.objects import KINDS, MESH_FORMATS, presets
from app.synthesis import METRICS, Conditions, SearchSettings

MAX_JOBS = 100_000  # hands × objects × seeds of one batch
MAX_HANDS = 200
MAX_OBJECTS = 10_000
MAX_SEEDS = 10_000
FORMATS = ("parquet", "jsonl")
HAND_FILES = (".urdf", ".zip")
TOP_KEYS = ("output", "format", "hands", "objects", "seeds", "search")
SEARCH_KEYS: tuple[str, ...] = ("metric", "max_grasps", "max_candidates", "time_limit", "fingers", "mu", "gravity")
SEARCH_KEYS += ("margin", "refine_top", "refine_steps", "physics_check")
MAX_PHYSICS_CHECKS = 10  # grasps per job held in simulation (as POST /grasp-searches caps it)
OBJECT_KEYS = {
    "preset": ("preset", "name"),
    "primitive": ("primitive", "size", "mass", "density", "mu", "name"),
    "mesh": ("mesh", "scale", "mass", "density", "mu", "name"),
    "meshes": ("meshes", "scale", "mass", "density", "mu"),
}


@dataclass(frozen=True)
class HandSource:
    """Where a hand comes from."""

    name: str  # unique in the batch: the library id, or the file's stem
    kind: str  # library | urdf | zip
    source: str  # the library id, or the absolute path of the file


@dataclass(frozen=True)
class ObjectSource:
    """How to build an object (at the world origin)."""

    name: str  # unique in the batch
    kind: str  # preset | primitive | mesh
    shape: str = ""  # primitive kind, or the absolute mesh path
    size: tuple[float, ...] = ()  # m, primitives
    mass: float | None = None  # kg
    density: float | None = None  # kg/m^3
    mu: float = defaults.MU
    scale: float = 1.0  # mesh units to m


@dataclass(frozen=True, order=True)
class Job:
    """One search: a hand, an object and a seed."""

    hand: str
    object: str
    seed: int

    @property
    def key(self) -> str:
        """`hand/object/seed`: the job's id in the result file and the done-log."""
        return f"{self.hand}/{self.object}/{self.seed}"


@dataclass(frozen=True)
class BatchSpec:
    """A checked spec: every path absolute."""

    output: Path  # the result file (jsonl) or folder (parquet)
    format: str  # FORMATS
    hands: tuple[HandSource, ...]
    objects: tuple[ObjectSource, ...]
    seeds: tuple[int, ...]
    search: SearchSettings  # its seed is replaced by each job's
    physics_check: int = 0  # each job's best N grasps held in MuJoCo (rows' `physics`, `physics_slip`)

    def jobs(self) -> list[Job]:
        """hands × objects × seeds, hand-major (a worker mostly meets the hands it has loaded)."""
        return [Job(h.name, o.name, s) for h in self.hands for o in self.objects for s in self.seeds]

    def settings(self) -> dict[str, Any]:
        """The run's settings as plain JSON data (recorded with the results; resuming requires the same)."""
        search = asdict(self.search)
        search.pop("seed")
        settings = {
            "format": self.format,
            "hands": [asdict(h) for h in self.hands],
            "objects": [asdict(o) for o in self.objects],
            "seeds": list(self.seeds),
            "search": search,
            "physics_check": self.physics_check,
        }
        return cast(dict[str, Any], json.loads(json.dumps(settings)))


def load_spec(path: str | Path) -> BatchSpec:
    """Read and check a TOML spec file (relative paths from its folder)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InvalidInputError(f"cannot read the spec file {str(path)!r}: {exc.strerror}", field="spec") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InvalidInputError(f"the spec file {str(path)!r} is not valid TOML: {exc}", field="spec") from None
    return parse_spec(data, path.resolve().parent)


def parse_spec(data: dict[str, Any], base: Path) -> BatchSpec:
    """Check a spec's data (`load_spec`'s TOML as a dict; relative paths from `base`)."""
    if not isinstance(data, dict):
        raise InvalidInputError("a spec is a table of output, hands, objects, seeds and [search]", field="spec")
    _known(data, TOP_KEYS, "")
    for key in ("output", "hands", "objects", "seeds"):
        if key not in data:
            raise InvalidInputError(f"the spec lacks '{key}'", field=key)
    output = _path(data["output"], base, "output")
    fmt = data.get("format", output.suffix.lstrip(".").lower())
    if fmt not in FORMATS:
        raise InvalidInputError(
            f"output format {fmt!r} unknown (from 'format' or the output's extension); valid: {', '.join(FORMATS)}",
            field="format",
        )
    hands = tuple(_hand(item, base, f"hands[{i}]") for i, item in enumerate(_list(data["hands"], "hands", MAX_HANDS)))
    objects = tuple(
        o for i, item in enumerate(_list(data["objects"], "objects", MAX_OBJECTS)) for o in _objects(item, base, i)
    )
    _unique([h.name for h in hands], "hands")
    _unique([o.name for o in objects], "objects")
    seeds = tuple(_int(s, f"seeds[{i}]", 0, 2**63 - 1) for i, s in enumerate(_list(data["seeds"], "seeds", MAX_SEEDS)))
    _unique([str(s) for s in seeds], "seeds")
    if len(objects) > MAX_OBJECTS:
        raise InvalidInputError(f"{len(objects)} objects, more than the cap of {MAX_OBJECTS}", field="objects")
    n = len(hands) * len(objects) * len(seeds)
    if n > MAX_JOBS:
        raise InvalidInputError(
            f"{len(hands)} hands × {len(objects)} objects × {len(seeds)} seeds = {n} jobs, more than the cap of "
            f"{MAX_JOBS}; split the batch",
            field="seeds",
        )
    table = data.get("search", {})
    physics = (
        _int(table.get("physics_check", 0), "search.physics_check", 0, MAX_PHYSICS_CHECKS)
        if isinstance(table, dict)
        else 0
    )
    return BatchSpec(output, fmt, hands, objects, seeds, _search(table), physics)


def _known(table: dict[str, Any], keys: tuple[str, ...], where: str) -> None:
    for key in table:
        if key not in keys:
            raise InvalidInputError(
                f"unknown key {key!r} in {where or 'the spec'}; valid: {', '.join(keys)}",
                field=f"{where}.{key}" if where else key,
            )


def _list(value: Any, field: str, cap: int) -> list[Any]:
    if not isinstance(value, list) or not value:
        raise InvalidInputError(f"{field} must be a non-empty list, got {value!r}", field=field)
    if len(value) > cap:
        raise InvalidInputError(f"{field} lists {len(value)} entries, more than the cap of {cap}", field=field)
    return value


def _unique(names: list[str], field: str) -> None:
    seen = set()
    for i, name in enumerate(names):
        if name in seen:
            raise InvalidInputError(f"{field}[{i}]: {name!r} appears twice (names must be unique)", field=field)
        seen.add(name)


def _path(value: Any, base: Path, field: str) -> Path:
    if not isinstance(value, str) or not value:
        raise InvalidInputError(f"{field} must be a path, got {value!r}", field=field)
    return (base / Path(value).expanduser()).resolve()


def _int(value: Any, field: str, lo: int, hi: int) -> int:
    if not (isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi):
        raise InvalidInputError(f"{field} must be an integer from {lo} to {hi}, got {value!r}", field=field)
    return value


def _number(value: Any, field: str, *, positive: bool = False) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (positive and value <= 0) or value < 0:
        raise InvalidInputError(
            f"{field} must be a finite number {'> 0' if positive else '>= 0'}, got {value!r}", field=field
        )
    return float(value)


def _hand(item: Any, base: Path, field: str) -> HandSource:
    if not isinstance(item, str) or not item:
        raise InvalidInputError(f"{field} must be a library hand id or a .urdf / .zip path, got {item!r}", field=field)
    suffix = Path(item).suffix.lower()
    if suffix not in HAND_FILES:
        return HandSource(item, "library", item)
    path = _path(item, base, field)
    if not path.is_file():
        raise InvalidInputError(f"{field}: no file {str(path)!r}", field=field)
    return HandSource(path.stem, suffix.lstrip("."), str(path))


def _objects(item: Any, base: Path, i: int) -> list[ObjectSource]:
    field = f"objects[{i}]"
    if isinstance(item, str):
        item = {"preset": item}
    if not isinstance(item, dict):
        raise InvalidInputError(f"{field} must be a preset name or a table, got {item!r}", field=field)
    kinds = [k for k in OBJECT_KEYS if k in item]
    if len(kinds) != 1:
        raise InvalidInputError(f"{field} must set exactly one of: {', '.join(OBJECT_KEYS)}", field=field)
    kind = kinds[0]
    _known(item, OBJECT_KEYS[kind], field)
    if kind == "preset":
        name = item["preset"]
        if name not in presets():
            raise InvalidInputError(f"{field}: unknown preset {name!r}; valid: {', '.join(presets())}", field=field)
        return [ObjectSource(str(item.get("name", name)), "preset", name)]
    mass, density = item.get("mass"), item.get("density")
    if (mass is None) == (density is None):
        raise InvalidInputError(f"{field}: give exactly one of mass (kg) or density (kg/m^3)", field=f"{field}.mass")
    mass = None if mass is None else _number(mass, f"{field}.mass", positive=True)
    density = None if density is None else _number(density, f"{field}.density", positive=True)
    mu = _number(item.get("mu", defaults.MU), f"{field}.mu")
    if kind == "primitive":
        shape = item["primitive"]
        if shape not in KINDS[:-1]:
            raise InvalidInputError(
                f"{field}: unknown primitive {shape!r}; valid: {', '.join(KINDS[:-1])}", field=field
            )
        size = item.get("size")
        if not isinstance(size, list) or not size:
            raise InvalidInputError(f"{field}.size must be a list of lengths in m", field=f"{field}.size")
        dims = tuple(_number(s, f"{field}.size", positive=True) for s in size)
        return [ObjectSource(str(item.get("name", shape)), "primitive", shape, dims, mass, density, mu)]
    scale = _number(item.get("scale", 1.0), f"{field}.scale", positive=True)
    if kind == "mesh":
        path = _path(item["mesh"], base, f"{field}.mesh")
        if not path.is_file():
            raise InvalidInputError(f"{field}.mesh: no file {str(path)!r}", field=f"{field}.mesh")
        name = str(item.get("name", path.stem))
        return [ObjectSource(name, "mesh", str(path), (), mass, density, mu, scale)]
    folder = _path(item["meshes"], base, f"{field}.meshes")
    files = (
        sorted(p for p in folder.iterdir() if p.suffix.lower().lstrip(".") in MESH_FORMATS) if folder.is_dir() else []
    )
    if not files:
        raise InvalidInputError(
            f"{field}.meshes: no {' / '.join(MESH_FORMATS)} file in {str(folder)!r}", field=f"{field}.meshes"
        )
    return [ObjectSource(p.stem, "mesh", str(p), (), mass, density, mu, scale) for p in files]


def _margin(value: Any) -> float:
    try:
        return check_margin(_number(value, "search.margin"), "search.")
    except InvalidInputError as exc:
        raise InvalidInputError(exc.message, field="search.margin") from None


def sources(settings: dict[str, Any]) -> tuple[tuple[HandSource, ...], tuple[ObjectSource, ...]]:
    """The hand and object sources a result file's recorded settings name (`read_results`' header["settings"]):
    `Loader(*sources(settings))` rebuilds the hands and objects of its rows."""
    hands = tuple(HandSource(**h) for h in settings["hands"])
    objects = tuple(ObjectSource(**{**o, "size": tuple(o["size"])}) for o in settings["objects"])
    return hands, objects


def _search(table: Any) -> SearchSettings:
    if not isinstance(table, dict):
        raise InvalidInputError("[search] must be a table", field="search")
    _known(table, SEARCH_KEYS, "search")
    metric = table.get("metric", "epsilon")
    if metric not in METRICS:
        raise InvalidInputError(f"unknown metric {metric!r}; valid: {', '.join(METRICS)}", field="search.metric")
    fingers = table.get("fingers")
    if fingers is not None and not (isinstance(fingers, list) and fingers and all(isinstance(f, str) for f in fingers)):
        raise InvalidInputError("search.fingers must be a non-empty list of finger names", field="search.fingers")
    gravity = table.get("gravity", list(defaults.GRAVITY))
    if not (isinstance(gravity, list) and len(gravity) == 3):
        raise InvalidInputError("search.gravity must be 3 numbers (m/s^2)", field="search.gravity")
    g = tuple(float(v) if isinstance(v, int | float) and math.isfinite(v) else math.nan for v in gravity)
    if any(math.isnan(v) for v in g):
        raise InvalidInputError("search.gravity must be 3 finite numbers (m/s^2)", field="search.gravity")
    mu = table.get("mu")
    conditions = Conditions(
        mu=None if mu is None else _number(mu, "search.mu"),
        gravity=(g[0], g[1], g[2]),
        margin=_margin(table.get("margin", defaults.MARGIN)),
    )
    base = SearchSettings()
    ints = {k: _int(table.get(k, getattr(base, k)), f"search.{k}", 0, 10**9) for k in ("refine_top", "refine_steps")}
    for k in ("max_grasps", "max_candidates"):
        ints[k] = _int(table.get(k, getattr(base, k)), f"search.{k}", 1, 10**9)
    time_limit = _number(table.get("time_limit", 60.0), "search.time_limit", positive=True)
    return SearchSettings(
        metric=metric,
        time_limit=time_limit,
        fingers=None if fingers is None else tuple(fingers),
        conditions=conditions,
        max_grasps=ints["max_grasps"],
        max_candidates=ints["max_candidates"],
        refine_top=ints["refine_top"],
        refine_steps=ints["refine_steps"],
    )
