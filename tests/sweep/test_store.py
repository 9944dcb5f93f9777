"""The sweep directory: records kept as they arrive, a torn last line dropped, another sweep's
directory refused."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from tactile_dsl.errors import TskillError
from tactile_dsl.sweep.record import RunRecord
from tactile_dsl.sweep.store import SweepStore

MANIFEST = {"skill_sha256": "abc", "plant": "realistic", "set": [], "vary": ["scene.k=1,2"]}


def _rec(rid: str, status: str = "done") -> RunRecord:
    summary = None if status != "done" else {"success": True, "contact_force_n": {"max": 3.0}}
    return RunRecord(rid, 0, 1, {"scene.k": 1.0}, status, summary)  # type: ignore[arg-type]


def test_records_survive_a_reopen_and_a_torn_last_line(tmp_path: Path) -> None:
    store = SweepStore(tmp_path, MANIFEST, ["scene.k"]).open()
    store.add(_rec("a"))
    store.add(_rec("b", "crashed"))
    store.close()
    with (tmp_path / "runs.jsonl").open("a") as f:
        f.write('{"run_id": "c", "cell": 0, "se')  # a kill in mid-write
    again = SweepStore(tmp_path, {**MANIFEST, "vary": ["scene.k=1,2,3"]}, ["scene.k"]).open()
    assert again.done("a") and not again.done("b") and not again.done("c")
    again.add(_rec("c"))
    again.close()
    lines = (tmp_path / "runs.jsonl").read_text().splitlines()
    assert [json.loads(x)["run_id"] for x in lines] == ["a", "b", "c"]


def test_another_sweeps_directory_is_refused(tmp_path: Path) -> None:
    SweepStore(tmp_path, MANIFEST, []).open().close()
    with pytest.raises(TskillError, match=r"holds another sweep .*skill_sha256"):
        SweepStore(tmp_path, {**MANIFEST, "skill_sha256": "def"}, []).open()


def test_an_edited_line_is_named(tmp_path: Path) -> None:
    (tmp_path / "runs.jsonl").write_text('{"run_id": "a"}\nnot json\n')
    with pytest.raises(TskillError, match=r"runs.jsonl:1: not a run's record"):
        SweepStore(tmp_path, MANIFEST, []).open()


def test_the_table_has_a_row_per_run_with_the_varied_values(tmp_path: Path) -> None:
    store = SweepStore(tmp_path, MANIFEST, ["scene.k"]).open()
    path = store.write_table([_rec("a"), _rec("b", "error")])
    store.close()
    rows = list(csv.DictReader(path.read_text().splitlines()))
    assert [(r["run_id"], r["scene.k"], r["status"]) for r in rows] == [
        ("a", "1.0", "done"),
        ("b", "1.0", "error"),
    ]
    assert rows[0]["contact_force_max_n"] == "3.0"
