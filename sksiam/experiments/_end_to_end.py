"""End-to-end evaluation: gesture recognition and error detection on whole trials.

The public names, from the modules that hold them, one job each:

- :mod:`._streams`: :func:`stream_windows`, the windows a runtime monitor
  sees in whole trials, labelled by the instance covering most of each;
- :mod:`._e2e_eval`: :func:`evaluate_end_to_end`, the cross-validation loop;
- :mod:`._e2e_models`: one fold's models (windows path, monitor replay,
  routing);
- :mod:`._e2e_threshold`: the per-fold ``threshold="recall"``;
- :mod:`._e2e_summary`: the summary, per-fold and per-gesture figures;
- :mod:`._e2e_format`: :func:`format_end_to_end`, the report as text.

The ``sksiam end-to-end`` command is in :mod:`sksiam.cli` (its options) and
:mod:`._cli` (what it runs).
"""

from ._e2e_eval import evaluate_end_to_end
from ._e2e_format import format_end_to_end
from ._streams import stream_windows

__all__ = ["evaluate_end_to_end", "format_end_to_end", "stream_windows"]
