"""Print the environment for bug reports, as ``sklearn.show_versions`` does.

Imports happen inside the functions, so that ``import sksiam`` stays light.
"""

import platform
import sys

__all__ = ["show_versions"]

# Distribution names (for importlib.metadata), in print order; the label is
# the import name where it differs.
_DEPENDENCIES = [
    ("sksiam", "sksiam"),
    ("scikit-learn", "sklearn"),
    ("skorch", "skorch"),
    ("torch", "torch"),
    ("numpy", "numpy"),
    ("scipy", "scipy"),
    ("pandas", "pandas"),
    ("joblib", "joblib"),
    ("threadpoolctl", "threadpoolctl"),
    ("pip", "pip"),
    ("setuptools", "setuptools"),
    ("matplotlib", "matplotlib"),
    ("tqdm", "tqdm"),
]


def _get_sys_info():
    return {
        "python": sys.version.replace("\n", " "),
        "executable": sys.executable,
        "machine": platform.platform(),
    }


def _get_deps_info():
    from importlib.metadata import PackageNotFoundError, version

    from . import __version__

    info = {}
    for dist, label in _DEPENDENCIES:
        if dist == "sksiam":
            # The running code's version, even from a checkout not installed.
            info[label] = __version__
            continue
        try:
            info[label] = version(dist)
        except PackageNotFoundError:
            info[label] = None
    return info


def _get_torch_info():
    import torch

    cuda = torch.cuda.is_available()
    info = {
        "CUDA available": cuda,
        "CUDA (built with)": torch.version.cuda,
        "cuDNN": torch.backends.cudnn.version() if cuda else None,
        "devices": (
            ", ".join(
                torch.cuda.get_device_name(i) for i in range(torch.cuda.device_count())
            )
            if cuda
            else "cpu only"
        ),
        "threads": torch.get_num_threads(),
        "deterministic algorithms": torch.are_deterministic_algorithms_enabled(),
    }
    return info


def _get_threadpool_info():
    # Load the libraries whose thread pools matter before asking for them.
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    import sklearn  # noqa: F401
    import torch  # noqa: F401
    from threadpoolctl import threadpool_info

    return threadpool_info()


def _openmp_enabled():
    from sklearn.utils._openmp_helpers import _openmp_parallelism_enabled

    return _openmp_parallelism_enabled()


def show_versions():
    """Print the versions of Python, sksiam and its dependencies, and the machine.

    Paste its output into a bug report. Like :func:`sklearn.show_versions`, it
    prints the system, the package versions (from the installed packages'
    metadata; ``None`` for one not installed), whether scikit-learn was built
    with OpenMP and the native thread pools (threadpoolctl), plus what matters
    for the networks: torch's CUDA availability, devices, cuDNN version,
    thread count and whether deterministic algorithms are on. The command
    line ``sksiam show-versions`` prints the same.

    Examples
    --------
    >>> import sksiam
    >>> sksiam.show_versions()  # doctest: +ELLIPSIS
    <BLANKLINE>
    System:
    ...
    Python dependencies:
           sksiam: ...
    """
    print("\nSystem:")
    for key, value in _get_sys_info().items():
        print(f"{key:>10}: {value}")

    print("\nPython dependencies:")
    for key, value in _get_deps_info().items():
        print(f"{key:>13}: {value}")

    print("\nPyTorch:")
    for key, value in _get_torch_info().items():
        print(f"{key:>24}: {value}")

    print(f"\nBuilt with OpenMP: {_openmp_enabled()}")

    pools = _get_threadpool_info()
    if pools:
        print("\nthreadpoolctl info:")
        for i, pool in enumerate(pools):
            if i:
                print()
            for key, value in pool.items():
                print(f"{key:>15}: {value}")
