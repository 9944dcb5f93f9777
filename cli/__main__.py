"""``python -m tactile_dsl.cli``: the same as the ``tskill`` console script."""

from . import main

main()
