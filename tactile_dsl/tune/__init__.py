"""Tuning: θ chosen in simulation by CMA-ES, measured over a sweep's variations.

- :mod:`.objective`: what is minimised (:data:`OBJECTIVES`), from a candidate's run records.
- :mod:`.search`: CMA-ES over the box of the tuned θ (:class:`CmaSearch`), told ranks.
- :mod:`.tuned_file`: the tuned copy of the skill file, with how it was tuned.
- :mod:`.figure`: the convergence plot.
- :mod:`.tune`: the loop of generations, the check on fresh seeds (:func:`tune`).
"""

from .objective import OBJECTIVES, Measured, Objective, measure
from .search import CmaSearch, TunedParam, parse_param, rank
from .tune import Candidate, TuneResult, check_params, tune
from .tuned_file import tuned_text, write_tuned

__all__ = [
    "OBJECTIVES",
    "Candidate",
    "CmaSearch",
    "Measured",
    "Objective",
    "TuneResult",
    "TunedParam",
    "check_params",
    "measure",
    "parse_param",
    "rank",
    "tune",
    "tuned_text",
    "write_tuned",
]
