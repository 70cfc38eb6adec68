"""The public functions of sksiam.io: save, load, read_manifest."""

import os
import warnings
from numbers import Integral
from pathlib import Path

from sklearn.utils._param_validation import HasMethods, Interval, validate_params

from . import _archive
from ._allowlist import class_path, reverse_allow_list
from ._errors import ModelFileError, ModelVersionWarning
from ._reader import Reader
from ._versions import check_versions, versions
from ._writer import Writer

__all__ = ["load", "read_manifest", "save"]


@validate_params(
    {"estimator": [HasMethods(["get_params"])], "path": [str, os.PathLike]},
    prefer_skip_nested_validation=True,
)
def save(estimator, path):
    """Save an estimator to a safe model file: data only, no pickle.

    The file holds the estimator's structure and parameters as JSON (each
    class named from an allow-list of the classes sksiam ships or composes),
    its fitted attributes as JSON values and ``.npy`` arrays, and network
    weights as tensors; plus the versions of sksiam, scikit-learn, skorch,
    torch and numpy that wrote it. :func:`load` rebuilds it without
    unpickling anything, so a file from a stranger can fail to load but
    cannot run code.

    Parameters
    ----------
    estimator : estimator
        A (fitted or not) sksiam estimator or pipeline: the transformers,
        :class:`~sksiam.classification.WindowClassifier` (with
        ``LogisticRegression``, ``HistGradientBoostingClassifier``,
        ``RandomForestClassifier``, ``DecisionTreeClassifier``,
        ``DummyClassifier`` or a ``Pipeline`` of ``StandardScaler`` and
        those), :class:`~sksiam.classification.TrivialWindowClassifier`,
        :class:`~sksiam.classification.CNNClassifier`,
        :class:`~sksiam.classification.LSTMClassifier`,
        :class:`~sksiam.classification.SiameseVotingClassifier` (with the
        ``"cnn"`` or ``"lstm"`` encoder), :class:`~sksiam.compose.GestureRouter`
        and :class:`~sklearn.pipeline.Pipeline` of them.
    path : str or path-like
        Where to write (replaced if it exists). The file is a zip archive;
        ``.skm`` is a fine suffix.

    Returns
    -------
    path : pathlib.Path
        The path written.

    Raises
    ------
    TypeError
        If the estimator holds something that cannot be stored as data (a
        class outside the allow-list, a custom function or torch module, an
        arbitrary Python object); the message names where it is.
    RuntimeError
        If it holds scikit-learn's private tree classes (a fitted decision
        tree, forest or ``HistGradientBoostingClassifier``) and this
        scikit-learn is outside the versions the format supports (see Notes).
    OSError
        If `path` cannot be written (its folder does not exist, no
        permission); the message names `path`.

    See Also
    --------
    load : Read the file back.
    joblib.dump : Stores anything, but its files run code when loaded.

    Notes
    -----
    Stored with a skorch network: its weights, its optimizer state (so that a
    ``warm_start`` refit continues as it would have) and its training
    history. Not stored: torch's or numpy's global random state. A network
    trained on a GPU is stored from a CPU copy of its weights.

    Fitted tree models are stored through scikit-learn's private classes
    (``Tree``, ``_BinMapper``, ``TreePredictor``, the losses and links),
    whose layout may change in any scikit-learn release: the format supports
    them for the scikit-learn versions it is tested with (1.9 today; see
    :ref:`model_files`), and refuses them elsewhere (other models are not
    affected).

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import WindowClassifier
    >>> from sksiam.io import load, save
    >>> rng = np.random.RandomState(0)
    >>> X = [rng.normal(size=(3, 2, 5)) + i % 2 for i in range(20)]
    >>> y = np.arange(20) % 2
    >>> clf = WindowClassifier().fit(X, y)
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "model.skm"
    >>> _ = save(clf, path)
    >>> bool((load(path).predict_proba(X) == clf.predict_proba(X)).all())
    True
    """
    writer = Writer()
    root = writer.encode(estimator, type(estimator).__name__)
    manifest = {
        "format": _archive.FORMAT,
        "format_version": _archive.FORMAT_VERSION,
        "versions": versions(),
        "estimator": reverse_allow_list()["estimator"].get(
            id(type(estimator)), class_path(type(estimator))
        ),
        "root": root,
    }
    path = Path(os.fspath(path))
    _archive.write(path, manifest, writer.arrays)
    return path


@validate_params({"path": [str, os.PathLike]}, prefer_skip_nested_validation=True)
def read_manifest(path):
    """Read the description of a model file without building the estimator.

    Parameters
    ----------
    path : str or path-like
        A file written by :func:`save`.

    Returns
    -------
    info : dict
        ``"format"``, ``"format_version"``, ``"versions"`` (the versions of
        sksiam, scikit-learn, skorch, torch, numpy, scipy and Python that
        wrote it) and ``"estimator"`` (the class path of the saved object).

    Raises
    ------
    ModelFileError
        If `path` is not a sksiam model file.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from sksiam.io import read_manifest, save
    >>> from sksiam.transformations import SlidingWindows
    >>> path = save(SlidingWindows(30, 20), pathlib.Path(tempfile.mkdtemp()) / "w.skm")
    >>> info = read_manifest(path)
    >>> info["estimator"]
    'sksiam.transformations.SlidingWindows'
    >>> sorted(info["versions"])
    ['numpy', 'python', 'scikit-learn', 'scipy', 'skorch', 'sksiam', 'torch']
    """
    with _archive.open_model_file(Path(os.fspath(path))) as (_, manifest):
        return {
            k: manifest.get(k)
            for k in ("format", "format_version", "versions", "estimator")
        }


@validate_params(
    {
        "path": [str, os.PathLike],
        "max_bytes": [Interval(Integral, 0, None, closed="left"), None],
    },
    prefer_skip_nested_validation=True,
)
def load(path, *, max_bytes=None):
    """Load an estimator saved by :func:`save`, without unpickling anything.

    Every class the file names must be on sksiam.io's allow-list; arrays are
    read with ``allow_pickle=False``; networks are rebuilt from the
    estimator's parameters and their weights loaded with
    ``load_state_dict(strict=True)``. Loading does not change torch's or
    numpy's global random state. A parameter that this sksiam added after
    the file was written takes its default (which keeps the earlier
    behaviour), with a :class:`ModelVersionWarning`. Memory stays close to
    the file's size: an
    entry that would inflate more than 100x (a decompression bomb) is
    refused before it is read, and every array's header is checked against
    its data before memory is allocated for it.

    Parameters
    ----------
    path : str or path-like
        A file written by :func:`save`.
    max_bytes : int, default=None
        Refuse a file whose entries hold more than this many bytes in all
        (uncompressed), before reading any of them; None sets no limit
        beyond the inflation check.

    Returns
    -------
    estimator : estimator
        The estimator, fitted as it was saved. A network saved on a GPU is
        loaded on the CPU when CUDA is not available (with a warning); its
        ``device`` parameter is left as it was.

    Raises
    ------
    ModelFileError
        If the file is not a sksiam model file or is damaged (truncated,
        altered bytes, an entry that does not decompress), was written by
        another sksiam major.minor version, names a class outside the
        allow-list, holds pickled data, lacks an entry it refers to, does not
        fit the rebuilt estimator, holds scikit-learn's private tree classes
        and this scikit-learn is not a supported one (see :func:`save`), or is
        larger than `max_bytes` or an entry would inflate more than 100x. The
        message names the file. Nothing from the file runs.

    Warns
    -----
    ModelVersionWarning
        When scikit-learn, skorch, torch, numpy or sksiam's patch level differ
        from those that wrote the file, or parameters added since take their
        defaults.

    See Also
    --------
    save : Write a model file.
    read_manifest : Versions and class of a file, without loading it.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> from sksiam.classification import TrivialWindowClassifier
    >>> from sksiam.io import load, save
    >>> X = [np.zeros((3, 2, 5)), np.zeros((1, 2, 5))]
    >>> clf = TrivialWindowClassifier().fit(X, [1, 0])
    >>> path = save(clf, pathlib.Path(tempfile.mkdtemp()) / "trivial.skm")
    >>> load(path).class_prior_
    array([0.25, 0.75])
    """
    path = Path(os.fspath(path))
    with _archive.open_model_file(path, max_bytes) as (archive, manifest):
        # The warning points at load's caller, above validate_params' wrapper.
        check_versions(manifest, path, stacklevel=3)
        if "root" not in manifest:
            raise ModelFileError(f"{path}: the manifest has no 'root' entry.")
        reader = Reader(archive, path)
        try:
            estimator = reader.decode(manifest["root"], "root")
        except RecursionError:
            raise ModelFileError(f"{path}: the manifest is nested too deeply") from None
        if isinstance(estimator, type) or not hasattr(estimator, "get_params"):
            raise ModelFileError(
                f"{path}: the root entry is "
                + (
                    f"the class {estimator.__name__}"
                    if isinstance(estimator, type)
                    else f"a {type(estimator).__name__}"
                )
                + ", not an estimator"
            )
    if reader.defaulted:
        added = "; ".join(
            f"{name}: {', '.join(sorted(params))}"
            for name, params in sorted(reader.defaulted.items())
        )
        warnings.warn(
            f"{path} does not set parameters that this sksiam added after the file "
            f"was written ({added}); they take their defaults, which keep the "
            "earlier behaviour.",
            ModelVersionWarning,
            stacklevel=3,
        )
    return estimator
