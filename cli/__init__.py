"""The command line, ``tskill``: a thin typer + rich layer over :mod:`tactile_dsl`.

This folder installs as ``tactile_dsl.cli`` (see pyproject.toml), not as a top-level ``cli``.
The console script's entry point, :func:`main`, imports the commands only once it can report an
interruption (Ctrl-C while the heavy modules load) as one line and exit 130, not a traceback.
"""

from __future__ import annotations

import sys

__all__ = ["main"]


def main() -> None:
    """Console-script entry point."""
    try:
        from tactile_dsl.signals import stop_on_termination

        stop_on_termination()  # SIGTERM and SIGHUP stop a run as Ctrl-C does
        from .app import app_for

        app_for(sys.argv[1:])()  # exits with the command's code
    except KeyboardInterrupt:
        print("\ntskill: interrupted", file=sys.stderr)
        sys.exit(130)
