"""The paper's evaluation (Table I), leak-free, side by side with the paper.

:func:`reproduce` runs it from a JIGSAWS folder (``sksiam reproduce`` on the
command line): every setup x detector x Leave-One-SuperTrial-Out fold with a
fresh model per fold, trivial and simple baselines in the same folds, an
optional carry-over audit of the original code's protocol, then
``results.csv``, a summary laid out like Table I and a report.

The names are imported on first use, so that ``sksiam --help`` does not pay
for importing torch.
"""

import importlib

_LAZY = {
    "BASELINES": "._constants",
    "CV_NAMES": "._constants",
    "LEADERBOARD_DETECTORS": "._constants",
    "LEADERBOARD_SETUPS": "._constants",
    "NETWORKS": "._constants",
    "PROFILES": "._profiles",
    "PROTOCOLS": "._constants",
    "Profile": "._profiles",
    "RESULT_COLUMNS": "._constants",
    "SETUP_NAMES": "._constants",
    "TABLE1_GESTURES": "._constants",
    "error_mode_scores": "._leaderboard",
    "evaluate_end_to_end": "._end_to_end",
    "benchmark": "._leaderboard",
    "format_end_to_end": "._end_to_end",
    "format_leaderboard": "._leaderboard",
    "format_summary": "._table",
    "load_paper_table": "._table",
    "make_detector": "._profiles",
    "make_detector_pipeline": "._profiles",
    "preprocessing_steps": "._profiles",
    "split_side_steps": "._profiles",
    "DETECTORS": "._constants",
    "reproduce": "._report",
    "run_demo": "._report",
    "plot_f1_vs_error_rate": "._figures",
    "plot_kl_matrix": "._figures",
    "plot_setup_comparison": "._figures",
    "run_experiments": "._runner",
    "run_leaderboard": "._leaderboard",
    "stream_windows": "._end_to_end",
    "summarize_leaderboard": "._leaderboard",
    "summarize_results": "._table",
    "write_figures": "._figures",
    "write_leaderboard_figures": "._leaderboard",
}

__all__ = sorted(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
