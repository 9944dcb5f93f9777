"""What machine a measurement ran on (tactile_dsl.machine)."""

from __future__ import annotations

from tactile_dsl.machine import cpu_of_cpuinfo, process_age_s, this_machine

CPUINFO = """processor\t: 0
vendor_id\t: GenuineIntel
model name\t: Intel(R) Xeon(R) CPU @ 2.00GHz
cpu MHz\t\t: 2000.170
cache size\t: 39424 KB

processor\t: 1
model name\t: Intel(R) Xeon(R) CPU @ 2.00GHz
cpu MHz\t\t: 1999.998
"""


def test_the_first_processor_of_a_cpuinfo_is_read() -> None:
    assert cpu_of_cpuinfo(CPUINFO) == ("Intel(R) Xeon(R) CPU @ 2.00GHz", 2000.170)


def test_a_cpuinfo_without_them_gives_none() -> None:
    assert cpu_of_cpuinfo("processor\t: 0\nFeatures\t: fp asimd\ncpu MHz\t: ?\n") == (None, None)


def test_this_machine_names_its_cpu_cores_and_versions() -> None:
    m = this_machine()
    assert m.cpu_model and 1 <= m.usable_cores <= m.logical_cores
    assert m.cpu_mhz is None or m.cpu_mhz > 0
    assert set(m.libraries) == {"numpy", "mujoco", "pinocchio"}
    assert all(v != "missing" for v in m.libraries.values())  # the project's own dependencies
    line = m.describe()
    assert m.cpu_model in line and f"{m.usable_cores} of {m.logical_cores}" in line


def test_this_process_has_an_age() -> None:
    """On Linux, to the OS's tick; the test process has run for at least the imports."""
    age = process_age_s()
    assert age is None or 0.0 < age < 86400.0
