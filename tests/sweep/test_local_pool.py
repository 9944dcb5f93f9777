"""The local pool: every run reported once, a dead worker's run reported crashed and the
sweep going on with a new worker."""

from __future__ import annotations

from tactile_dsl.sweep.executors.local import LocalPool
from tactile_dsl.sweep.plan import RunSpec
from tactile_dsl.sweep.record import RunRecord

from . import helpers


def _specs(n: int) -> list[RunSpec]:
    return [
        RunSpec(f"r{s}", 0, s, (("scene.k", 1.0),), (), "ideal", "x.yaml", "/x.yaml", "", "")
        for s in range(1, n + 1)
    ]


def _run(pool: LocalPool, specs: list[RunSpec]) -> tuple[list[str], list[RunRecord]]:
    started: list[str] = []
    done: list[RunRecord] = []
    try:
        pool.run(specs, lambda s: started.append(s.run_id), done.append)
    finally:
        pool.close()
    return started, done


def test_every_run_is_made_once_by_two_workers() -> None:
    specs = _specs(6)
    started, done = _run(LocalPool(2, helpers.echo), specs)
    assert sorted(started) == sorted(s.run_id for s in specs)
    assert sorted(r.run_id for r in done) == sorted(started)
    assert [r.success for r in sorted(done, key=lambda r: r.seed)] == [False, True] * 3
    assert len({r.summary["pid"] for r in done if r.summary}) == 2  # both workers worked


def test_a_worker_that_dies_is_reported_and_replaced() -> None:
    specs = _specs(6)
    _, done = _run(LocalPool(2, helpers.dies_at_seed_3), specs)
    by_seed = {r.seed: r for r in done}
    assert sorted(by_seed) == [1, 2, 3, 4, 5, 6]
    crashed = by_seed[3]
    assert crashed.status == "crashed" and "killed by SIGKILL" in (crashed.error or "")
    assert all(by_seed[s].status == "done" for s in (1, 2, 4, 5, 6))


def test_the_workers_are_kept_between_runs_until_closed() -> None:
    pool = LocalPool(2, helpers.echo)
    first: list[RunRecord] = []
    second: list[RunRecord] = []
    try:
        pool.run(_specs(4), lambda s: None, first.append)
        pool.run(_specs(4), lambda s: None, second.append)
    finally:
        pool.close()
    pids = {r.summary["pid"] for r in first if r.summary}
    assert pids == {r.summary["pid"] for r in second if r.summary} and len(pids) == 2


def test_an_empty_list_starts_no_worker() -> None:
    assert _run(LocalPool(2, helpers.echo), []) == ([], [])
