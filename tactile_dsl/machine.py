"""What machine a measurement was made on (:func:`this_machine`): timings are compared as ratios
within one run, and a ratio still depends on the CPU (a slower one pays more for Python's fixed
costs), so a benchmark's report names it."""

from __future__ import annotations

import contextlib
import os
import platform
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

__all__ = ["Machine", "cpu_of_cpuinfo", "process_age_s", "this_machine"]

CPUINFO = Path("/proc/cpuinfo")
PROC_STAT = Path("/proc/self/stat")
PROC_UPTIME = Path("/proc/uptime")
DISTRIBUTIONS = (("numpy", "numpy"), ("mujoco", "mujoco"), ("pinocchio", "pin"))


@dataclass(frozen=True, slots=True)
class Machine:
    cpu_model: str  # as the OS names it ("unknown" where it does not)
    cpu_mhz: float | None  # the first core's clock as the OS last read it [MHz], None: unknown
    logical_cores: int  # the machine's
    usable_cores: int  # this process may run on (its CPU affinity)
    system: str  # OS, release and architecture
    python: str
    libraries: dict[str, str]  # distribution -> version ("missing": not installed)

    def describe(self) -> str:
        """One line: the CPU, its cores, the system and the versions that matter to timings."""
        clock = f", {self.cpu_mhz / 1e3:.2f} GHz" if self.cpu_mhz else ""
        libs = ", ".join(f"{k} {v}" for k, v in self.libraries.items())
        return (
            f"{self.cpu_model}{clock}, {self.usable_cores} of {self.logical_cores} cores "
            f"usable; {self.system}; Python {self.python}; {libs}"
        )


def cpu_of_cpuinfo(text: str) -> tuple[str | None, float | None]:
    """The first processor's ``model name`` and ``cpu MHz`` in a /proc/cpuinfo text (None for
    what it does not give)."""
    model: str | None = None
    mhz: float | None = None
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if not sep:
            continue
        key, value = key.strip(), value.strip()
        if key == "model name" and model is None and value:
            model = value
        elif key == "cpu MHz" and mhz is None:
            try:
                mhz = float(value)
            except ValueError:
                mhz = None
        if model is not None and mhz is not None:
            break
    return model, mhz


def _version(dist: str) -> str:
    try:
        return version(dist)
    except PackageNotFoundError:
        return "missing"


def this_machine() -> Machine:
    """The machine this process runs on."""
    model: str | None = None
    mhz: float | None = None
    with contextlib.suppress(OSError):  # not Linux: platform's name below
        model, mhz = cpu_of_cpuinfo(CPUINFO.read_text(encoding="utf-8", errors="replace"))
    logical = os.cpu_count() or 1
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on every platform
        usable = logical
    return Machine(
        cpu_model=model or platform.processor() or "unknown",
        cpu_mhz=mhz,
        logical_cores=logical,
        usable_cores=usable,
        system=f"{platform.system()} {platform.release()} {platform.machine()}",
        python=platform.python_version(),
        libraries={name: _version(dist) for name, dist in DISTRIBUTIONS},
    )


def process_age_s() -> float | None:
    """How long this process has run [s], to the OS's clock tick (10 ms on Linux): the system's
    uptime less the process's start (/proc); None where the OS does not say."""
    try:
        stat = PROC_STAT.read_text(encoding="ascii")
        uptime = float(PROC_UPTIME.read_text(encoding="ascii").split()[0])
        # the fields after the command's name in parentheses (which may hold spaces); the
        # start time is field 22 of the whole line, the 20th after the name
        start_ticks = int(stat.rsplit(")", 1)[1].split()[19])
        ticks = os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return None
    return max(0.0, uptime - start_ticks / ticks)
