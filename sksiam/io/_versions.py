"""The versions a model file records, and what a reader does with them."""

import re
import sys
import warnings

import numpy as np

from .. import __version__
from ._errors import ModelFileError, ModelVersionWarning


def versions():
    """The versions of sksiam and its dependencies, as a file records them."""
    import scipy
    import sklearn
    import skorch
    import torch

    return {
        "sksiam": __version__,
        "scikit-learn": sklearn.__version__,
        "skorch": skorch.__version__,
        "torch": torch.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "python": ".".join(map(str, sys.version_info[:3])),
    }


def major_minor(version):
    """``(major, minor)`` of a version string, or None."""
    m = re.match(r"(\d+)\.(\d+)", str(version))
    return (int(m[1]), int(m[2])) if m else None


def check_versions(manifest, path, stacklevel):
    """Refuse another sksiam major.minor; warn when other versions differ."""
    recorded = manifest.get("versions")
    if not isinstance(recorded, dict) or "sksiam" not in recorded:
        raise ModelFileError(f"{path}: the manifest does not say which sksiam wrote it")
    theirs = recorded["sksiam"]
    if major_minor(theirs) != major_minor(__version__):
        raise ModelFileError(
            f"{path} was written by sksiam {theirs}; this is sksiam {__version__}. "
            "sksiam.io only reads files of its own major.minor version (the "
            "estimators' parameters and fitted attributes change between them). "
            f"Load it with sksiam {theirs}, or refit the model."
        )
    here = versions()
    differ = [
        f"{name} {recorded.get(name)} (here {here[name]})"
        for name in ("sksiam", "scikit-learn", "skorch", "torch", "numpy")
        if recorded.get(name) != here[name]
    ]
    if differ:
        warnings.warn(
            f"{path} was written with other versions: {', '.join(differ)}. It loads, "
            "but predictions may differ slightly; refit to be sure.",
            ModelVersionWarning,
            stacklevel=stacklevel + 1,
        )
