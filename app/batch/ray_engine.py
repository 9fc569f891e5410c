"""The Ray engine (the only module that imports ray): an `ActorPool` of `JobRunner` actors, one CPU each.

Each actor loads its hands once, as a local worker does; Ray places the actors and `ActorPool.map_unordered`
hands each the next job when it is free, so there is no scheduler of ours. `address` joins an existing cluster
(`ray.init(address=...)`: "auto", or "ray://head:10001" through Ray Client); without it a local Ray instance is
started with `workers` CPUs and shut down afterwards. Workers import `app` and read the spec's paths: on a
cluster every node needs handbench installed and the hand and mesh files at the same paths.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

from app.batch.spec import BatchSpec, Job
from app.batch.worker import JobResult, JobRunner
from app.core.errors import InvalidInputError

INSTALL = 'the Ray engine needs ray: pip install "handbench[ray]"'


def ray_module() -> Any:
    try:
        import ray
    except ImportError:
        raise InvalidInputError(INSTALL, field="engine") from None
    return ray


def run_ray(
    spec: BatchSpec, jobs: list[Job], workers: int | None, address: str | None
) -> Generator[JobResult, None, None]:
    """Results as jobs finish (any order); closing the iterator kills the actors (running jobs are lost)."""
    ray = ray_module()
    from ray.util import ActorPool

    started = not ray.is_initialized()
    if started:
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    actors: list[Any] = []
    try:
        n = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        Runner = ray.remote(num_cpus=1)(JobRunner)
        actors = [Runner.remote(spec) for _ in range(min(n, len(jobs)))]
        pool = ActorPool(actors)
        yield from pool.map_unordered(lambda actor, job: actor.run.remote(job), jobs)
    finally:
        for actor in actors:
            ray.kill(actor)
        if started:
            ray.shutdown()
