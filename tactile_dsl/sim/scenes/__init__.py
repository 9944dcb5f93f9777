"""The task scenes, one module each, built with MjSpec around the Panda: :mod:`.base` holds
what they share and :func:`~.base.build_scene`; the catalogue
(:mod:`tactile_dsl.scene_catalog`) names them, their settings and metrics, and the module that
builds each."""

from __future__ import annotations

from .base import Scene, TaskPose, build_scene

__all__ = ["Scene", "TaskPose", "build_scene"]
