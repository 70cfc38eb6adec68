"""Safe model files: save and load estimators as data, without pickle.

``joblib.dump`` / ``pickle`` files run code when they are loaded: load them
only from sources you trust. :func:`save` writes an estimator's structure,
parameters and fitted attributes as JSON and arrays, and its network weights
as tensors; :func:`load` rebuilds it from an allow-list of classes, so that a
file from a stranger can fail to load but cannot run code.
"""

from ._safe import ModelFileError, ModelVersionWarning, load, read_manifest, save

__all__ = ["ModelFileError", "ModelVersionWarning", "load", "read_manifest", "save"]
