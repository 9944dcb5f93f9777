"""The MuJoCo backend passes the backend contract, in each task scene's start pose."""

from __future__ import annotations

from pathlib import Path

import pytest

from tactile_dsl.backends.base import Backend, BackendError
from tactile_dsl.backends.mujoco_backend import MuJoCoBackend
from tactile_dsl.language.compiler import load_skill
from tactile_dsl.sim.scenes import build_scene

from ..conftest import ROOT
from .contract import BackendContract

SKILL = load_skill(ROOT / "skills" / "unscrew.yaml")


class TestMuJoCoBackend(BackendContract):
    tool = SKILL.tool

    def make_backend(self) -> Backend:
        return MuJoCoBackend(build_scene("unscrew", self.tool))

    def test_metrics_are_the_scenes(self, backend: Backend) -> None:
        backend.start()
        assert set(backend.metrics()) == {"screw_turns", "screw_out"}
        assert not backend.compensates_gravity


@pytest.mark.parametrize("scene", ["lever", "cut"])
def test_the_other_scenes_pass_the_contract_too(scene: str) -> None:
    tool = load_skill(ROOT / "skills" / f"{scene}.yaml").tool

    class Instance(BackendContract):
        pass

    inst = Instance()
    inst.tool = tool
    inst.make_backend = lambda: MuJoCoBackend(build_scene(scene, tool))  # type: ignore[method-assign]
    # the lever's hook starts beside the lid's gap, nothing beneath it to press on
    skip = {"test_pressing_down_reads_as_the_tool_pressing_down"} if scene == "lever" else set()
    for name in dir(BackendContract):
        if name.startswith("test_") and name not in skip:
            b = inst.make_backend()
            try:
                getattr(inst, name)(b)
            finally:
                b.stop()


def test_a_diverged_simulation_is_a_backend_error_not_a_silent_reset(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """MuJoCo resets a state whose acceleration is not finite and counts the warning; the
    backend reports that as a BackendError (the run fails cleanly) instead of stepping on
    from a reset arm. Finite commands cannot make it (they are limited and checked), so the
    state itself is poisoned here, as a diverging contact would."""
    monkeypatch.chdir(tmp_path)  # MuJoCo logs the warning to MUJOCO_LOG.TXT in the cwd
    backend = MuJoCoBackend(build_scene("unscrew", SKILL.tool))
    try:
        backend.start()
        hold = backend.hold_torque()
        backend.write(hold)  # a healthy step: no warning
        backend.scene.data.qvel[0] = float("inf")
        with pytest.raises(BackendError, match=r"diverged .*bad velocity"):
            backend.write(hold)
    finally:
        backend.stop()
