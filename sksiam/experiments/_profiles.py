"""Hyper-parameter profiles of the Table I runner and the detectors they build."""

from dataclasses import dataclass, field
from numbers import Integral
from types import MappingProxyType

from sklearn.base import clone
from sklearn.compose import ColumnTransformer
from sklearn.ensemble import HistGradientBoostingClassifier, VotingClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils._param_validation import Interval, StrOptions, validate_params

from ..classification import (
    CNNClassifier,
    InceptionTimeClassifier,
    LSTMClassifier,
    ResNetClassifier,
    SiameseVotingClassifier,
    TrivialWindowClassifier,
    WindowClassifier,
)
from ..compose import WindowStackingClassifier, WindowVotingClassifier
from ..datasets._jigsaws import _SKILLS, TASKS
from ..transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    InstanceHistory,
    RocketFeatures,
    SlidingWindows,
    WindowContext,
    WindowStatistics,
)
from ._constants import BASELINES, DETECTORS, NETWORKS, PROFILE_NAMES, SETUP_NAMES

__all__ = [
    "PROFILES",
    "Profile",
    "make_detector",
    "make_detector_pipeline",
    "preprocessing_steps",
    "split_side_steps",
]

# The paper's search space (Section IV-B: learning rate of Adam, batch size and
# epochs tuned by nested cross-validation; the values as the classifiers'
# docstrings give them).
_PAPER_GRID = {
    "lr": [1e-5, 1e-4, 1e-3, 1e-2],
    "batch_size": [10, 16, 32],
    "max_epochs": [2, 4],
}


@dataclass(frozen=True)
class Profile:
    """A named set of detector hyper-parameters and tuning grids.

    Parameters
    ----------
    name : str
        Profile name.
    description : str
        One line saying what it is for, shown in the report.
    detectors : dict
        Detector name -> keyword arguments of its estimator (see
        :func:`make_detector`); names not listed use the estimator defaults.
    grids : dict
        Detector name -> ``GridSearchCV`` parameter grid over the detector's
        parameters, used with ``tune=True``; a detector without a grid is
        never tuned.
    preprocessing : dict
        Keyword arguments of the stateless steps: ``{"downsample": {...},
        "windows": {...}}`` for :class:`~sksiam.transformations.Downsample`
        and :class:`~sksiam.transformations.SlidingWindows`; empty uses
        their defaults (the paper's factor 2, windows of 30 samples, stride
        20).
    threshold_tuning : dict
        Detector name -> ``"inner"`` (the leaderboard tunes its decision
        threshold on window F1 by an inner split of the training rows) or
        ``"none"`` (no tuned threshold: the inner folds multiply the cost);
        names not listed are tuned.
    inner_folds : int, default=None
        Inner folds of that threshold tuning: None holds one training
        supertrial (LOSO) or surgeon (LOUO) out at a time; an int splits
        them into that many groups (``GroupKFold``): fewer fits.

    Examples
    --------
    >>> from sksiam.experiments import PROFILES
    >>> PROFILES["paper"].detectors["cnn"]["max_epochs"]
    4
    """

    name: str
    description: str
    detectors: dict = field(default_factory=dict)
    grids: dict = field(default_factory=dict)
    preprocessing: dict = field(default_factory=dict)
    threshold_tuning: dict = field(default_factory=dict)
    inner_folds: int | None = None


# Networks get no tuned threshold in the leaderboard: the inner folds would
# multiply their training cost.
_UNTUNED = (*NETWORKS, "resnet", "inceptiontime")

_BASELINE_PARAMS = {
    "hgb-summary": {"max_iter": 100, "learning_rate": 0.1},
    "logreg-summary": {"C": 1.0},
}

PROFILES = MappingProxyType(
    {
        "paper": Profile(
            "paper",
            "The paper's architecture sizes (the classifiers' defaults) and "
            "hyper-parameters: Adam, lr 1e-3, batch 32, 4 epochs; Siamese "
            "networks vote against every normal training window.",
            detectors={
                "cnn": {"lr": 1e-3, "batch_size": 32, "max_epochs": 4},
                "lstm": {"lr": 1e-3, "batch_size": 32, "max_epochs": 4},
                "siamese-cnn": {
                    "n_pairs": 2000,
                    "lr": 1e-3,
                    "batch_size": 32,
                    "max_epochs": 4,
                    "max_references": None,
                },
                "siamese-lstm": {
                    "n_pairs": 2000,
                    "lr": 1e-3,
                    "batch_size": 32,
                    "max_epochs": 4,
                    "max_references": None,
                },
                **_BASELINE_PARAMS,
            },
            grids=dict.fromkeys(NETWORKS, _PAPER_GRID),
            threshold_tuning=dict.fromkeys(_UNTUNED, "none"),
        ),
        "quick": Profile(
            "quick",
            "The whole table in minutes on a laptop CPU: the paper's CNN and "
            "epochs, LSTMs with smaller hidden sizes (128, 64, 32), Siamese "
            "training pairs per epoch in proportion to the training windows "
            "(1x for the CNN encoder, 0.5x for the LSTM encoder), Siamese votes "
            "against at most 500 (CNN) or 200 (LSTM) normal training windows "
            "drawn at random.",
            detectors={
                "cnn": {"lr": 1e-3, "batch_size": 32, "max_epochs": 4},
                "lstm": {
                    "hidden_sizes": (128, 64, 32),
                    "head_hidden": (256, 16),
                    "lr": 1e-3,
                    "batch_size": 32,
                    "max_epochs": 4,
                },
                # A float: pairs per epoch as a multiple of the training windows,
                # so that GSTS's ten small models cost what G*T*'s one does.
                "siamese-cnn": {
                    "n_pairs": 1.0,
                    "lr": 1e-3,
                    "batch_size": 32,
                    "max_epochs": 4,
                    "max_references": 500,
                },
                "siamese-lstm": {
                    "hidden_sizes": (128, 64, 32),
                    "n_pairs": 0.5,
                    "lr": 1e-3,
                    "batch_size": 32,
                    "max_epochs": 4,
                    "max_references": 200,
                },
                "hgb-summary": {"max_iter": 50, "learning_rate": 0.1},
                "logreg-summary": {"C": 1.0},
                "rocket": {"C": 0.01},
            },
            grids=dict.fromkeys(NETWORKS, {"lr": [1e-3, 1e-2]}),
            threshold_tuning=dict.fromkeys(_UNTUNED, "none"),
        ),
        "leaderboard": Profile(
            "leaderboard",
            "The leaderboard's quick profile: every detector under LOSO and "
            "LOUO in under 20 minutes on 2 CPU cores. Halved networks (CNN "
            "channels 32, 64; LSTM hidden sizes 64, 32) trained 2 epochs at "
            "learning rate 2e-3, Siamese pairs 0.5x (CNN) or 0.25x (LSTM) the "
            "training windows voting against at most 200 or 100 references, "
            "2,000 MiniRocket kernels; the gradient-boosting detectors as in "
            "quick; thresholds tuned over 3 inner folds of the training "
            "supertrials or surgeons.",
            detectors={
                "cnn": {
                    "conv_channels": (32, 64),
                    "lr": 2e-3,
                    "batch_size": 32,
                    "max_epochs": 2,
                },
                "lstm": {
                    "hidden_sizes": (64, 32),
                    "head_hidden": (64, 16),
                    "lr": 2e-3,
                    "batch_size": 32,
                    "max_epochs": 2,
                },
                "siamese-cnn": {
                    "conv_channels": (32, 64),
                    "n_pairs": 0.5,
                    "lr": 2e-3,
                    "batch_size": 32,
                    "max_epochs": 2,
                    "max_references": 200,
                },
                "siamese-lstm": {
                    "hidden_sizes": (64, 32),
                    "n_pairs": 0.25,
                    "lr": 2e-3,
                    "batch_size": 32,
                    "max_epochs": 2,
                    "max_references": 100,
                },
                "resnet": {
                    "conv_channels": (16, 32, 32),
                    "lr": 2e-3,
                    "max_epochs": 2,
                },
                "inceptiontime": {
                    "n_filters": 8,
                    "depth": 3,
                    "lr": 2e-3,
                    "max_epochs": 2,
                },
                "hgb-summary": {"max_iter": 50, "learning_rate": 0.1},
                "logreg-summary": {"C": 1.0},
                "rocket": {"rocket": {"num_kernels": 2000}, "C": 0.01},
            },
            grids=dict.fromkeys(NETWORKS, {"lr": [1e-3, 1e-2]}),
            threshold_tuning=dict.fromkeys(
                (*_UNTUNED, "hgb-rich", "vote", "stack"), "none"
            ),
            inner_folds=3,
        ),
        "demo": Profile(
            "demo",
            "Tiny networks for the synthetic-data demo and the tests (seconds "
            "per fold).",
            detectors={
                "cnn": {
                    "conv_channels": (8, 16),
                    "head_hidden": (16,),
                    "lr": 1e-2,
                    "max_epochs": 3,
                },
                "lstm": {
                    "hidden_sizes": (8,),
                    "head_hidden": (16,),
                    "head_dropout": 0.0,
                    "lr": 1e-2,
                    "max_epochs": 3,
                },
                "siamese-cnn": {
                    "conv_channels": (8, 16),
                    "head_hidden": (16,),
                    "n_pairs": 256,
                    "lr": 1e-2,
                    "max_epochs": 3,
                    "max_references": 50,
                },
                "siamese-lstm": {
                    "hidden_sizes": (8,),
                    "head_hidden": (16,),
                    "n_pairs": 256,
                    "lr": 1e-2,
                    "max_epochs": 3,
                    "max_references": 50,
                },
                "hgb-summary": {"max_iter": 20, "learning_rate": 0.1},
                "logreg-summary": {"C": 1.0},
                "rocket": {"rocket": {"num_kernels": 84}, "C": 0.01},
            },
            grids=dict.fromkeys(NETWORKS, {"lr": [1e-3, 1e-2]}),
            threshold_tuning=dict.fromkeys(_UNTUNED, "none"),
        ),
    }
)


def _side_detector(steps, params, random_state):
    """Side-feature steps, then gradient boosting on the side features alone.

    scikit-learn's default hyper-parameters (100 trees, learning rate 0.1),
    chosen before any result was seen, unless a profile sets others.
    """
    hgb = HistGradientBoostingClassifier(**params, random_state=random_state)
    return make_pipeline(*steps, WindowClassifier(hgb, features=None))


def _context():
    """The causal context every side-feature detector reads: position, task, gesture."""
    return WindowContext(indicators=("task", "gesture"))


#: The context of ``context-skill`` and ``recommended``: the task, the gesture
#: and the operator's skill level (JIGSAWS' self-proclaimed N/I/E, known to
#: the caller before the trial), with fixed categories so that the context
#: columns are the last ones, however many values a training fold holds.
_SKILL_CATEGORIES = {
    "task": sorted(TASKS),
    "gesture": [f"G{i}" for i in range(1, 16)],
    "skill": sorted(_SKILLS),
}


def _skill_context():
    return WindowContext(
        indicators=tuple(_SKILL_CATEGORIES), categories=_SKILL_CATEGORIES
    )


def _recommended(params, random_state):
    """Soft vote of gradient boosting on every side feature and on the context alone.

    The context-only member (position, task, gesture, skill: the last columns
    of the side features) is a smooth prior that the many-feature model
    alone does not learn.
    """
    n_context = 1 + sum(len(v) for v in _SKILL_CATEGORIES.values())
    context_only = ColumnTransformer(
        [("context", "passthrough", list(range(-n_context, 0)))]
    )
    vote = VotingClassifier(
        [
            (
                "kinematics",
                HistGradientBoostingClassifier(**params, random_state=random_state),
            ),
            (
                "context",
                make_pipeline(
                    context_only,
                    HistGradientBoostingClassifier(**params, random_state=random_state),
                ),
            ),
        ],
        voting="soft",
    )
    steps = [WindowStatistics(), _skill_context()]
    return make_pipeline(*steps, WindowClassifier(vote, features=None))


def _build(name, params, random_state, device):
    """The estimator of detector `name` with `params`, unseeded parameters set."""
    params = dict(params)
    neural = {"device": device, "random_state": random_state}
    if name == "cnn":
        return CNNClassifier(**params, **neural)
    if name == "lstm":
        return LSTMClassifier(**params, **neural)
    if name == "resnet":
        return ResNetClassifier(**params, **neural)
    if name == "inceptiontime":
        return InceptionTimeClassifier(**params, **neural)
    if name in ("siamese-cnn", "siamese-lstm"):
        return SiameseVotingClassifier(name.split("-")[1], **params, **neural)
    if name == "all-erroneous":
        return TrivialWindowClassifier("all_erroneous", **params)
    if name == "majority":
        return TrivialWindowClassifier("majority", **params)
    if name == "hgb-summary":
        return WindowClassifier(
            HistGradientBoostingClassifier(**params, random_state=random_state),
            features="summary",
        )
    if name == "logreg-summary":
        return WindowClassifier(
            make_pipeline(
                StandardScaler(), LogisticRegression(max_iter=1000, **params)
            ),
            features="summary",
        )
    context = _context()
    if name == "context":
        return _side_detector([context], params, random_state)
    if name == "context-skill":
        return _side_detector([_skill_context()], params, random_state)
    if name == "stats-context":
        return _side_detector([WindowStatistics(), context], params, random_state)
    if name == "recommended":
        return _recommended(params, random_state)
    if name == "hgb-rich":
        steps = [WindowStatistics(), InstanceHistory(), context]
        return _side_detector(steps, params, random_state)
    if name == "rocket":
        rocket = RocketFeatures(**params.pop("rocket", {}), random_state=random_state)
        linear = make_pipeline(
            StandardScaler(), LogisticRegression(max_iter=1000, **params)
        )
        return make_pipeline(rocket, context, WindowClassifier(linear, features=None))
    raise ValueError(f"make_detector has no builder for the detector {name!r}.")


#: The members of the ensemble detectors: (member name, detector name, whether
#: the member reads the causal context through a WindowContext step first).
#: Cheap members (the context, the window summaries and the paper's CNN), so
#: that the ensembles fit in the leaderboard's time.
_MEMBERS = {
    "vote": (
        ("context", "context", False),
        ("logreg", "logreg-summary", False),
        ("cnn", "cnn", True),
    ),
    "stack": (
        ("context", "context", False),
        ("hgb", "hgb-summary", False),
        ("logreg", "logreg-summary", False),
    ),
}


def _build_ensemble(name, profile, random_state, device, **network_params):
    """``vote`` or ``stack``: members built as `profile` sets them.

    `network_params` (``warm_start``, ``max_epochs``) go to the members, as
    :func:`make_detector` gives them to a network.
    """
    members = []
    for member, detector, with_context in _MEMBERS[name]:
        est = make_detector(
            detector,
            profile,
            random_state=random_state,
            device=device,
            **network_params,
        )
        if with_context:
            est = make_pipeline(_context(), est)
        members.append((member, est))
    params = dict(profile.detectors.get(name, {}))
    if name == "vote":
        return WindowVotingClassifier(members, **params)
    return WindowStackingClassifier(members, **params)


#: Names that other commands used for a detector, and its name now.
_RENAMED = {"logreg": "logreg-summary"}

_PROFILE = [StrOptions(set(PROFILE_NAMES)), Profile]


def _check_name(name):
    valid = list(NETWORKS + BASELINES + DETECTORS)
    if name in _RENAMED:
        raise ValueError(
            f"Unknown detector {name!r}: it is called {_RENAMED[name]!r} now "
            f"(valid detectors: {valid})."
        )
    if name not in valid:
        raise ValueError(f"Unknown detector {name!r}; valid detectors: {valid}.")


@validate_params(
    {
        "name": [str],
        "profile": _PROFILE,
        "random_state": ["random_state"],
        "device": "no_validation",
        "warm_start": ["boolean"],
        "max_epochs": [Interval(Integral, 1, None, closed="left"), None],
    },
    prefer_skip_nested_validation=True,
)
def make_detector(
    name,
    profile="quick",
    *,
    random_state=0,
    device="cpu",
    warm_start=False,
    max_epochs=None,
):
    """Build a detector by name, as a profile sets it: the one detector factory.

    The Table I runner, the leaderboard, ``sksiam end-to-end`` and
    :func:`make_detector_pipeline` build their detectors here.

    Parameters
    ----------
    name : str
        One of ``"cnn"``, ``"lstm"``, ``"siamese-cnn"``, ``"siamese-lstm"``
        (the paper's networks), ``"all-erroneous"``, ``"majority"``
        (:class:`~sksiam.classification.TrivialWindowClassifier`),
        ``"hgb-summary"`` (gradient boosting) and ``"logreg-summary"``
        (standard-scaled logistic regression), both on
        :func:`~sksiam.classification.window_summary_features`, or one of
        :data:`~sksiam.experiments.DETECTORS` (``"context"``;
        ``"context-skill"``, the context with the operator's skill level;
        ``"stats-context"``, rich window statistics with the context;
        ``"recommended"``, a soft vote of gradient boosting on the rich
        statistics with the skill context and on that context alone;
        ``"hgb-rich"``, ``"resnet"``, ``"inceptiontime"``, ``"rocket"``, and
        the ensembles ``"vote"`` and ``"stack"``, whose members are built by
        this function with the same profile). The detectors that read the
        skill level need a ``skill`` column in X (``load_jigsaws`` has one)
        and, in a :class:`~sksiam.runtime.RuntimeMonitor`, the task and skill
        in its ``context``.
    profile : {"quick", "paper", "leaderboard", "demo"} or Profile, \
            default="quick"
        Hyper-parameters to use (see :data:`PROFILES`): ``"paper"`` the
        paper's sizes and epochs, ``"quick"`` the paper's CNN with smaller
        LSTMs and fewer Siamese pairs, ``"leaderboard"`` halved networks
        trained 2 epochs (``sksiam benchmark``'s default), ``"demo"`` tiny
        networks.
    random_state : int, RandomState instance or None, default=0
        Seed of the estimator (where it has one).
    device : str, default="cpu"
        Where the networks train.
    warm_start : bool, default=False
        Set ``warm_start`` on the networks (the carry-over audit only); the
        baselines have none and always refit from scratch.
    max_epochs : int, default=None
        Training epochs of a network, instead of the profile's; ignored by
        the detectors that do not train in epochs (the baselines and the
        gradient-boosting detectors).

    Returns
    -------
    estimator : window-protocol classifier
        Unfitted.

    Raises
    ------
    ValueError
        If `name` is not a detector name; a former name (``"logreg"``) is
        answered with the name it has now.

    Examples
    --------
    >>> from sksiam.experiments import make_detector
    >>> make_detector("cnn", "paper").get_params()["conv_channels"]
    (64, 128)
    >>> make_detector("lstm", "demo", max_epochs=1).max_epochs
    1
    >>> make_detector("all-erroneous").strategy
    'all_erroneous'
    >>> [name for name, _ in make_detector("stack").estimators]
    ['context', 'hgb', 'logreg']
    >>> vote = make_detector("recommended").steps[-1][1].estimator
    >>> [name for name, _ in vote.estimators]
    ['kinematics', 'context']
    >>> make_detector("logreg")
    Traceback (most recent call last):
    ...
    ValueError: Unknown detector 'logreg': it is called 'logreg-summary' now ...
    """
    _check_name(name)
    profile = get_profile(profile)
    if name in _MEMBERS:
        # The ensemble's own parameters name its members, not their networks'.
        return _build_ensemble(
            name,
            profile,
            random_state,
            device,
            warm_start=warm_start,
            max_epochs=max_epochs,
        )
    est = _build(name, profile.detectors.get(name, {}), random_state, device)
    params = est.get_params()
    if warm_start and "warm_start" in params:
        est.set_params(warm_start=True)
    if max_epochs is not None and "max_epochs" in params:
        est.set_params(max_epochs=max_epochs)
    return est


def reads_gesture(side_steps):
    """Whether side-feature steps use the window's gesture (an indicator of it).

    Such a detector needs the gesture of every window at runtime: from the
    caller, or predicted by a gesture classifier.
    """
    return any("gesture" in getattr(step, "indicators", ()) for step in side_steps)


def split_side_steps(detector):
    """Split a detector into its side-feature steps and its final estimator.

    A detector built as a Pipeline of side-feature steps (steps with a
    ``stream`` method, such as :class:`~sksiam.transformations.WindowContext`
    or :class:`~sksiam.compose.CrossFitScores`) followed by a classifier
    returns ``([steps...], classifier)``; any other detector returns
    ``([], detector)``.

    Parameters
    ----------
    detector : estimator
        An unfitted detector, e.g. from :func:`make_detector`.

    Returns
    -------
    side_steps : list of estimators
    final : estimator

    Examples
    --------
    >>> from sksiam.experiments import make_detector, split_side_steps
    >>> steps, final = split_side_steps(make_detector("context"))
    >>> [type(s).__name__ for s in steps], type(final).__name__
    (['WindowContext'], 'WindowClassifier')
    """
    if isinstance(detector, Pipeline) and all(
        hasattr(step, "stream") for _, step in detector.steps[:-1]
    ):
        return [step for _, step in detector.steps[:-1]], detector.steps[-1][1]
    return [], detector


@validate_params({"profile": _PROFILE}, prefer_skip_nested_validation=True)
def preprocessing_steps(profile="quick"):
    """The stateless steps before scaling, as `profile` sets them.

    Parameters
    ----------
    profile : {"quick", "paper", "leaderboard", "demo"} or Profile, default="quick"
        See :data:`PROFILES`.

    Returns
    -------
    steps : list of estimators
        EulerFeatures, Downsample and SlidingWindows.

    Examples
    --------
    >>> from sksiam.experiments import preprocessing_steps
    >>> [type(step).__name__ for step in preprocessing_steps()]
    ['EulerFeatures', 'Downsample', 'SlidingWindows']
    >>> preprocessing_steps()[2].get_params()["window"]
    30
    """
    pre = get_profile(profile).preprocessing
    return [
        EulerFeatures(**pre.get("euler", {})),
        Downsample(**pre.get("downsample", {})),
        SlidingWindows(**pre.get("windows", {})),
    ]


@validate_params(
    {
        "name": [str],
        "setup": [StrOptions(set(SETUP_NAMES)), None],
        "profile": _PROFILE,
        "random_state": ["random_state"],
        "device": "no_validation",
        "max_epochs": [Interval(Integral, 1, None, closed="left"), None],
    },
    prefer_skip_nested_validation=True,
)
def make_detector_pipeline(
    name="recommended",
    setup=None,
    profile="quick",
    *,
    random_state=0,
    device="cpu",
    max_epochs=None,
):
    """A whole unfitted detector that takes the rows of ``load_jigsaws`` as they are.

    ``EulerFeatures -> Downsample -> SlidingWindows -> ChannelStandardScaler``,
    then the detector's side-feature steps (see :func:`split_side_steps`),
    then a :class:`~sksiam.compose.GestureRouter` of its final estimator for
    `setup`. This is the form the Table I runner and the leaderboard fit in
    every fold, and the one :class:`~sksiam.runtime.RuntimeMonitor` streams.
    Also available as ``sksiam.make_detector``.

    Parameters
    ----------
    name : str, default="recommended"
        A detector name of :func:`make_detector`.
    setup : {"GSTS", "GST*", "G*TS", "G*T*"}, default=None
        The context setup (one model per gesture for ``"GST*"``). ``None``
        means ``"G*T*"`` for a detector whose side-feature steps give it the
        gesture as a feature (``"recommended"``, ``"context"``,
        ``"context-skill"``, ``"stats-context"``, ``"hgb-rich"``, and the
        ensembles ``"vote"`` and ``"stack"``, whose members do: one model
        that knows the gesture, as GST* does) and ``"GST*"`` otherwise.
    profile : str or Profile, default="quick"
        Hyper-parameters (see :data:`PROFILES`).
    random_state : int, default=0
        Seed of the detector.
    device : str, default="cpu"
        Where networks train.
    max_epochs : int, default=None
        Training epochs of a network detector (see :func:`make_detector`).

    Returns
    -------
    pipeline : Pipeline
        Unfitted.

    Examples
    --------
    >>> import sksiam
    >>> pipe = sksiam.make_detector("recommended")
    >>> [name for name, _ in pipe.steps][:4]
    ['eulerfeatures', 'downsample', 'slidingwindows', 'channelstandardscaler']
    >>> type(pipe.steps[-1][1]).__name__
    'GestureRouter'
    """
    from ..compose import SETUPS, GestureRouter

    side, final = split_side_steps(
        make_detector(
            name,
            profile,
            random_state=random_state,
            device=device,
            max_epochs=max_epochs,
        )
    )
    if setup is None:
        members = [
            v for v in final.get_params(deep=True).values() if hasattr(v, "indicators")
        ]
        setup = "G*T*" if reads_gesture(side) or reads_gesture(members) else "GST*"
    return make_pipeline(
        *preprocessing_steps(profile),
        ChannelStandardScaler(),
        *side,
        GestureRouter(final, by=SETUPS[setup]),
    )


def get_profile(profile):
    """Return the :class:`Profile` named `profile` (or `profile` itself)."""
    if isinstance(profile, Profile):
        return profile
    if profile not in PROFILES:
        raise ValueError(
            f"Unknown profile {profile!r}; valid profiles: {sorted(PROFILES)}."
        )
    return PROFILES[profile]


def clone_detector(estimator, random_state, device):
    """Clone a user-given detector, seeding it and placing it where it has those."""
    est = clone(estimator)
    params = est.get_params()
    update = {}
    if "random_state" in params:
        update["random_state"] = random_state
    if "device" in params:
        update["device"] = device
    return est.set_params(**update)
