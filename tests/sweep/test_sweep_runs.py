"""Sweeps with the real physics: a sweep's runs are the single runs `tskill run` makes with the
same overrides and seeds (wall-clock fields aside), through the local pool and through a Ray
head started here on the loopback address; and its table counts them."""

from __future__ import annotations

import json
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from tactile_dsl.run import RunOptions, run_skill
from tactile_dsl.sweep import LocalPool, RayCluster, build_plan, parse_vary, run_sweep
from tactile_dsl.sweep.sweep import SweepResult

from ..conftest import ROOT

PRESS = ROOT / "skills" / "press.yaml"
WALL_CLOCK = ("wall_time_s", "real_time_factor", "timing")
VARY = "scene.stiffness_n_m=5000,20000"


def _physics(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in WALL_CLOCK}


def _plan():
    return build_plan(PRESS, [parse_vary(VARY)], (3,), "realistic")


@pytest.fixture(scope="module")
def local(tmp_path_factory: pytest.TempPathFactory) -> SweepResult:
    pool = LocalPool(2)
    try:
        return run_sweep(_plan(), pool, tmp_path_factory.mktemp("sweep-local"))
    finally:
        pool.close()


def test_a_sweeps_runs_are_the_single_runs(local: SweepResult) -> None:
    assert local.made == 2 and local.held == 0
    for rec in local.records:
        assert rec.status == "done", rec.error
        ((key, value),) = rec.values.items()
        assert rec.overrides == [f"{key}={value!r}"]  # as `tskill run --set` is given it
        single = run_skill(
            PRESS, RunOptions(overrides=rec.overrides, plant="realistic", seed=rec.seed)
        )
        assert rec.summary is not None
        assert _physics(rec.summary) == _physics(single.summary.to_dict())
    # the stiffer plate pushes back harder at the touch (the physics differs between cells)
    soft, stiff = (r.summary["contact_force_n"]["max"] for r in local.records)  # type: ignore[index]
    assert stiff > soft


def test_the_table_and_files_agree_with_the_records(local: SweepResult) -> None:
    for cell, rec in zip(local.stats, local.records, strict=True):
        assert rec.summary is not None
        assert (cell.runs, cell.successes) == (1, int(rec.summary["success"]))
        assert cell.peak_force_max_n == rec.summary["contact_force_n"]["max"]
    lines = (local.out / "runs.jsonl").read_text().splitlines()
    assert sorted(json.loads(x)["run_id"] for x in lines) == sorted(r.run_id for r in local.records)
    assert (local.out / "runs.csv").read_text().count("\n") == 3
    assert (local.out / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def ray_head(monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """A Ray head on the loopback address with token authentication (Ray 2.61's default): the
    token in a file of the test's, named to the head and to this process (the driver)."""
    pytest.importorskip("ray")
    ray = shutil.which("ray", path=str(Path(sys.executable).parent))
    assert ray is not None, "ray's command is installed with the package"
    port = _free_port()
    # short: Ray's sockets live under it, and a Unix socket's path has at most 107 bytes
    temp = tempfile.mkdtemp(prefix="tskill-ray-", dir="/tmp")
    token = Path(temp) / "auth_token"
    token.write_text(secrets.token_hex(32))
    monkeypatch.setenv("RAY_AUTH_MODE", "token")
    monkeypatch.setenv("RAY_AUTH_TOKEN_PATH", str(token))
    start = [
        ray, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}",
        "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats",
        "--object-store-memory=200000000", f"--temp-dir={temp}",
    ]  # fmt: skip
    started = subprocess.run(start, capture_output=True, text=True, timeout=180)
    assert started.returncode == 0, started.stdout + started.stderr
    try:
        yield f"127.0.0.1:{port}"
    finally:
        subprocess.run([ray, "stop", "--force"], capture_output=True, timeout=120)
        shutil.rmtree(temp, ignore_errors=True)


@pytest.mark.filterwarnings("ignore::DeprecationWarning", "ignore::FutureWarning")
def test_a_sweep_on_a_ray_head_gives_the_local_pools_results(
    local: SweepResult, ray_head: str, tmp_path: Path
) -> None:
    cluster = RayCluster(ray_head)
    try:
        cluster.connect()
        assert cluster.workers == 2
        remote = run_sweep(_plan(), cluster, tmp_path / "sweep-ray")
    finally:
        cluster.close()
    assert remote.made == 2
    for a, b in zip(local.records, remote.records, strict=True):
        assert a.run_id == b.run_id and b.status == "done", b.error
        assert _physics(a.summary or {}) == _physics(b.summary or {})
    assert [s.to_dict() for s in local.stats] == [s.to_dict() for s in remote.stats]


def test_recordings_are_kept_only_when_asked(local: SweepResult, tmp_path: Path) -> None:
    assert not (local.out / "recordings").exists()
    plan = build_plan(PRESS, [], (1,), "ideal")
    pool = LocalPool(1)
    try:
        kept = run_sweep(plan, pool, tmp_path, keep_recordings=True)
    finally:
        pool.close()
    (rec,) = kept.records
    run_dir = tmp_path / "recordings" / rec.run_id
    assert (run_dir / "recording.tsrec").stat().st_size > 0
    assert json.loads((run_dir / "summary.json").read_text())["success"] == rec.success
