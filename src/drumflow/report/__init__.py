"""The paper's drivers: ``drumflow reproduce`` (:mod:`.reproduce`), its stages (:mod:`.stages`, one module
each, listed in :mod:`drumflow.registry`) and its ``report.md`` (:mod:`.markdown`).

The analyses they run live in :mod:`drumflow.analysis`, the paper's numbers in
:mod:`drumflow.paper`. See ``docs/paper.md``.
"""

from .markdown import make_report
from .reproduce import ReproduceResult, reproduce

__all__ = ["reproduce", "ReproduceResult", "make_report"]
