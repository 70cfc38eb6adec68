"""The shared torch fit path: seeding restores every generator, one parameter style."""

import numpy as np
import pytest
import torch

from sksiam.classification import (
    CNNClassifier,
    GestureClassifier,
    InceptionTimeClassifier,
    LSTMClassifier,
    ResNetClassifier,
    SiameseVotingClassifier,
)
from sksiam.classification._torch_base import _TorchWindowClassifier
from sksiam.classification._torch_utils import seeded_torch

TINY = {
    "siamese": lambda **kw: SiameseVotingClassifier(
        conv_channels=(4,), kernel_size=3, head_hidden=(4,), n_pairs=32,
        max_epochs=1, random_state=0, **kw,
    ),
    "cnn": lambda **kw: CNNClassifier(
        conv_channels=(4,), kernel_size=3, head_hidden=(4,), max_epochs=1,
        random_state=0, **kw,
    ),
}  # fmt: skip


def _data(seed=0, window=12, n_rows=16):
    rng = np.random.RandomState(seed)
    y = np.arange(n_rows) % 2
    return [rng.normal(size=(2, 2, window)) + yi for yi in y], y


class _FakeCuda:
    """Two CUDA devices' generators, recorded: what is seeded, read, restored."""

    def __init__(self, monkeypatch, n_devices=2):
        self.n_devices = n_devices
        self.seeded, self.read, self.restored = set(), set(), set()
        for name in ("is_available", "device_count", "manual_seed", "manual_seed_all"):
            monkeypatch.setattr(torch.cuda, name, getattr(self, name))
        monkeypatch.setattr(torch.cuda, "get_rng_state", self.get_rng_state)
        monkeypatch.setattr(torch.cuda, "set_rng_state", self.set_rng_state)

    def is_available(self):
        return True

    def device_count(self):
        return self.n_devices

    def manual_seed(self, seed):
        self.seeded.add(torch.cuda.current_device())

    def manual_seed_all(self, seed):
        self.seeded.update(range(self.n_devices))

    def get_rng_state(self, device="cuda"):
        self.read.add(device)
        return torch.zeros(8, dtype=torch.uint8)

    def set_rng_state(self, state, device="cuda"):
        self.restored.add(device)


@pytest.mark.parametrize("name", sorted(TINY))
def test_cpu_fit_leaves_the_cuda_generators_alone(name, monkeypatch):
    # On a CUDA machine, torch.manual_seed inside a CPU-only fork would reseed
    # every CUDA generator and restore none (the Siamese fit did).
    cuda = _FakeCuda(monkeypatch)
    X, y = _data()
    cpu_state = torch.random.get_rng_state()
    TINY[name]().fit(X, y)
    assert cuda.seeded <= cuda.restored, (cuda.seeded, cuda.restored)
    assert torch.equal(torch.random.get_rng_state(), cpu_state)


@pytest.mark.parametrize("device", ["cuda", "cuda:1"])
def test_cuda_seeding_restores_every_cuda_generator(device, monkeypatch):
    cuda = _FakeCuda(monkeypatch)
    cpu_state = torch.random.get_rng_state()
    with seeded_torch(0, device):
        pass
    assert cuda.seeded == {0, 1}  # torch.manual_seed seeds every device ...
    assert cuda.read == cuda.restored == {0, 1}  # ... so every one is forked
    assert torch.equal(torch.random.get_rng_state(), cpu_state)


@pytest.mark.parametrize(
    "cls",
    [
        CNNClassifier,
        LSTMClassifier,
        ResNetClassifier,
        InceptionTimeClassifier,
        GestureClassifier,
        SiameseVotingClassifier,
    ],
)
def test_every_torch_classifier_fits_through_the_shared_path(cls):
    assert issubclass(cls, _TorchWindowClassifier)
    for name in ("_fit_windows", "_check_n_classes", "_head_hidden", "_architecture"):
        assert getattr(cls, name) is getattr(_TorchWindowClassifier, name), name


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
@pytest.mark.parametrize("name", sorted(TINY))
def test_cuda_fit_restores_the_generators(name):
    X, y = _data()
    cpu, gpus = torch.random.get_rng_state(), torch.cuda.get_rng_state_all()
    a = TINY[name](device="cuda").fit(X, y)
    assert torch.equal(torch.random.get_rng_state(), cpu)
    for before, after in zip(gpus, torch.cuda.get_rng_state_all(), strict=True):
        assert torch.equal(before, after)
    assert a.predict(X).shape == (len(X),)


# ------------------------------------------------- one architecture convention


@pytest.mark.parametrize(
    "make, old, flat",
    [
        (
            lambda **kw: SiameseVotingClassifier(
                head_hidden=(4,), n_pairs=32, max_epochs=1, random_state=0, **kw
            ),
            "encoder_params",
            {"conv_channels": (4,), "kernel_size": 3},
        ),
        (
            lambda **kw: SiameseVotingClassifier(
                "lstm", head_hidden=(4,), n_pairs=32, max_epochs=1, random_state=0, **kw
            ),
            "encoder_params",
            {"hidden_sizes": (3,)},
        ),
        (
            lambda **kw: GestureClassifier(
                head_hidden=(4,), max_epochs=1, random_state=0, **kw
            ),
            "network_params",
            {"conv_channels": (4,), "kernel_size": 3},
        ),
    ],
    ids=["siamese-cnn", "siamese-lstm", "gesture"],
)
def test_deprecated_dict_warns_and_fits_as_the_flat_parameters(make, old, flat):
    X, y = _data()
    expected = make(**flat).fit(X, y).predict_proba_windows(X)
    with pytest.warns(FutureWarning, match=f"{old} is deprecated.*{next(iter(flat))}="):
        got = make(**{old: flat}).fit(X, y).predict_proba_windows(X)
    np.testing.assert_array_equal(got, expected)


def test_flat_sizes_are_validated_alike():
    X, y = _data()
    for clf in (
        CNNClassifier(conv_channels=()),
        SiameseVotingClassifier(conv_channels=()),
        GestureClassifier(conv_channels=()),
    ):
        with pytest.raises(ValueError, match="conv_channels must be a non-empty"):
            clf.fit(X, y)
    with (
        pytest.warns(FutureWarning),
        pytest.raises(ValueError, match=r"unknown encoder_params \['depth'\]"),
    ):
        SiameseVotingClassifier(encoder_params={"depth": 3}).fit(X, y)


def test_default_sizes_refuse_short_windows_with_one_clear_error():
    # What scikit-learn's common checks pass: one window of 2 samples per row.
    X = np.random.RandomState(0).normal(size=(20, 2))
    y = np.arange(20) % 2
    for clf in (SiameseVotingClassifier(), CNNClassifier()):
        with pytest.raises(ValueError, match="length 2 are too short.*at least 16"):
            clf.fit(X, y)


def test_nested_parameters_of_a_non_estimator_say_what_to_pass():
    from sksiam.classification import CNNClassifier, SiameseVotingClassifier
    from sksiam.networks import CNNEncoder

    with pytest.raises(ValueError, match=r"'optimizer__weight_decay' .*functools"):
        CNNClassifier().set_params(optimizer__weight_decay=1e-4)
    siamese = SiameseVotingClassifier(encoder=CNNEncoder(26, 30))
    with pytest.raises(ValueError, match=r"of encoder \(a CNNEncoder\)"):
        siamese.set_params(encoder__dropout=0.5)
    # Flat parameters, and nested ones of an unknown name, as before.
    assert CNNClassifier().set_params(lr=0.1).lr == 0.1
    with pytest.raises(ValueError, match="Invalid parameter 'module'"):
        CNNClassifier().set_params(module__dropout=0.5)
