"""Small torch helpers shared by the neural classifiers (devices, seeding, inference).

Private: used by :mod:`sksiam.classification._neural` and the Siamese
classifier. Nothing here changes global torch settings (threads, RNG state)
beyond the duration of a ``with`` block.
"""

from contextlib import contextmanager

import numpy as np
import torch
from sklearn.utils import check_random_state

__all__ = [
    "check_device",
    "eval_mode",
    "move_skorch_net",
    "run_batched",
    "seed_from_random_state",
    "seeded_torch",
]


def check_device(device, *, name="device"):
    """Return ``torch.device(device)``, failing clearly if it cannot be used here.

    Parameters
    ----------
    device : str or torch.device
        For example ``"cpu"``, ``"cuda"`` or ``"cuda:1"``.
    name : str, default="device"
        Parameter name used in error messages.

    Returns
    -------
    device : torch.device

    Examples
    --------
    >>> from sksiam.classification._torch_utils import check_device
    >>> check_device("cpu")
    device(type='cpu')
    """
    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError) as exc:
        raise ValueError(
            f"{name}={device!r} is not a torch device; use 'cpu', 'cuda' or "
            "'cuda:<index>'."
        ) from exc
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(
            f"{name}={device!r} asks for CUDA, but CUDA is not available on this "
            "machine (torch.cuda.is_available() is False); use device='cpu'."
        )
    if dev.type not in ("cpu", "cuda"):
        # mps, xpu, ...: torch's own errors come late and name no parameter.
        checks = [
            getattr(getattr(where, dev.type, None), "is_available", None)
            for where in (torch.backends, torch)  # torch.backends.mps, torch.xpu
        ]
        if not any(check is not None and check() for check in checks):
            raise ValueError(
                f"{name}={device!r} asks for the {dev.type!r} backend, which is "
                "not available in this torch build on this machine; use "
                "device='cpu' (or 'cuda' where CUDA is available)."
            )
    return dev


def seed_from_random_state(random_state):
    """Draw a torch seed from a scikit-learn ``random_state``.

    An int always gives the same seed; ``None`` draws from numpy's global RNG
    (scikit-learn's convention), so a run is repeatable after
    ``np.random.seed``.

    Parameters
    ----------
    random_state : int, RandomState instance or None
        As everywhere in scikit-learn.

    Returns
    -------
    seed : int
        In ``[0, 2**31 - 1)``.

    Examples
    --------
    >>> from sksiam.classification._torch_utils import seed_from_random_state
    >>> seed_from_random_state(0), seed_from_random_state(0)
    (209652396, 209652396)
    >>> import numpy as np
    >>> np.random.seed(1)
    >>> seed_from_random_state(None) == seed_from_random_state(1)
    True
    """
    return int(check_random_state(random_state).randint(np.iinfo(np.int32).max))


@contextmanager
def seeded_torch(seed, device="cpu"):
    """Seed torch's global RNGs inside the block, restoring their state after.

    Module initialisation, dropout and the DataLoader's shuffling all draw from
    the global generators; forking them makes a fit repeatable without leaving
    the caller's RNG state changed.

    Parameters
    ----------
    seed : int
        Seed for the block.
    device : str or torch.device, default="cpu"
        The CUDA generators are forked too when this is a CUDA device.

    Examples
    --------
    >>> import torch
    >>> from sksiam.classification._torch_utils import seeded_torch
    >>> with seeded_torch(0):
    ...     a = torch.rand(2)
    >>> with seeded_torch(0):
    ...     b = torch.rand(2)
    >>> bool((a == b).all())
    True
    """
    if torch.device(device).type == "cuda" and torch.cuda.is_available():
        with torch.random.fork_rng(devices=range(torch.cuda.device_count())):
            torch.manual_seed(seed)  # the CPU and every CUDA generator
            yield
    else:
        # Seed the CPU generator only: torch.manual_seed would also reseed the
        # CUDA generators, which a CPU-only fork does not restore.
        with torch.random.fork_rng(devices=[]):
            torch.default_generator.manual_seed(seed)
            yield


@contextmanager
def eval_mode(module):
    """Put `module` in eval mode inside the block and restore its mode after.

    Examples
    --------
    >>> from torch import nn
    >>> from sksiam.classification._torch_utils import eval_mode
    >>> m = nn.Dropout()
    >>> with eval_mode(m):
    ...     m.training
    False
    >>> m.training
    True
    """
    # Only the submodules in training mode are switched (and switched back):
    # Module.eval() walks every submodule, which costs more than a small
    # network's forward pass on one window.
    training = [m for m in module.modules() if m.training]
    for m in training:
        m.training = False
    try:
        yield module
    finally:
        for m in training:
            m.training = True


def run_batched(fn, windows, device, batch_size=4096, *, side=None):
    """Apply `fn` to `windows` in batches under ``torch.inference_mode``.

    Parameters
    ----------
    fn : callable
        Maps a float tensor ``(batch, ...)`` on `device` to a tensor
        ``(batch, ...)``; called as ``fn(x, side)`` when `side` is given.
    windows : ndarray of shape (n, ...)
        Inputs (converted to float32).
    device : str or torch.device
        Where `fn` runs.
    batch_size : int, default=4096
        Inputs per call; bounds memory, not results.
    side : ndarray of shape (n, n_side), default=None
        A second input, batched alongside `windows` (converted to float32).

    Returns
    -------
    out : torch.Tensor
        Concatenated outputs, on the CPU.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification._torch_utils import run_batched
    >>> run_batched(lambda x: x.sum(1), np.ones((5, 3)), "cpu", 2).tolist()
    [3.0, 3.0, 3.0, 3.0, 3.0]
    >>> run_batched(lambda x, s: x.sum(1) + s[:, 0], np.ones((2, 3)), "cpu",
    ...             side=np.array([[1.0], [2.0]])).tolist()
    [4.0, 5.0]
    """
    # torch warns on read-only arrays (memmaps); copy those only.
    windows = np.require(windows, dtype=np.float32, requirements=["C", "W"])
    if side is not None:
        side = np.require(side, dtype=np.float32, requirements=["C", "W"])
    outs = []
    with torch.inference_mode():
        for start in range(0, len(windows), batch_size):
            x = torch.from_numpy(windows[start : start + batch_size]).to(device)
            if side is None:
                outs.append(fn(x).cpu())
            else:
                s = torch.from_numpy(side[start : start + batch_size]).to(device)
                outs.append(fn(x, s).cpu())
    return torch.cat(outs)


def move_skorch_net(net, device):
    """Move a fitted skorch net (module, criterion, optimizer state) to `device`.

    Parameters
    ----------
    net : skorch.NeuralNet
        An initialised net with ``module_``, ``criterion_`` and ``optimizer_``.
    device : str or torch.device
        Target device.

    Returns
    -------
    net : skorch.NeuralNet
        The same net, with ``net.device`` updated.

    Examples
    --------
    >>> import numpy as np
    >>> from torch import nn
    >>> from skorch import NeuralNetRegressor
    >>> from sksiam.classification._torch_utils import move_skorch_net
    >>> net = NeuralNetRegressor(nn.Linear(2, 1), max_epochs=1, train_split=None,
    ...                          verbose=0)
    >>> net = net.fit(np.zeros((4, 2), "float32"), np.zeros((4, 1), "float32"))
    >>> move_skorch_net(net, "cpu").device
    'cpu'
    """
    device = torch.device(device)
    net.module_.to(device)
    net.criterion_.to(device)
    # load_state_dict casts the optimizer's state to its parameters' device.
    net.optimizer_.load_state_dict(net.optimizer_.state_dict())
    net.device = str(device)
    return net
