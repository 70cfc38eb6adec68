"""sksiam.io: round trips of every shipped estimator, and files it must refuse."""

import json
import pickle
import warnings
import zipfile
from pathlib import Path

import joblib
import numpy as np
import pytest
import torch
from _settings import CNN_ENCODER, TINY_CNN, TINY_LSTM, TINY_SIAMESE, short_windows
from sklearn.base import clone
from sklearn.dummy import DummyClassifier
from sklearn.ensemble import HistGradientBoostingClassifier, RandomForestClassifier
from sklearn.frozen import FrozenEstimator
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.tree import DecisionTreeClassifier

from sksiam import __version__
from sksiam.classification import (
    CNNClassifier,
    LSTMClassifier,
    SiameseVotingClassifier,
    TrivialWindowClassifier,
    WindowClassifier,
)
from sksiam.compose import GestureRouter, WindowVotingClassifier
from sksiam.io import ModelFileError, ModelVersionWarning, load, read_manifest, save
from sksiam.networks import CNNEncoder
from sksiam.transformations import (
    ChannelStandardScaler,
    EulerFeatures,
    SlidingWindows,
)

CLASSIFIERS = {
    "window-logistic": WindowClassifier(),
    "window-summary-any": WindowClassifier(features="summary", aggregate="any"),
    "window-hgb": WindowClassifier(
        HistGradientBoostingClassifier(max_iter=5, random_state=0), features="summary"
    ),
    "window-forest": WindowClassifier(
        make_pipeline(
            StandardScaler(), RandomForestClassifier(n_estimators=3, random_state=0)
        ),
        features="summary",
    ),
    "window-tree": WindowClassifier(
        DecisionTreeClassifier(random_state=0), features="summary"
    ),
    "window-dummy": WindowClassifier(DummyClassifier(strategy="prior")),
    "trivial-prior": TrivialWindowClassifier(),
    "trivial-all-erroneous": TrivialWindowClassifier("all_erroneous"),
    "cnn": CNNClassifier(**TINY_CNN, random_state=0),
    "cnn-no-weight": CNNClassifier(**TINY_CNN, pos_weight=None, random_state=0),
    "lstm": LSTMClassifier(**TINY_LSTM, random_state=0),
    "siamese-cnn": SiameseVotingClassifier(
        **CNN_ENCODER, **TINY_SIAMESE, random_state=0
    ),
    "siamese-lstm": SiameseVotingClassifier(
        "lstm",
        hidden_sizes=(4,),
        max_references=50,
        **TINY_SIAMESE,
        random_state=0,
    ),
    # A class as encoder takes its sizes from encoder_params only (deprecated,
    # but the flat parameters do not reach a callable encoder).
    "siamese-encoder-class": SiameseVotingClassifier(
        CNNEncoder, encoder_params=CNN_ENCODER, **TINY_SIAMESE, random_state=0
    ),
}


def _assert_same_predictions(a, b, X):
    np.testing.assert_array_equal(a.predict_proba(X), b.predict_proba(X))
    np.testing.assert_array_equal(a.predict(X), b.predict(X))
    if hasattr(a, "predict_proba_windows"):
        np.testing.assert_array_equal(
            a.predict_proba_windows(X), b.predict_proba_windows(X)
        )


@pytest.mark.filterwarnings("ignore:.*encoder_params is deprecated:FutureWarning")
@pytest.mark.parametrize("name", sorted(CLASSIFIERS))
def test_round_trip_classifier(name, synthetic_windows, tmp_path):
    Xw, y = synthetic_windows
    clf = clone(CLASSIFIERS[name]).fit(Xw, y)
    loaded = load(save(clf, tmp_path / "model.skm"))
    assert type(loaded) is type(clf)
    assert loaded.get_params().keys() == clf.get_params().keys()
    _assert_same_predictions(clf, loaded, Xw)
    assert loaded.n_channels_ == clf.n_channels_
    np.testing.assert_array_equal(loaded.classes_, clf.classes_)


def test_round_trip_multiclass_networks(synthetic_windows, tmp_path):
    """Three classes: skorch's NeuralNetClassifier and balanced class weights."""
    Xw, y = synthetic_windows
    y3 = np.arange(len(y)) % 3
    for clf in (
        CNNClassifier(**TINY_CNN, random_state=0),
        LSTMClassifier(**TINY_LSTM, random_state=0),
    ):
        clf.fit(Xw, y3)
        loaded = load(save(clf, tmp_path / "multi.skm"))
        _assert_same_predictions(clf, loaded, Xw)
        np.testing.assert_array_equal(loaded.class_weight_, clf.class_weight_)
        assert list(loaded.net_.history[:, "train_loss"]) == list(
            clf.net_.history[:, "train_loss"]
        )


@pytest.mark.filterwarnings("ignore:GestureRouter. the training rows")
def test_round_trip_full_pipelines(synthetic_Xy, tmp_path):
    """Raw kinematics in, through every transformer, to a router or a network."""
    X, y = synthetic_Xy
    finals = [
        GestureRouter(
            WindowClassifier(), by=("task", "gesture"), unknown_key="fallback"
        ),
        GestureRouter(CNNClassifier(**TINY_CNN, random_state=0), by="task"),
        SiameseVotingClassifier(**CNN_ENCODER, **TINY_SIAMESE, random_state=0),
    ]
    for final in finals:
        pipe = make_pipeline(*short_windows(), ChannelStandardScaler(), final).fit(X, y)
        loaded = load(save(pipe, tmp_path / "pipe.skm"))
        _assert_same_predictions(pipe, loaded, X)
        assert [name for name, _ in loaded.steps] == [name for name, _ in pipe.steps]


def test_round_trip_router_state(synthetic_windows, tmp_path):
    """Single-class keys, the fallback model and a gesture classifier survive."""
    Xw, y = synthetic_windows
    y = y.copy()
    y[(Xw["gesture"] == "G1").to_numpy()] = 0  # G1 holds one class only
    router = GestureRouter(
        WindowClassifier(),
        by=("task", "gesture"),
        gesture_classifier=WindowClassifier(features="summary"),
        unknown_key="fallback",
    )
    with pytest.warns(UserWarning, match="one class only"):
        router.fit(Xw, y)
    loaded = load(save(router, tmp_path / "router.skm"))
    assert loaded.keys_ == router.keys_
    assert loaded.single_class_keys_ == router.single_class_keys_
    assert set(loaded.estimators_) == set(router.estimators_)
    assert all(isinstance(k, tuple) for k in loaded.estimators_)
    _assert_same_predictions(router, loaded, Xw)


def test_round_trip_transformers(synthetic_Xy, tmp_path):
    X, _ = synthetic_Xy
    for step in [
        *short_windows(),
        ChannelStandardScaler(),
        EulerFeatures(convention="ZXZ", degrees=True),
    ]:
        fitted = clone(step).fit(X)
        loaded = load(save(fitted, tmp_path / "step.skm"))
        assert loaded.get_params() == fitted.get_params()
    pre = make_pipeline(*short_windows(), ChannelStandardScaler()).fit(X)
    loaded = load(save(pre, tmp_path / "pre.skm"))
    for a, b in zip(
        pre.transform(X).kinematics, loaded.transform(X).kinematics, strict=True
    ):
        np.testing.assert_array_equal(a, b)


def test_round_trip_numeric_input_and_feature_names(tmp_path):
    """Estimators fitted on plain arrays keep n_features_in_ and names."""
    rng = np.random.RandomState(0)
    X, y = rng.normal(size=(30, 6)), np.arange(30) % 2
    clf = WindowClassifier().fit(X, y)
    loaded = load(save(clf, tmp_path / "m.skm"))
    assert loaded.n_features_in_ == 6
    np.testing.assert_array_equal(loaded.predict_proba(X), clf.predict_proba(X))
    import pandas as pd

    frame = pd.DataFrame(rng.normal(size=(40, 3)), columns=["a", "b", "c"])
    scaler = ChannelStandardScaler().fit(frame)
    loaded = load(save(scaler, tmp_path / "s.skm"))
    np.testing.assert_array_equal(loaded.feature_names_in_, ["a", "b", "c"])
    np.testing.assert_array_equal(loaded.transform(frame), scaler.transform(frame))


def test_random_state_instance_and_frozen_estimator(synthetic_windows, tmp_path):
    Xw, y = synthetic_windows
    clf = WindowClassifier(
        FrozenEstimator(WindowClassifier().fit(Xw, y).estimator_), features="flatten"
    ).fit(Xw, y)
    loaded = load(save(clf, tmp_path / "frozen.skm"))
    _assert_same_predictions(clf, loaded, Xw)

    tree = DecisionTreeClassifier(random_state=np.random.RandomState(3))
    clf = WindowClassifier(tree, features="summary").fit(Xw, y)
    loaded = load(save(clf, tmp_path / "rs.skm"))
    _assert_same_predictions(clf, loaded, Xw)
    saved_rng = loaded.estimator.random_state
    assert isinstance(saved_rng, np.random.RandomState)
    assert saved_rng.randint(10**6) == tree.random_state.randint(10**6)


@pytest.mark.parametrize(
    "clf",
    [
        CNNClassifier(**TINY_CNN, warm_start=True, random_state=0),
        SiameseVotingClassifier(
            **CNN_ENCODER, **TINY_SIAMESE, warm_start=True, random_state=0
        ),
    ],
    ids=["cnn", "siamese"],
)
def test_warm_refit_after_load_continues_like_the_original(
    clf, synthetic_windows, tmp_path
):
    """Weights and optimizer state travel, so a warm refit continues the same."""
    Xw, y = synthetic_windows
    clf = clone(clf).fit(Xw, y)
    loaded = load(save(clf, tmp_path / "warm.skm"))
    clf.fit(Xw, y)
    loaded.fit(Xw, y)
    _assert_same_predictions(clf, loaded, Xw)


def test_unfitted_estimator_round_trip(tmp_path):
    clf = CNNClassifier(conv_channels=(8, 16), optimizer=torch.optim.SGD, lr=0.1)
    loaded = load(save(clf, tmp_path / "unfitted.skm"))
    assert loaded.get_params() == clf.get_params()
    assert not hasattr(loaded, "net_")


def test_same_model_same_bytes(synthetic_windows, tmp_path):
    Xw, y = synthetic_windows
    clf = CNNClassifier(**TINY_CNN, random_state=0).fit(Xw, y)
    a = save(clf, tmp_path / "a.skm").read_bytes()
    b = save(clf, tmp_path / "b.skm").read_bytes()
    assert a == b


def test_load_leaves_global_rng_alone(synthetic_windows, tmp_path):
    Xw, y = synthetic_windows
    path = save(
        SiameseVotingClassifier(**CNN_ENCODER, **TINY_SIAMESE).fit(Xw, y),
        tmp_path / "s.skm",
    )
    path_cnn = save(CNNClassifier(**TINY_CNN).fit(Xw, y), tmp_path / "c.skm")
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    load(path)
    load(path_cnn)
    assert torch.equal(torch.rand(3), expected)


def test_read_manifest_records_versions(tmp_path):
    info = read_manifest(save(SlidingWindows(), tmp_path / "w.skm"))
    assert info["format"] == "sksiam-model"
    assert info["versions"]["sksiam"] == __version__
    assert info["versions"]["torch"] == torch.__version__
    assert {"scikit-learn", "skorch", "numpy"} <= set(info["versions"])


# ------------------------------------------------------------ what save refuses


@pytest.mark.parametrize(
    "estimator, match",
    [
        (WindowClassifier(features=lambda w: w.mean(axis=2)), r"features.*code"),
        (WindowClassifier(SVC(probability=True)), r"SVC"),
        (
            SiameseVotingClassifier(
                CNNEncoder(2, 10, conv_channels=(4,), kernel_size=3), **TINY_SIAMESE
            ),
            r"encoder.*torch module",
        ),
    ],
    ids=["lambda-features", "svc", "module-instance-encoder"],
)
def test_save_refuses_what_it_cannot_rebuild(estimator, match, tmp_path):
    with pytest.raises(TypeError, match=match):
        save(estimator, tmp_path / "m.skm")
    assert not (tmp_path / "m.skm").exists()
    assert list(tmp_path.iterdir()) == []  # no temporary file left behind


def test_save_refuses_custom_encoder_callable(synthetic_windows, tmp_path):
    def encoder(n_channels, window):
        return CNNEncoder(n_channels, window, conv_channels=(4,), kernel_size=3)

    clf = SiameseVotingClassifier(encoder, **TINY_SIAMESE, random_state=0)
    with pytest.raises(TypeError, match=r"\.encoder: the class or function"):
        save(clf, tmp_path / "m.skm")


def test_save_refuses_a_modified_network(synthetic_windows, tmp_path):
    Xw, y = synthetic_windows
    clf = SiameseVotingClassifier(**CNN_ENCODER, **TINY_SIAMESE, random_state=0).fit(
        Xw, y
    )
    clf.module_.head = torch.nn.Linear(3, 1)
    with pytest.raises(TypeError, match=r"module_: its network differs"):
        save(clf, tmp_path / "m.skm")


# ------------------------------------------------------------ what load refuses


class _Payload:
    """Pickling this object makes unpickling create a marker file."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _rewrite(path, replace=None, drop=(), manifest=None):
    """Copy the zip at `path` with some members replaced or dropped."""
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    if manifest is not None:
        members["manifest.json"] = json.dumps(
            manifest(json.loads(members["manifest.json"]))
        ).encode()
    members.update(replace or {})
    for name in drop:
        del members[name]
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return path


def _find(node, kind):
    """First node of the manifest tree with ``__kind__ == kind`` (depth first)."""
    if isinstance(node, dict):
        if node.get("__kind__") == kind:
            return node
        children = node.values()
    elif isinstance(node, list):
        children = node
    else:
        return None
    for child in children:
        found = _find(child, kind)
        if found is not None:
            return found
    return None


def _weights_entry(path):
    """Name of the array entry of the first network weight in the file."""
    with zipfile.ZipFile(path) as archive:
        manifest = json.loads(archive.read("manifest.json"))
    return _find(manifest["root"], "state_dict")["items"][0][1]["file"]


@pytest.fixture(scope="module")
def siamese_file(synthetic_windows, tmp_path_factory):
    Xw, y = synthetic_windows
    clf = SiameseVotingClassifier(**CNN_ENCODER, **TINY_SIAMESE, random_state=0).fit(
        Xw, y
    )
    path = tmp_path_factory.mktemp("siamese") / "model.skm"
    save(clf, path)
    return path


def _copy(src, tmp_path, name="model.skm"):
    dst = tmp_path / name
    dst.write_bytes(src.read_bytes())
    return dst


def test_payload_is_live(tmp_path):
    """The payload used below does run code when unpickled."""
    marker = tmp_path / "pwned"
    pickle.loads(pickle.dumps(_Payload(marker))).close()
    assert marker.exists()


@pytest.mark.parametrize("form", ["raw-pickle", "npy-object-array"])
def test_load_refuses_planted_pickle_without_running_it(form, siamese_file, tmp_path):
    marker = tmp_path / "pwned"
    path = _copy(siamese_file, tmp_path)
    entry = _weights_entry(path)
    if form == "raw-pickle":
        payload = pickle.dumps(_Payload(marker))
    else:
        # What np.save writes for an object array: a .npy header, then a pickle.
        import io

        buffer = io.BytesIO()
        np.save(buffer, np.array([_Payload(marker)], dtype=object), allow_pickle=True)
        payload = buffer.getvalue()
    _rewrite(path, replace={entry: payload})
    with pytest.raises(ModelFileError, match=entry) as excinfo:
        load(path)
    assert not marker.exists()
    if form == "npy-object-array":
        assert "pickled" in str(excinfo.value)


def test_load_refuses_torch_save_weights(siamese_file, tmp_path):
    """A torch.save file (a pickle in a zip) in place of an array is refused."""
    import io

    marker = tmp_path / "pwned"
    path = _copy(siamese_file, tmp_path)
    buffer = io.BytesIO()
    torch.save({"weight": torch.zeros(2), "evil": _Payload(marker)}, buffer)
    _rewrite(path, replace={_weights_entry(path): buffer.getvalue()})
    with pytest.raises(ModelFileError, match="not a .npy array"):
        load(path)
    assert not marker.exists()


@pytest.mark.parametrize(
    "path_in_file",
    ["builtins.eval", "os.system", "sklearn.svm.SVC", "pickle.loads"],
)
def test_load_refuses_classes_off_the_allow_list(path_in_file, siamese_file, tmp_path):
    path = _copy(siamese_file, tmp_path)

    def edit(manifest):
        manifest["root"]["class"] = path_in_file
        return manifest

    _rewrite(path, manifest=edit)
    with pytest.raises(ModelFileError, match="not on sksiam.io's allow-list"):
        load(path)


def test_load_refuses_a_ref_off_the_allow_list(synthetic_windows, tmp_path):
    path = save(CNNClassifier(), tmp_path / "m.skm")

    def edit(manifest):
        manifest["root"]["params"]["optimizer"]["path"] = "os.system"
        return manifest

    _rewrite(path, manifest=edit)
    with pytest.raises(ModelFileError, match=r"root.optimizer.*'os.system'"):
        load(path)


def test_load_refuses_another_minor_version(siamese_file, tmp_path):
    path = _copy(siamese_file, tmp_path)
    major, minor = (int(p) for p in __version__.split(".")[:2])
    other = f"{major}.{minor + 1}.0"

    def edit(manifest):
        manifest["versions"]["sksiam"] = other
        return manifest

    _rewrite(path, manifest=edit)
    with pytest.raises(ModelFileError, match=rf"written by sksiam {other}; this is"):
        load(path)


def test_load_warns_on_other_dependency_versions(
    siamese_file, synthetic_windows, tmp_path
):
    path = _copy(siamese_file, tmp_path)

    def edit(manifest):
        manifest["versions"]["scikit-learn"] = "0.0.1"
        manifest["versions"]["torch"] = "0.0.2"
        return manifest

    _rewrite(path, manifest=edit)
    with pytest.warns(ModelVersionWarning, match="scikit-learn 0.0.1.*torch 0.0.2"):
        loaded = load(path)
    original = load(siamese_file)
    np.testing.assert_array_equal(
        loaded.predict_proba(synthetic_windows[0]),
        original.predict_proba(synthetic_windows[0]),
    )


def test_load_does_not_warn_for_its_own_files(siamese_file):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load(siamese_file)


def test_load_refuses_missing_entries(siamese_file, tmp_path):
    path = _copy(siamese_file, tmp_path)
    entry = _weights_entry(path)
    _rewrite(path, drop=[entry])
    with pytest.raises(ModelFileError, match=f"{entry} is missing"):
        load(path)

    path = _copy(siamese_file, tmp_path, "unknownparam.skm")

    def add_param(manifest):
        manifest["root"]["params"]["bogus"] = 1
        return manifest

    _rewrite(path, manifest=add_param)
    with pytest.raises(ModelFileError, match=r"missing: \[\], unknown: \['bogus'\]"):
        load(path)

    path = save(
        WindowVotingClassifier([("prior", TrivialWindowClassifier())]),
        tmp_path / "noestimators.skm",
    )

    def drop_required(manifest):
        del manifest["root"]["params"]["estimators"]
        return manifest

    _rewrite(path, manifest=drop_required)
    with pytest.raises(ModelFileError, match=r"missing: \['estimators'\]"):
        load(path)

    path = _copy(siamese_file, tmp_path, "nomanifest.skm")
    _rewrite(path, drop=["manifest.json"])
    with pytest.raises(ModelFileError, match="no manifest.json"):
        load(path)


def test_load_refuses_weights_of_the_wrong_shape(siamese_file, tmp_path):
    import io

    path = _copy(siamese_file, tmp_path)
    buffer = io.BytesIO()
    np.save(buffer, np.zeros((1, 2, 3), dtype=np.float32))
    _rewrite(path, replace={_weights_entry(path): buffer.getvalue()})
    with pytest.raises(ModelFileError, match=r"shape \(1, 2, 3\); the manifest says"):
        load(path)


def test_load_refuses_weights_that_do_not_fit(siamese_file, tmp_path):
    """Consistent manifest and arrays, but an architecture other than the params'."""
    path = _copy(siamese_file, tmp_path)

    def edit(manifest):
        manifest["root"]["params"]["head_hidden"] = {"__kind__": "tuple", "items": [9]}
        return manifest

    _rewrite(path, manifest=edit)
    with pytest.raises(ModelFileError, match="do not fit the rebuilt network"):
        load(path)


def test_load_refuses_joblib_and_other_files(synthetic_windows, tmp_path):
    Xw, y = synthetic_windows
    marker = tmp_path / "pwned"
    joblib.dump(_Payload(marker), tmp_path / "model.joblib")
    with pytest.raises(ModelFileError, match="not a zip archive.*joblib"):
        load(tmp_path / "model.joblib")
    assert not marker.exists()
    (tmp_path / "junk.skm").write_text("not a model")
    with pytest.raises(ModelFileError, match="not a sksiam model file"):
        load(tmp_path / "junk.skm")
    with pytest.raises(FileNotFoundError, match="No sksiam model file"):
        load(tmp_path / "absent.skm")
    other = tmp_path / "other.zip"
    with zipfile.ZipFile(other, "w") as archive:
        archive.writestr("manifest.json", json.dumps({"format": "something-else"}))
    with pytest.raises(ModelFileError, match="does not describe a sksiam-model"):
        load(other)


def test_load_refuses_truncated_array_data(siamese_file, tmp_path):
    path = _copy(siamese_file, tmp_path)
    entry = _weights_entry(path)
    with zipfile.ZipFile(path) as archive:
        data = archive.read(entry)
    _rewrite(path, replace={entry: data[:-8]})
    with pytest.raises(ModelFileError, match=r"bytes of data; its header says"):
        load(path)


def test_load_refuses_a_decompression_bomb_before_inflating_it(siamese_file, tmp_path):
    path = _copy(siamese_file, tmp_path)
    entry = _weights_entry(path)
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    # 64 MiB of zeros deflates about 1000x: far past what sksiam.io writes.
    members[entry] = bytes(64 << 20)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    with pytest.raises(ModelFileError, match=rf"entry {entry} would inflate from"):
        load(path)


def test_load_max_bytes(siamese_file, tmp_path):
    with zipfile.ZipFile(siamese_file) as archive:
        total = sum(info.file_size for info in archive.infolist())
    assert isinstance(load(siamese_file, max_bytes=total), SiameseVotingClassifier)
    with pytest.raises(ModelFileError, match=rf"hold {total} bytes, more than"):
        load(siamese_file, max_bytes=total - 1)
    # scikit-learn's parameter validation (which, as everywhere in
    # scikit-learn, counts True as the int 1).
    for bad in (-1, 1.5, "10", [10]):
        with pytest.raises(ValueError, match="'max_bytes' parameter of load must be"):
            load(siamese_file, max_bytes=bad)
    with pytest.raises(TypeError, match="'path' parameter of load must be"):
        load(3)


def _tree_nodes_entry(manifest):
    """Entry name of the ``nodes`` array of the first tree in the manifest."""
    tree = _find(manifest["root"], "object")
    items = dict((k, v) for k, v in tree["state"]["items"] if isinstance(k, str))
    return tree, items["nodes"]["file"]


@pytest.mark.parametrize("fault", ["child-loop", "child-out-of-range", "feature"])
def test_load_refuses_inconsistent_tree_nodes(fault, synthetic_windows, tmp_path):
    """Compiled tree code trusts its node arrays: bad indices are refused."""
    import io

    Xw, y = synthetic_windows
    clf = WindowClassifier(
        DecisionTreeClassifier(random_state=0), features="summary"
    ).fit(Xw, y)
    path = save(clf, tmp_path / "tree.skm")
    with zipfile.ZipFile(path) as archive:
        manifest = json.loads(archive.read("manifest.json"))
        _, entry = _tree_nodes_entry(manifest)
        nodes = np.load(io.BytesIO(archive.read(entry)))
    root = 0
    if fault == "child-loop":
        nodes["left_child"][root] = root
    elif fault == "child-out-of-range":
        nodes["right_child"][root] = 10**6
    else:
        nodes["feature"][root] = 10**6
    buffer = io.BytesIO()
    np.save(buffer, nodes)
    _rewrite(path, replace={entry: buffer.getvalue()})
    with pytest.raises(ModelFileError, match="inconsistent Tree"):
        load(path)


def test_load_refuses_gradient_boosting_split_on_a_missing_feature(
    synthetic_windows, tmp_path
):
    import io

    Xw, y = synthetic_windows
    clf = WindowClassifier(
        HistGradientBoostingClassifier(max_iter=2, random_state=0), features="summary"
    ).fit(Xw, y)
    path = save(clf, tmp_path / "hgb.skm")
    with zipfile.ZipFile(path) as archive:
        manifest = json.loads(archive.read("manifest.json"))
    predictor = next(
        node
        for node in _iter_nodes(manifest["root"])
        if node.get("__kind__") == "object" and node["class"].endswith("TreePredictor")
    )
    entry = dict(predictor["state"]["items"])["nodes"]["file"]
    with zipfile.ZipFile(path) as archive:
        nodes = np.load(io.BytesIO(archive.read(entry)))
    nodes["feature_idx"][nodes["is_leaf"] == 0] = 10**6
    buffer = io.BytesIO()
    np.save(buffer, nodes)
    _rewrite(path, replace={entry: buffer.getvalue()})
    with pytest.raises(ModelFileError, match="inconsistent HistGradientBoosting"):
        load(path)


def _iter_nodes(node):
    if isinstance(node, dict):
        yield node
        for child in node.values():
            yield from _iter_nodes(child)
    elif isinstance(node, list):
        for child in node:
            yield from _iter_nodes(child)


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a CPU-only machine")
def test_network_saved_on_cuda_loads_on_cpu(synthetic_windows, tmp_path):
    Xw, y = synthetic_windows
    clf = CNNClassifier(**TINY_CNN, random_state=0).fit(Xw, y)
    path = save(clf, tmp_path / "m.skm")

    def as_if_cuda(manifest):
        manifest["root"]["state"]["net_"]["params"]["device"] = "cuda"
        return manifest

    _rewrite(path, manifest=as_if_cuda)
    with pytest.warns(UserWarning, match="CUDA is not available"):
        loaded = load(path)
    assert loaded.net_.device == "cpu"
    np.testing.assert_array_equal(loaded.predict_proba(Xw), clf.predict_proba(Xw))


def test_load_fills_parameters_added_after_the_file_was_written(siamese_file, tmp_path):
    path = _copy(siamese_file, tmp_path)

    def drop_param(manifest):
        del manifest["root"]["params"]["lr"]
        return manifest

    _rewrite(path, manifest=drop_param)
    with pytest.warns(ModelVersionWarning, match=r"SiameseVotingClassifier: lr\)"):
        loaded = load(path)
    assert loaded.lr == SiameseVotingClassifier().lr


# ------------------------------------------------- files of earlier code


def test_reads_files_of_earlier_code():
    """A file of the one-module sksiam.io (see legacy_model.py) still loads.

    Its estimators predate pos_label and the flat architecture parameters:
    they take their defaults, with a ModelVersionWarning naming them.
    """
    from legacy_model import legacy_inputs

    data = Path(__file__).parent / "data"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # encoder_params
        with pytest.warns(ModelVersionWarning, match="WindowClassifier: pos_label"):
            loaded = load(data / "legacy_model.skm")
    X, _ = legacy_inputs()
    np.testing.assert_allclose(
        loaded.predict_proba_windows(X),
        np.load(data / "legacy_proba_windows.npy"),
        rtol=1e-6,
    )
    assert loaded.names_ == ["hgb", "forest", "cnn", "siamese"]


# --------------------------------------------------- scikit-learn versions


def test_private_class_table_names_the_classes_it_imports():
    from sksiam.io._allowlist import class_path
    from sksiam.io._sklearn_private import PRIVATE_CLASSES, private_classes

    assert {path: class_path(cls) for path, cls in private_classes().items()} == {
        path: path for path in PRIVATE_CLASSES
    }


@pytest.mark.parametrize("version", ["1.8.2", "1.10.0", "2.0.1"])
def test_tree_internals_refused_outside_supported_sklearn(
    version, synthetic_windows, tmp_path
):
    """Tree models rely on scikit-learn's private classes: outside the tested
    versions saving and loading them says which versions are supported."""
    import sklearn

    from sksiam.io._sklearn_private import supported_sklearn

    Xw, y = synthetic_windows
    supported = (
        rf"scikit-learn {supported_sklearn()} only; this is scikit-learn {version}"
    )
    hgb = WindowClassifier(
        HistGradientBoostingClassifier(max_iter=2, random_state=0), features="summary"
    ).fit(Xw, y)
    hgb_file = save(hgb, tmp_path / "hgb.skm")
    logistic = WindowClassifier().fit(Xw, y)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sklearn, "__version__", version)
        with pytest.raises(RuntimeError, match=supported):
            save(hgb, tmp_path / "again.skm")
        assert not (tmp_path / "again.skm").exists()
        with pytest.warns(ModelVersionWarning, match="scikit-learn"):
            with pytest.raises(ModelFileError, match=supported) as excinfo:
                load(hgb_file)
        assert str(hgb_file) in str(excinfo.value)
        # Models without private classes are not affected.
        path = save(logistic, tmp_path / "logistic.skm")
    with pytest.warns(ModelVersionWarning, match=f"scikit-learn {version}"):
        loaded = load(path)
    _assert_same_predictions(logistic, loaded, Xw)


# -------------------------------------------------------------- save errors


def test_save_into_a_missing_folder_names_the_target(tmp_path):
    target = tmp_path / "absent" / "model.skm"
    with pytest.raises(FileNotFoundError, match="does not exist") as excinfo:
        save(SlidingWindows(), target)
    assert excinfo.value.filename == str(target)
    assert str(target) in str(excinfo.value)
    assert ".tmp" not in str(excinfo.value)


def test_save_stores_containers_of_plain_types_only(tmp_path):
    """The writer dispatches on the exact container: subclasses carry code."""
    from collections import OrderedDict, namedtuple

    point = namedtuple("Point", "x y")
    for value, name in [(OrderedDict(a=1), "OrderedDict"), (point(1, 2), "Point")]:
        clf = WindowClassifier(estimator=DummyClassifier())
        clf.estimator.constant = value
        with pytest.raises(TypeError, match=rf"\.constant: an object of type .*{name}"):
            save(clf, tmp_path / "m.skm")


def test_round_trip_vote_on_chosen_columns_and_bad_slices(tmp_path):
    """A soft vote whose member reads some columns (slices and a Bunch inside)."""
    from sklearn.compose import ColumnTransformer
    from sklearn.ensemble import HistGradientBoostingClassifier, VotingClassifier
    from sklearn.pipeline import make_pipeline

    rng = np.random.RandomState(0)
    X, y = rng.normal(size=(60, 5)), np.arange(60) % 2
    last = ColumnTransformer([("last", "passthrough", [-2, -1])])
    vote = VotingClassifier(
        [
            ("all", HistGradientBoostingClassifier(max_iter=5)),
            ("last", make_pipeline(last, HistGradientBoostingClassifier(max_iter=5))),
        ],
        voting="soft",
    ).fit(X, y)
    path = save(vote, tmp_path / "v.skm")
    loaded = load(path)
    np.testing.assert_array_equal(loaded.predict_proba(X), vote.predict_proba(X))
    assert sorted(loaded.named_estimators_) == ["all", "last"]

    def bad_slice(manifest):
        _find(manifest["root"], "slice")["items"] = [0, "1", None]
        return manifest

    with pytest.raises(ModelFileError, match="a slice must hold three integers"):
        load(_rewrite(path, manifest=bad_slice))


def test_load_refuses_a_network_its_parameters_do_not_describe(tmp_path):
    rng = np.random.RandomState(0)
    X = rng.normal(size=(20, 3, 20)).astype(np.float32)
    clf = CNNClassifier(**TINY_CNN, random_state=0).fit(X, np.arange(20) % 2)
    path = save(clf, tmp_path / "cnn.skm")
    channels = list(clf.conv_channels)

    def edit(manifest):
        manifest["root"]["params"]["conv_channels"] = [c + 1 for c in channels]
        return manifest

    _rewrite(path, manifest=edit)
    with pytest.raises(ModelFileError, match="network was built with conv_channels"):
        load(path)
