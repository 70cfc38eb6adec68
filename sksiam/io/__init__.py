"""Safe model files: save and load estimators as data, without pickle.

``joblib.dump`` / ``pickle`` files run code when they are loaded: load them
only from sources you trust. :func:`save` writes an estimator's structure,
parameters and fitted attributes as JSON and arrays, and its network weights
as tensors; :func:`load` rebuilds it from an allow-list of classes, so that a
file from a stranger can fail to load but cannot run code.
"""

# The modules, by job: _allowlist (the classes a file may name), _writer and
# _reader (one encoder per type, one decoder per entry kind), _networks
# (networks rebuilt from parameters), _sklearn_private (scikit-learn's private
# tree classes, the versions they are supported for, their consistency
# checks), _archive (the zip file and its entries), _versions (the versions a
# file records), _errors, and _api (the public functions).

from ._api import load, read_manifest, save
from ._errors import ModelFileError, ModelVersionWarning

__all__ = ["ModelFileError", "ModelVersionWarning", "load", "read_manifest", "save"]
