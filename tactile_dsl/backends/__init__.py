"""Backends: where a skill's torques go and its robot state comes from. The contract
(:class:`~tactile_dsl.backends.base.Backend`) is the same for the simulated Panda and a real one."""

from .base import Backend, BackendError, BackendState

__all__ = ["Backend", "BackendError", "BackendState"]
