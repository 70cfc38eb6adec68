"""Names shared by the runner, the tables and the command line (no heavy imports).

The command line builds its argument choices from these names without importing
torch, so ``sksiam --help`` stays fast.
"""

#: The paper's four context setups, in Table I's order (the keys of
#: :data:`sksiam.compose.SETUPS`).
SETUP_NAMES = ("GSTS", "GST*", "G*TS", "G*T*")

#: The paper's four detectors.
NETWORKS = ("cnn", "lstm", "siamese-cnn", "siamese-lstm")

#: Detectors that any network must beat, scored in the same folds.
BASELINES = ("all-erroneous", "majority", "hgb-summary", "logreg-summary")

#: Detectors beyond the paper: ``context`` (gradient boosting on the causal
#: context alone: position in the gesture, task and gesture),
#: ``context-skill`` (the same with the operator's skill level),
#: ``stats-context`` (gradient boosting on rich window statistics and the
#: context), ``recommended`` (a soft vote of gradient boosting on the rich
#: statistics with the skill context and on that context alone; see the
#: docs), ``hgb-rich`` (``stats-context`` plus running aggregates over the
#: instance so far), ``resnet`` and ``inceptiontime`` (modern time-series networks),
#: ``rocket`` (sktime's MiniRocket features and the context, logistic
#: regression), ``vote`` (soft vote of ``context``, ``logreg-summary`` and a
#: CNN that reads the context through its head) and ``stack`` (``context``,
#: ``hgb-summary`` and ``logreg-summary`` stacked by logistic regression on
#: inner leave-one-supertrial-out predictions).
DETECTORS = (
    "context",
    "context-skill",
    "stats-context",
    "hgb-rich",
    "resnet",
    "inceptiontime",
    "rocket",
    "vote",
    "stack",
    "recommended",
)

#: ``leak-free``: a fresh model per fold; ``carry-over``: the original code's
#: protocol, one model per (setup, network) trained on fold after fold (audit).
PROTOCOLS = ("leak-free", "carry-over")

#: The gestures of Table I (G5, G8 and G9 are left out there).
TABLE1_GESTURES = ("G1", "G2", "G3", "G4", "G6")

#: Detectors of ``sksiam benchmark`` (the leaderboard), by default: every one
#: but two ablations, ``hgb-rich`` (gradient boosting on three times the
#: features of ``stats-context``, a quarter of the run's time, for a lower
#: instance AUC) and ``stats-context`` (``recommended`` without its skill
#: level and context-only vote, a third of the run's time); ``--detectors``
#: adds them.
LEADERBOARD_DETECTORS = (
    "all-erroneous",
    "hgb-summary",
    "logreg-summary",
    "cnn",
    "lstm",
    "siamese-cnn",
    "siamese-lstm",
    "resnet",
    "inceptiontime",
    "rocket",
    "context",
    "context-skill",
    "vote",
    "stack",
    "recommended",
)

#: Setups of the leaderboard, by default: one model per task, one for both.
LEADERBOARD_SETUPS = ("GST*", "G*T*")

#: Cross-validation schemes of the leaderboard: Leave-One-SuperTrial-Out and
#: Leave-One-User-Out.
CV_NAMES = ("loso", "louo")

#: Profiles of hyper-parameters (see :data:`sksiam.experiments.PROFILES`).
PROFILE_NAMES = ("quick", "paper", "leaderboard", "demo")

#: Columns of ``results.csv``, in order: one row per setup, task, network,
#: gesture, fold and protocol.
RESULT_COLUMNS = (
    "setup",
    "task",
    "network",
    "gesture",
    "fold",
    "protocol",
    "window_f1",
    "window_precision",
    "window_recall",
    "window_roc_auc",
    "window_balanced_accuracy",
    "window_mcc",
    "instance_f1",
    "instance_precision",
    "instance_recall",
    "instance_roc_auc",
    "instance_balanced_accuracy",
    "instance_mcc",
    "n_windows",
    "n_instances",
    "n_erroneous_instances",
    "error_pct",
    "train_n_windows",
    "train_error_pct",
    "window_tp",
    "window_fp",
    "window_fn",
    "window_tn",
    "seconds",
)

#: The pooled rows of ``results.csv``: all tasks (``task``) or all gestures
#: (``gesture``) of the test fold together.
ALL_TASKS = "both"
ALL_GESTURES = "all"


def setup_slug(setup):
    """File-name form of a setup name: ``*`` becomes ``x`` (``GST*`` -> ``GSTx``).

    Examples
    --------
    >>> from sksiam.experiments._constants import setup_slug
    >>> setup_slug("G*T*")
    'GxTx'
    """
    return setup.replace("*", "x")
