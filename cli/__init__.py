"""The command line, ``tskill``: a thin typer + rich layer over :mod:`tactile_dsl`.

This folder installs as ``tactile_dsl.cli`` (see pyproject.toml), not as a top-level ``cli``.
"""
