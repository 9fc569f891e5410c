"""Batch generation (issue 15, "Batch generation"): spec errors naming the field, the local engine's rows equal to
the search run directly and to the Ray engine's, every row re-checked from the result file alone
(tests/synthesis/recheck.py), resume after kill -9 and after Ctrl-C, the Parquet file's settings metadata.

Batches are small (a few candidates per job) so that the module runs in about a minute on a shared machine.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pyarrow.parquet as pq
import pytest

from app.batch import MAX_JOBS, load_spec, parse_spec, read_done, read_results, run_batch
from app.batch.sources import Loader, check_sources
from app.batch.spec import sources
from app.core import defaults
from app.core.errors import HandbenchError, HandNotFoundError, InvalidInputError
from app.synthesis import search_grasps
from tests.batch.compare import assert_same_rows
from tests.conftest import public_hand
from tests.synthesis.recheck import cone_margins, deepest_penetration, equilibrium_residual, joint_torques

ROOT = Path(__file__).resolve().parents[2]
CUBE = {"primitive": "box", "size": [0.05, 0.05, 0.05], "mass": 0.1, "name": "cube50"}
STOP_S = 30.0  # s a stopped batch may take to end (Ray: kill the actors, shut the local instance down)
SEARCH = {"max_candidates": 8, "refine_steps": 2, "time_limit": 120.0, "gravity": [0.0, 0.0, -defaults.STANDARD_G]}


def small_spec(output: Path, seeds=(0,), **search) -> dict:
    """2 hands × 2 objects × seeds: tri8 and quad4, a document preset and a primitive."""
    return {
        "output": str(output),
        "hands": ["tri8", "quad4"],
        "objects": ["sphere60", CUBE],
        "seeds": list(seeds),
        "search": SEARCH | search,
    }


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "grasps.parquet"
    summary = run_batch(small_spec(out), workers=2)
    return out, summary


# --- the spec ---------------------------------------------------------------------------------------------


def _error(data: dict, tmp_path: Path) -> HandbenchError:
    with pytest.raises(HandbenchError) as info:
        check_sources(parse_spec(data, tmp_path))
    return info.value


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        ({"outptu": "x"}, "outptu", "unknown key 'outptu' in the spec; valid: output, format"),
        ({"hands": []}, "hands", "non-empty list"),
        ({"hands": ["tri8", "tri8"]}, "hands", "appears twice"),
        ({"hands": ["nohand"]}, "hands[0]", "not in the library; available: dhmn5"),
        ({"hands": ["missing.urdf"]}, "hands[0]", "no file"),
        ({"objects": ["sphere61"]}, "objects[0]", "unknown preset 'sphere61'; valid: sphere60"),
        ({"objects": [{"primitive": "cone", "size": [0.1], "mass": 1.0}]}, "objects[0]", "valid: sphere, cylinder"),
        ({"objects": [CUBE | {"density": 1000.0}]}, "objects[0].mass", "exactly one of mass"),
        ({"objects": [{"primitive": "box", "size": [0.1, 0.1], "mass": 1.0}]}, "objects[0]", "box size must be"),
        ({"objects": [{"meshes": "nowhere"}]}, "objects[0].mass", "exactly one of mass"),
        ({"objects": [{"meshes": ".", "mass": 0.1}]}, "objects[0].meshes", "no stl / obj / ply / glb file"),
        ({"objects": [CUBE | {"colour": "red"}]}, "objects[0].colour", "unknown key 'colour'"),
        ({"seeds": [0, 1.5]}, "seeds[1]", "integer from 0"),
        ({"seeds": [3, 3]}, "seeds", "appears twice"),
        ({"output": "grasps.csv"}, "format", "valid: parquet, jsonl"),
        ({"search": SEARCH | {"metric": "beauty"}}, "search.metric", "valid: epsilon, payload"),
        ({"search": SEARCH | {"max_candidates": 0}}, "search.max_candidates", "integer from 1"),
        ({"search": SEARCH | {"max_candidates": 10**6}}, "search.max_candidates", "from 1 to 100000"),
        ({"search": SEARCH | {"time_limit": -1}}, "search.time_limit", "> 0"),
        ({"search": SEARCH | {"gravity": [0, 0]}}, "search.gravity", "3 numbers"),
        ({"search": SEARCH | {"margin": 0.5}}, "search.margin", "margin λ must be >= 1"),
        ({"search": SEARCH | {"fingers": ["thumb", "pinky"]}}, "search.fingers", "finger 'thumb' not found"),
        ({"search": SEARCH | {"budget": 3}}, "search.budget", "unknown key 'budget' in search"),
        ({"search": SEARCH | {"physics_check": 11}}, "search.physics_check", "from 0 to 10"),
    ],
)
def test_spec_errors_name_their_field(tmp_path, change, field, words) -> None:
    err = _error(small_spec(tmp_path / "out.parquet") | change, tmp_path)
    assert isinstance(err, InvalidInputError | HandNotFoundError), err
    assert err.field == field, (err.field, err.message)
    assert words in err.message, err.message


def test_job_count_is_capped_before_anything_runs(tmp_path) -> None:
    objects = [CUBE | {"name": f"cube{i}"} for i in range(11)]
    seeds = list(range(MAX_JOBS // (2 * 11) + 1))  # 2 hands × 11 objects × seeds > MAX_JOBS
    with pytest.raises(InvalidInputError) as info:
        parse_spec(small_spec(tmp_path / "x.parquet") | {"objects": objects, "seeds": seeds}, tmp_path)
    assert info.value.field == "seeds" and f"more than the cap of {MAX_JOBS}" in info.value.message
    assert not (tmp_path / "x.parquet").exists()


def test_toml_spec_paths_are_relative_to_the_file(tmp_path) -> None:
    (tmp_path / "meshes").mkdir()
    for name in ("b.stl", "a.obj", "notes.txt"):
        shutil.copy(ROOT / "hands" / "README.md", tmp_path / "meshes" / name)  # content is not read by the parser
    (tmp_path / "spec.toml").write_text(
        'output = "out/grasps.jsonl"\nhands = ["tri8"]\nseeds = [4, 2]\n'
        '[[objects]]\nmeshes = "meshes"\nmass = 0.1\nscale = 0.001\n[search]\nmetric = "payload"\n'
    )
    spec = load_spec(tmp_path / "spec.toml")
    assert spec.output == tmp_path / "out" / "grasps.jsonl" and spec.format == "jsonl"
    assert [o.name for o in spec.objects] == ["a", "b"]  # the mesh files of the folder, sorted; notes.txt left out
    assert spec.objects[0].shape == str(tmp_path / "meshes" / "a.obj") and spec.objects[0].scale == 0.001
    assert [j.key for j in spec.jobs()] == ["tri8/a/4", "tri8/a/2", "tri8/b/4", "tri8/b/2"]
    assert spec.search.metric == "payload"
    with pytest.raises(HandbenchError) as info:  # the mesh files are garbage: named when loaded, up front
        check_sources(spec)
    assert info.value.field == "objects[0]" and "'a.obj'" in info.value.message


# --- the rows ---------------------------------------------------------------------------------------------


def test_local_rows_are_the_search_run_directly(local_run) -> None:
    """Every job's rows are the grasps `search_grasps` finds in this process with the job's seed."""
    out, summary = local_run
    assert summary.status == "done" and summary.done == summary.total == 4 and summary.timed_out == 0
    rows, head = read_results(out)
    spec = parse_spec(small_spec(out), out.parent)
    loader = Loader(spec.hands, spec.objects)
    for job in spec.jobs():
        hand, obj = loader.hand(job.hand), loader.object(job.object)
        result = search_grasps(hand, obj, dataclasses.replace(spec.search, seed=job.seed))
        mine = [r for r in rows if r["job"] == job.key]
        assert [r["rank"] for r in mine] == list(range(1, len(result.grasps) + 1))
        for r, g in zip(mine, result.grasps, strict=True):
            assert r["candidate"] == g.candidate and r["preshape"] == g.preshape and r["refined"] == g.refined
            assert np.allclose(r["T_world_hand"], g.T_world_hand.reshape(-1), rtol=0, atol=1e-9)
            assert np.allclose([r["q"][n] for n in hand.actuated_names], g.q, rtol=0, atol=1e-9)
            assert r["metric"] == pytest.approx(g.metric, rel=1e-7)
    done = read_done(out)
    assert sorted(done) == sorted(j.key for j in spec.jobs())
    for key, record in done.items():  # row-less jobs are known by their done line alone
        assert record["grasps"] == sum(r["job"] == key for r in rows)
        assert record["stopped"] == "candidates" and record["candidates_checked"] == SEARCH["max_candidates"]
    assert len(rows) == summary.grasps > 0


def _plan(text: str) -> SimpleNamespace:
    """The recheck's view of a plan, from the row's JSON."""
    body = json.loads(text)
    contacts = [SimpleNamespace(p_world=np.array(c["position"]), link=c["link"]) for c in body["contacts"]]
    forces = SimpleNamespace(
        f_world=np.array([c["force_world"] for c in body["contacts"]]),
        f_contact=np.array([c["force_local"] for c in body["contacts"]]),
    )
    return SimpleNamespace(contacts=contacts, forces=forces, body=body)


def test_every_row_rechecked_from_the_file_alone(local_run) -> None:
    """Hands, objects and the load case are rebuilt from the file's recorded settings; each grasp is re-checked
    for penetration, equilibrium, friction cones and motor torques without the search or the pipeline."""
    out, _ = local_run
    rows, head = read_results(out)
    settings = head["settings"]
    loader = Loader(*sources(settings))
    conditions = settings["search"]["conditions"]
    gravity = conditions["gravity"]
    for r in rows:
        hand, obj = loader.hand(r["hand"]), loader.object(r["object"])
        T = np.array(r["T_world_hand"]).reshape(4, 4)
        q = np.array([r["q"][n] for n in hand.actuated_names])
        plan = _plan(r["plan"])
        assert plan.body["status"] == "feasible" and plan.body["hand_id"] == r["hand"]
        assert deepest_penetration(hand, obj, T, q) <= defaults.PENETRATION_TOLERANCE + 1e-9
        assert equilibrium_residual(plan, obj, gravity) < 1e-6 * max(1.0, obj.mass * defaults.STANDARD_G)
        mu = defaults.mu_for(conditions["mu"], obj.mu)
        assert cone_margins(plan, mu, conditions["margin"]).min() >= -1e-7
        tau = joint_torques(hand, T, q, plan)
        stated = np.array([plan.body["joint_torques"][n]["torque"] for n in hand.actuated_names])
        assert np.allclose(tau, stated, atol=1e-7, rtol=1e-6)
        limits = hand.torque_limits
        known = np.isfinite(limits)
        assert np.all(np.abs(tau[known]) <= limits[known] * (1 + 1e-6) + 1e-9)
        util = np.abs(tau[known]) / limits[known]
        assert r["torque_margin"] == pytest.approx(1.0 - util.max() if util.size else 1.0, abs=1e-6)
        assert r["contacts"] == len(plan.contacts) and r["epsilon"] == plan.body["quality"]["epsilon"]
        assert r["metric"] == r["epsilon"]  # the default metric
        if r["force_closure"]:
            assert r["epsilon"] > 0


def test_a_row_s_physics_verdict_is_hold_test_on_the_grasp_rebuilt_from_the_file(tmp_path) -> None:
    """`physics_check = 2`: the best two grasps of the job carry a verdict and a slip, the others none; each equals
    `app.sim.hold_test` (servo, the grip factor) run here on the grasp rebuilt from the file alone (hand, object
    and load case from its recorded settings, T and q from the row, the plan re-made by the pipeline)."""
    from app.core.contact import forget_scenes
    from app.core.gfo.socp import clear_cache
    from app.core.plan import plan_grasp
    from app.sim.hold import GRIP, hold_test
    from app.synthesis import Conditions
    from app.synthesis.checks import request as grasp_request

    out = tmp_path / "held.jsonl"
    spec = {**small_spec(out, max_candidates=24), "hands": ["tri8"], "objects": ["sphere60"]}
    spec["search"] = spec["search"] | {"physics_check": 2}
    summary = run_batch(spec, workers=1)
    assert summary.status == "done"
    rows, head = read_results(out)
    assert len(rows) >= 3 and head["settings"]["physics_check"] == 2
    loader = Loader(*sources(head["settings"]))
    c = head["settings"]["search"]["conditions"]
    conditions = Conditions(mu=c["mu"], gravity=tuple(c["gravity"]), margin=c["margin"])
    for r in rows:
        if r["rank"] > 2:
            assert r["physics"] is None and r["physics_slip"] is None
            continue
        hand, obj = loader.hand(r["hand"]), loader.object(r["object"])
        q = np.array([r["q"][n] for n in hand.actuated_names])
        request = grasp_request(hand, obj, np.array(r["T_world_hand"]).reshape(4, 4), q, conditions)
        clear_cache()  # as the worker does before each physics check: a warm solver's last digits depend on what
        forget_scenes()  # it solved before, and 1 s of contact dynamics turns them into ~1e-5 of the slip
        again = hold_test(request, plan_grasp(request), mode="servo", grip=GRIP)
        assert r["physics"] == again.verdict and r["physics_slip"] == pytest.approx(again.slip, rel=1e-6, abs=1e-9)
    verdicts = [r["physics"] for r in rows if r["rank"] <= 2]
    assert verdicts == ["held", "held"], verdicts  # tri8's best grasps hold (README, the physics check)
    assert read_done(out)["tri8/sphere60/0"]["held"] == 2


def test_parquet_is_readable_by_pyarrow_with_the_settings(local_run) -> None:
    out, summary = local_run
    table = pq.read_table(out)  # the folder of parts, as one table
    assert table.num_rows == summary.grasps
    head = json.loads(table.schema.metadata[b"handbench.batch"])
    assert head["settings"]["search"]["max_candidates"] == SEARCH["max_candidates"]
    assert head["settings"]["seeds"] == [0] and [h["name"] for h in head["settings"]["hands"]] == ["tri8", "quad4"]
    assert table.schema.field("T_world_hand").type.list_size == 16
    for T in table.column("T_world_hand").to_pylist():  # a rigid transform, row-major
        M = np.array(T).reshape(4, 4)
        assert np.allclose(M[:3, :3].T @ M[:3, :3], np.eye(3), atol=1e-9) and M[3].tolist() == [0, 0, 0, 1]
    assert set(table.column("hand").to_pylist()) <= {"tri8", "quad4"}


def test_ray_engine_writes_the_same_rows(local_run, tmp_path) -> None:
    pytest.importorskip("ray")
    out, _ = local_run
    ray_out = tmp_path / "ray.parquet"
    summary = run_batch(small_spec(ray_out), engine="ray", workers=2)
    assert summary.status == "done" and summary.done == 4
    (got, got_head), (want, want_head) = read_results(ray_out), read_results(out)
    assert got_head == want_head
    assert_same_rows(got, want)


def test_zip_and_urdf_paths_load_like_the_library(local_run, tmp_path) -> None:
    """tri8 as a zip of its folder's URDF + hand.toml writes the library tri8's rows (hand name aside)."""
    out, _ = local_run
    archive = tmp_path / "tri8copy.zip"
    with zipfile.ZipFile(archive, "w") as z:
        for name in ("tri8.urdf", "hand.toml"):
            z.write(ROOT / "hands" / "tri8" / name, f"tri8copy/{name}")
    zip_out = tmp_path / "zip.jsonl"
    spec = small_spec(zip_out) | {"hands": [str(archive)], "objects": ["sphere60"]}
    assert run_batch(spec, workers=1).status == "done"
    got, _ = read_results(zip_out)
    want = [r for r in read_results(out)[0] if r["job"] == "tri8/sphere60/0"]
    assert got and len(got) == len(want)
    assert all(json.loads(r["plan"])["hand_id"] == "tri8copy" for r in got)
    renamed = [
        r | {"job": w["job"], "hand": "tri8", "plan": r["plan"].replace("tri8copy", "tri8")}
        for r, w in zip(got, want, strict=True)
    ]
    assert_same_rows(renamed, want)


def test_a_public_hand_by_urdf_path(tmp_path) -> None:
    urdf = public_hand("allegro_right", "allegro_hand_right.urdf")
    out = tmp_path / "allegro.jsonl"
    spec = small_spec(out) | {"hands": [str(urdf)], "objects": [{"primitive": "sphere", "size": [0.035], "mass": 0.1}]}
    summary = run_batch(spec | {"search": SEARCH | {"max_candidates": 12}}, workers=1)
    rows, head = read_results(out)
    assert summary.status == "done" and head["settings"]["hands"][0]["kind"] == "urdf"
    assert rows and all(r["hand"] == "allegro_hand_right" and len(r["q"]) == 16 for r in rows)


# --- stop and resume --------------------------------------------------------------------------------------


def _start(script: str) -> subprocess.Popen:
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-c", script], cwd=ROOT, env=env, start_new_session=True, stderr=subprocess.PIPE
    )


# jobs of the batches stopped by Ctrl-C: enough that the rest cannot finish before the signal lands (24 jobs of
# max_candidates 8 took ~1.5 s once the search got faster, and a CI run saw the batch done before its SIGINT)
STOPPED_JOBS = 120


def _wait_for_done_lines(out: Path, n: int, proc: subprocess.Popen, timeout: float = 120.0) -> int:
    log = out.with_name(out.name + ".done.jsonl")
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        lines = log.read_text().count("\n") - 1 if log.exists() else 0
        if lines >= n:
            return lines
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
        time.sleep(0.05)
    raise AssertionError(f"no {n} done lines in {timeout} s")


def test_resume_after_kill_9_ends_with_the_rows_of_an_uninterrupted_run(tmp_path) -> None:
    out = tmp_path / "killed.jsonl"
    spec = small_spec(out, seeds=(0, 1, 2, 3))  # 16 jobs
    script = f"from app.batch import run_batch\nrun_batch({spec!r}, workers=1, flush_seconds=0.0)\n"
    proc = _start(script)
    _wait_for_done_lines(out, 3, proc)
    os.killpg(proc.pid, signal.SIGKILL)  # the batch and its pool, mid-run
    proc.wait(timeout=30)
    finished = read_done(out)
    assert 3 <= len(finished) < 16, len(finished)
    summary = run_batch(spec, workers=2)
    assert summary.status == "done" and summary.resumed == len(finished) and summary.done == 16
    log_lines = out.with_name(out.name + ".done.jsonl").read_text().splitlines()[1:]
    keys = [json.loads(line)["job"] for line in log_lines]
    assert sorted(keys) == sorted(set(keys)) and len(keys) == 16  # every job once: none repeated
    assert {k: read_done(out)[k] for k in finished} == finished  # the finished ones were not run again
    reference = tmp_path / "reference.jsonl"
    assert run_batch(small_spec(reference, seeds=(0, 1, 2, 3)), workers=2).status == "done"
    (got, got_head), (want, want_head) = read_results(out), read_results(reference)
    assert got_head == want_head
    assert_same_rows(got, want)


def test_ctrl_c_keeps_the_finished_rows_and_resumes(tmp_path) -> None:
    out = tmp_path / "stopped.parquet"
    spec_file = tmp_path / "spec.toml"
    seeds = list(range(STOPPED_JOBS // 2))
    spec_file.write_text(
        f'output = "{out.name}"\nhands = ["tri8", "quad4"]\nobjects = ["sphere60"]\nseeds = {seeds}\n'
        "[search]\nmax_candidates = 8\nrefine_steps = 2\ntime_limit = 120.0\n"
    )
    script = f"from app.cli import main\nraise SystemExit(main(['batch', {str(spec_file)!r}, '--workers', '1']))\n"
    proc = _start(script)
    _wait_for_done_lines(out, 1, proc)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole foreground group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()
    assert "run the same command again to resume" in err.decode() and "Traceback" not in err.decode()
    rows, _ = read_results(out)
    done = read_done(out)
    assert 1 <= len(done) < STOPPED_JOBS and len(rows) == sum(r["grasps"] for r in done.values())
    summary = run_batch(spec_file, workers=1)
    assert summary.status == "done" and summary.resumed == len(done) and summary.done == STOPPED_JOBS
    assert pq.read_table(out).num_rows == len(read_results(out)[0])


def test_ctrl_c_stops_a_ray_batch_and_a_local_run_resumes_it(tmp_path) -> None:
    """`handbench batch --engine ray`: SIGINT to the batch process alone (not its group: Ray's own processes
    must be stopped by the batch) ends it within STOP_S with exit 130, the message and no traceback; the done
    lines on disk are the ones its summary counts; the same spec resumed on the local engine finishes the rest."""
    pytest.importorskip("ray")
    out = tmp_path / "ray.jsonl"
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(
        f'output = "{out.name}"\nhands = ["tri8", "quad4"]\nobjects = ["sphere60"]\n'
        f"seeds = {list(range(STOPPED_JOBS // 2))}\n"
        "[search]\nmax_candidates = 8\nrefine_steps = 2\ntime_limit = 120.0\n"
    )
    args = ["batch", str(spec_file), "--engine", "ray", "--workers", "2"]
    proc = _start(f"from app.cli import main\nraise SystemExit(main({args!r}))\n")
    _wait_for_done_lines(out, 1, proc, timeout=240.0)  # Ray starts in 5-40 s here
    os.kill(proc.pid, signal.SIGINT)
    t0 = time.monotonic()
    _, err = proc.communicate(timeout=STOP_S)
    assert time.monotonic() - t0 < STOP_S and proc.returncode == 130, err.decode()
    assert "run the same command again to resume" in err.decode() and "Traceback" not in err.decode()
    done = read_done(out)
    assert 1 <= len(done) < STOPPED_JOBS
    summary = run_batch(spec_file, workers=2)
    assert summary.status == "done" and summary.resumed == len(done) and summary.done == STOPPED_JOBS
    keys = [json.loads(line)["job"] for line in out.with_name(out.name + ".done.jsonl").read_text().splitlines()[1:]]
    assert sorted(keys) == sorted(set(keys)) and len(keys) == STOPPED_JOBS  # no job run twice


def test_resume_refuses_other_settings(local_run) -> None:
    out, _ = local_run
    with pytest.raises(InvalidInputError) as info:
        run_batch(small_spec(out, max_candidates=9), workers=1)
    assert info.value.field == "search" and "other 'search' settings" in info.value.message
    summary = run_batch(small_spec(out), workers=1)  # the same spec: nothing left to do
    assert summary.status == "done" and summary.resumed == 4 and summary.grasps == 0


@pytest.mark.parametrize(
    ("options", "field", "words"),
    [
        ({"engine": "dask"}, "engine", "valid: local, ray"),
        ({"workers": 0}, "workers", "integer from 1"),
        ({"address": "auto"}, "address", "--engine ray"),
    ],
)
def test_run_options_are_checked_before_anything_runs(tmp_path, options, field, words) -> None:
    out = tmp_path / "never.parquet"
    with pytest.raises(InvalidInputError) as info:
        run_batch(small_spec(out), **options)
    assert info.value.field == field and words in info.value.message
    assert not out.exists()


def test_cli_names_the_field_and_exits_2(tmp_path, capsys) -> None:
    from app.cli import main

    (tmp_path / "spec.toml").write_text(
        'output = "o.jsonl"\nhands = ["tri8"]\nobjects = ["sphere60"]\nseeds = [0]\n[search]\nmetric = "beauty"\n'
    )
    assert main(["batch", str(tmp_path / "spec.toml")]) == 2
    err = capsys.readouterr().err
    assert "unknown metric 'beauty'; valid: epsilon" in err and "(field: search.metric)" in err
    assert not (tmp_path / "o.jsonl").exists()


def test_the_readme_spec_parses(tmp_path) -> None:
    """The README's example spec is valid TOML and a valid spec (its example files replaced by real ones)."""
    import re
    import tomllib

    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Batch generation.*?```toml\n(.*?)```", text, re.S)
    assert block is not None
    data = tomllib.loads(block.group(1))
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "cube.stl").write_bytes(b"")
    spec = parse_spec(data | {"hands": ["tri8", "dhmn5"]}, tmp_path)
    assert [o.name for o in spec.objects] == ["sphere60", "box60", "cube"] and spec.search.fingers == ("thumb", "index")
    assert spec.format == "parquet" and len(spec.jobs()) == 2 * 3 * 3 and spec.search.max_candidates == 200


def test_an_unguarded_script_gets_a_clear_error(tmp_path) -> None:
    """The local engine's workers import the caller's main module: a script without the `__main__` guard is
    told so, and the re-imported call touches no file."""
    script = tmp_path / "unguarded.py"
    out = tmp_path / "o.jsonl"
    spec = {"output": str(out), "hands": ["tri8"], "objects": ["sphere60"], "seeds": [0], "search": SEARCH}
    script.write_text(f"from app.batch import run_batch\nrun_batch({spec!r}, workers=1)\n")
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert 'must call it under `if __name__ == "__main__":`' in proc.stderr.splitlines()[-1], proc.stderr[-2000:]
    assert out.read_text().count("\n") == 1 and read_done(out) == {}  # the header only: no job recorded
