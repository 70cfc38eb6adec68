"""Networks in model files: rebuilt from parameters, never unpickled.

A network is stored as its ``state_dict`` tensors; loading builds a fresh
network from the estimator's own parameters and pours the weights in with
``load_state_dict(strict=True)``.
"""

import functools

# Attributes that skorch's ``initialize()`` rebuilds from the net's parameters.
SKORCH_REBUILT = frozenset(
    {
        "initialized_",
        "init_context_",
        "callbacks_",
        "prefixes_",
        "cuda_dependent_attributes_",
        "virtual_params_",
        "_modules",
        "_criteria",
        "_optimizers",
        "module_",
        "criterion_",
        "optimizer_",
        "history_",
    }
)


@functools.cache
def torch():
    """torch, imported on first use (``import sksiam.io`` stays light)."""
    import torch

    return torch


def quiet_rng():
    """Fork torch's CPU RNG: building a network to load weights into must not
    change the caller's random stream."""
    return torch().random.fork_rng(devices=[])


def _siamese_module(est):
    """A fresh SiameseNet of `est`'s architecture (weights are loaded after)."""
    from ..networks import SiameseNet

    return SiameseNet(
        est._build_encoder(est.n_channels_, est.window_length_),
        est._head_hidden(),
        est.head_dropout,
    )


def module_builders():
    """``{estimator class: {attribute: builder(estimator) -> nn.Module}}``."""
    from ..classification import SiameseVotingClassifier

    return {SiameseVotingClassifier: {"module_": _siamese_module}}


def architecture(module):
    """What must match for a ``state_dict`` to mean the same network."""
    return (
        [(name, type(m)) for name, m in module.named_modules()],
        {k: tuple(v.shape) for k, v in module.state_dict().items()},
    )
