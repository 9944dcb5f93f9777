"""Shared fixtures: paths of the repository, and the shipped skills."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

# no test writes into the user's preflight records (~/.cache/tskill/preflight): a test that
# wants a store of its own sets the variable itself; what it restores to is this
os.environ["TSKILL_PREFLIGHT_DIR"] = tempfile.mkdtemp(prefix="tskill-test-preflight-")

ROOT = Path(__file__).resolve().parent.parent
SKILLS = sorted((ROOT / "skills").glob("*.yaml"))
CORPUS = ROOT / "tests" / "corpus"


@pytest.fixture
def in_repo(monkeypatch: pytest.MonkeyPatch) -> Path:
    """Run from the repository root, so that printed paths are relative and stable."""
    monkeypatch.chdir(ROOT)
    return ROOT


TURNING = ROOT / "tests" / "fixtures" / "turning.yaml"  # unscrew with offset (relative) turns


@pytest.fixture
def unscrew_text() -> str:
    """The unscrew skill written with relative turns (the shipped one turns to absolute goals);
    the compiler's checks are exercised on it."""
    return TURNING.read_text(encoding="utf-8")
