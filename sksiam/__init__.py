"""sksiam: runtime detection of executional errors in robot-assisted surgery.

A scikit-learn compatible implementation (and extension) of Li, Hutchinson &
Alemzadeh, "Runtime Detection of Executional Errors in Robot-Assisted Surgery"
(ICRA 2022).
"""

__version__ = "0.1.0.dev0"

from ._show_versions import show_versions  # noqa: E402

__all__ = ["__version__", "show_versions"]
