"""sksiam: runtime detection of executional errors in robot-assisted surgery.

A scikit-learn compatible implementation (and extension) of Li, Hutchinson &
Alemzadeh, "Runtime Detection of Executional Errors in Robot-Assisted Surgery"
(ICRA 2022).
"""

__version__ = "0.1.0.dev0"

from ._show_versions import show_versions  # noqa: E402

__all__ = ["__version__", "make_detector", "show_versions"]


def __getattr__(name):
    # Imported on first use: the experiments subpackage pulls in torch.
    if name == "make_detector":
        from .experiments import make_detector_pipeline

        return make_detector_pipeline
    raise AttributeError(f"module 'sksiam' has no attribute {name!r}")
