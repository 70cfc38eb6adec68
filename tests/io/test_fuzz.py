"""sksiam.io.load on damaged and hostile files: a ModelFileError naming the file.

One tiny model (a decision tree behind summary features and a one-epoch CNN,
so that the file holds estimators, scikit-learn's private tree classes, a
skorch net, tensors, arrays and scalars) is saved once; every case damages a
copy of it with a fixed seed: flipped bytes, truncations, zip headers with
impossible values, and manifests with hostile values. Loading must raise
:class:`ModelFileError` naming the file, never another exception; a flip that
lands where nothing is checked (a zip timestamp) must load the same model.
"""

import json
import struct
import zipfile

import numpy as np
import pytest
from sklearn.tree import DecisionTreeClassifier

from sksiam.classification import CNNClassifier, WindowClassifier
from sksiam.compose import WindowVotingClassifier
from sksiam.io import ModelFileError, load, save

N_FLIPS = 80
N_TRUNCATIONS = 30


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    rng = np.random.RandomState(0)
    X = [rng.normal(size=(2, 2, 6)) + i % 2 for i in range(12)]
    y = np.arange(12) % 2
    model = WindowVotingClassifier(
        [
            (
                "tree",
                WindowClassifier(
                    DecisionTreeClassifier(max_depth=2, random_state=0),
                    features="summary",
                ),
            ),
            (
                "cnn",
                CNNClassifier(
                    conv_channels=(2,),
                    kernel_size=3,
                    head_hidden=(2,),
                    max_epochs=1,
                    random_state=0,
                ),
            ),
        ]
    ).fit(X, y)
    path = save(model, tmp_path_factory.mktemp("fuzz") / "model.skm")
    return path, path.read_bytes(), model, X


def _assert_refused_or_same(path, original, X):
    """Only a ModelFileError naming the file, or the very same model."""
    try:
        loaded = load(path)
    except ModelFileError as exc:
        assert str(path) in str(exc)
        return True
    np.testing.assert_array_equal(
        loaded.predict_proba_windows(X), original.predict_proba_windows(X)
    )
    return False


def _assert_refused(path):
    with pytest.raises(ModelFileError) as excinfo:
        load(path)
    assert str(path) in str(excinfo.value)


@pytest.mark.parametrize("seed", range(N_FLIPS))
def test_flipped_bytes(seed, model_file, tmp_path):
    src, data, model, X = model_file
    rng = np.random.default_rng(seed)
    damaged = bytearray(data)
    for pos in rng.choice(len(data), size=rng.integers(1, 4), replace=False):
        damaged[pos] ^= int(rng.integers(1, 256))
    path = tmp_path / "flipped.skm"
    path.write_bytes(bytes(damaged))
    _assert_refused_or_same(path, model, X)


def test_flipped_bytes_in_entry_data_are_refused(model_file, tmp_path):
    """A flip inside any entry's data (not the zip's bookkeeping) is caught."""
    src, data, _, _ = model_file
    with zipfile.ZipFile(src) as archive:
        infos = archive.infolist()
    rng = np.random.default_rng(0)
    for info in infos:
        header = 30 + len(info.filename.encode()) + len(info.extra)
        start = info.header_offset + header
        pos = start + int(rng.integers(0, info.compress_size))
        damaged = bytearray(data)
        damaged[pos] ^= 0xFF
        path = tmp_path / f"entry-{info.filename.replace('/', '-')}.skm"
        path.write_bytes(bytes(damaged))
        _assert_refused(path)


@pytest.mark.parametrize("seed", range(N_TRUNCATIONS))
def test_truncated_file(seed, model_file, tmp_path):
    _, data, _, _ = model_file
    sizes = [0, 1, 4, len(data) - 1, len(data) - 22]
    size = (
        sizes[seed]
        if seed < len(sizes)
        else int(np.random.default_rng(seed).integers(len(data)))
    )
    path = tmp_path / "truncated.skm"
    path.write_bytes(data[:size])
    _assert_refused(path)


# --------------------------------------------------------- zip headers


def _central_entries(data):
    """Offsets of the central directory records, from the end record."""
    end = data.rindex(b"PK\x05\x06")
    count, _, start = struct.unpack("<HII", data[end + 10 : end + 20])
    offsets, pos = [], start
    for _ in range(count):
        offsets.append(pos)
        name_len, extra_len, comment_len = struct.unpack(
            "<HHH", data[pos + 28 : pos + 34]
        )
        pos += 46 + name_len + extra_len + comment_len
    return offsets


def _patch_central(data, field, fmt, value, entry):
    """Set a field of one central directory record (and the local header)."""
    out = bytearray(data)
    pos = _central_entries(data)[entry]
    offset = {"flags": 8, "method": 10, "file_size": 24, "name_len": 28}[field]
    if value is None:  # the other of stored (0) and deflated (8)
        value = 8 - struct.unpack_from(fmt, data, pos + offset)[0]
    struct.pack_into(fmt, out, pos + offset, value)
    if field in ("flags", "method"):
        local = struct.unpack("<I", data[pos + 42 : pos + 46])[0]
        struct.pack_into(fmt, out, local + offset - 2, value)
    return bytes(out)


@pytest.mark.parametrize(
    "field, fmt, value",
    [
        ("method", "<H", None),  # stored read as deflated, or the reverse
        ("method", "<H", 12),  # bzip2
        ("method", "<H", 14),  # lzma
        ("method", "<H", 99),  # unknown
        ("flags", "<H", 0x1),  # encrypted
        ("file_size", "<I", 0xFFFFFFF0),  # an inflation far past the ratio
        ("file_size", "<I", 0),
        ("name_len", "<H", 0xFFFF),
    ],
)
@pytest.mark.parametrize("entry", [0, 1], ids=["manifest", "array"])
def test_impossible_zip_headers(field, fmt, value, entry, model_file, tmp_path):
    _, data, _, _ = model_file
    path = tmp_path / "headers.skm"
    path.write_bytes(_patch_central(data, field, fmt, value, entry))
    _assert_refused(path)


# --------------------------------------------------------- hostile manifests


def _nodes(node, kind=None):
    """Every manifest node (of `kind`), depth first."""
    if isinstance(node, dict):
        if kind is None or node.get("__kind__") == kind:
            yield node
        for child in node.values():
            yield from _nodes(child, kind)
    elif isinstance(node, list):
        for child in node:
            yield from _nodes(child, kind)


def _first(manifest, kind, where=None):
    for node in _nodes(manifest["root"], kind):
        if where is None or where(node):
            return node
    raise AssertionError(f"no {kind} node")


def _set(kind, key, value, where=None):
    def edit(manifest):
        _first(manifest, kind, where)[key] = value

    return edit


def _state(kind, name, value):
    def edit(manifest):
        _first(manifest, kind, lambda n: "state" in n)["state"][name] = value

    return edit


def _replace_root(value):
    def edit(manifest):
        manifest["root"] = value

    return edit


def _manifest_key(key, value):
    def edit(manifest):
        manifest[key] = value

    return edit


def _drop_root(manifest):
    del manifest["root"]


def _duplicate_id(manifest):
    ids = [n for n in _nodes(manifest["root"]) if isinstance(n.get("id"), int)]
    ids[1]["id"] = ids[0]["id"]


def _object_array(shape, n_items):
    def edit(manifest):
        _first(manifest, "estimator")["state"]["evil_"] = {
            "__kind__": "object_array",
            "id": 10**6,
            "shape": shape,
            "items": list(range(n_items)),
        }

    return edit


def _is_tree(node):
    return node["class"] == "sklearn.tree._tree.Tree"


HOSTILE = {
    "huge-shape": _set("ndarray", "shape", [2**40, 2**40]),
    "negative-shape": _set("ndarray", "shape", [-1]),
    "string-shape": _set("ndarray", "shape", ["3"]),
    "bool-shape": _set("ndarray", "shape", [True]),
    "shape-not-a-list": _set("ndarray", "shape", 12),
    "wrong-descr": _set("ndarray", "descr", "<i2"),
    "object-descr": _set("ndarray", "descr", "|O"),
    "garbage-descr": _set("ndarray", "descr", [["a", "zz"]]),
    "tensor-huge-shape": _set("tensor", "shape", [10**12]),
    "tensor-wrong-dtype": _set("tensor", "dtype", "torch.float64"),
    "path-dotdot": _set("ndarray", "file", "../../etc/passwd"),
    "path-arrays-dotdot": _set("ndarray", "file", "arrays/../manifest.json"),
    "path-absolute": _set("ndarray", "file", "/etc/passwd"),
    "path-missing": _set("ndarray", "file", "arrays/99999.npy"),
    "path-not-a-string": _set("tensor", "file", ["arrays/0.npy"]),
    "unknown-kind": _set("tuple", "__kind__", "pickle"),
    "kind-not-a-string": _set("tuple", "__kind__", 7),
    "kind-dunder-import": _set("dict", "__kind__", "__import__"),
    "items-not-a-list": _set("tuple", "items", {"a": 1}),
    "dict-items-not-pairs": _set("dict", "items", [[1, 2, 3]]),
    "dict-unhashable-key": _set("dict", "items", [[[1, 2], 3]]),
    "estimator-eval": _set("estimator", "class", "builtins.eval"),
    "estimator-class-not-a-string": _set("estimator", "class", ["sklearn"]),
    "object-os-system": _set("object", "class", "os.system"),
    "object-args-not-a-list": _set("object", "args", 5, _is_tree),
    "tree-negative-count": _set("object", "args", [-5, [2], 1], _is_tree),
    "ref-subprocess": _set("ref", "path", "subprocess.Popen"),
    "skorch-class": _set("skorch", "class", "skorch.NeuralNet"),
    "skorch-device": lambda m: _first(m, "skorch")["params"].update(device="nowhere"),
    "skorch-params-not-a-dict": _set("skorch", "params", {"device": "cpu"}),
    # A file must not choose code to run: torch.compile and its options
    # (a compiler to call, a folder to write), callbacks, unknown parameters.
    "skorch-compile": lambda m: _first(m, "skorch")["params"].update(
        compile=True, compile__backend="inductor"
    ),
    "skorch-compile-options": lambda m: _first(m, "skorch")["params"].update(
        compile__options={"__kind__": "dict", "items": [["cpp.cxx", "/bin/sh"]]}
    ),
    "skorch-callbacks": lambda m: _first(m, "skorch")["params"].update(
        callbacks__print_log__sink="x"
    ),
    "skorch-unknown-param": lambda m: _first(m, "skorch")["params"].update(evil=1),
    "skorch-dataset": lambda m: _first(m, "skorch")["params"].update(
        dataset={"__kind__": "ref", "path": "torch.utils.data.DataLoader"}
    ),
    # A tiny file must not make the loader build a huge network first.
    "skorch-huge-module": lambda m: _first(m, "skorch")["params"].update(
        module__head_hidden={"__kind__": "tuple", "items": [10**6]}
    ),
    "state-shadows-a-method": _state("estimator", "predict_proba", 1),
    "state-shadows-get-params": _state("estimator", "get_params", 1),
    "root-a-class": _replace_root(
        {"__kind__": "ref", "path": "sksiam.classification.CNNClassifier"}
    ),
    "format-version-bool": _manifest_key("format_version", True),
    "format-version-float": _manifest_key("format_version", 1.0),
    "params-not-a-dict": _set("estimator", "params", [1, 2]),
    "state-dunder-class": _state("estimator", "__class__", "x"),
    "state-bad-name": _state("estimator", "not an identifier", 1),
    "duplicate-id": _duplicate_id,
    "memo-undefined": _set("memo", "id", 10**9),
    "memo-string-id": _set("memo", "id", "0"),
    "scalar-object-dtype": _set("scalar", "dtype", "|O"),
    "scalar-datetime": _set("scalar", "dtype", "<M8[ns]"),
    "scalar-bad-value": _set("scalar", "value", {"__kind__": "tuple", "items": []}),
    "float-bad-value": _set(
        "tuple", "items", [{"__kind__": "float", "value": "1e999"}]
    ),
    "object-array-negative": _object_array([-1, -2], 2),
    "object-array-huge": _object_array([10**12], 3),
    "object-array-shape-mismatch": _object_array([2, 2], 3),
    "state-dict-not-tensor": _set("state_dict", "items", [["weight", 1.0]]),
    "state-dict-extra-weight": lambda m: _first(m, "state_dict")["items"].append(
        ["bogus.weight", _first(m, "tensor")]
    ),
    "optimizer-state-garbage": _set("skorch", "optimizer_state", [1, 2, 3]),
    "history-not-a-list": _set("skorch", "history", {"__kind__": "tuple", "items": []}),
    "root-string": _replace_root("hello"),
    "root-list": _replace_root([1, 2]),
    "root-missing": _drop_root,
    "format-version": _manifest_key("format_version", 2),
    "sksiam-version": _manifest_key("versions", {"sksiam": "99.1"}),
    "versions-missing": _manifest_key("versions", None),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_manifest(case, model_file, tmp_path):
    src, _, _, _ = model_file
    with zipfile.ZipFile(src) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    manifest = json.loads(members["manifest.json"])
    HOSTILE[case](manifest)
    members["manifest.json"] = json.dumps(manifest).encode()
    path = tmp_path / "hostile.skm"
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    _assert_refused(path)


@pytest.mark.parametrize(
    "manifest",
    [
        b"\xff\xfe not utf-8",
        b"[" * 100_000,
        b'{"format": "sksiam-model", "n": ' + b"9" * 5000 + b"}",
        b"[]",
    ],
    ids=["not-utf8", "deep-nesting", "huge-int", "a-list"],
)
def test_unreadable_manifest(manifest, model_file, tmp_path):
    path = tmp_path / "manifest.skm"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("manifest.json", manifest)
    _assert_refused(path)


def test_a_manifest_larger_than_it_declares_is_read_no_further(model_file, tmp_path):
    """Valid JSON then 64 MB of spaces, its header patched to the JSON's size:
    the reader stops at the declared size instead of inflating it all."""
    import struct
    import tracemalloc
    import zlib

    src, _, _, _ = model_file
    with zipfile.ZipFile(src) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    real = members["manifest.json"]
    path = tmp_path / "bomb.skm"
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            if name == "manifest.json":
                info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                archive.writestr(info, real + b" " * (64 << 20))
            else:
                archive.writestr(name, data)
    data = bytearray(path.read_bytes())
    name = b"manifest.json"
    for signature, crc_at, size_at, name_at in (
        (b"PK\x03\x04", 14, 22, 30),
        (b"PK\x01\x02", 16, 24, 46),
    ):
        i = data.find(signature)
        while data[i + name_at : i + name_at + len(name)] != name:
            i = data.find(signature, i + 1)
        struct.pack_into("<I", data, i + crc_at, zlib.crc32(real))
        struct.pack_into("<I", data, i + size_at, len(real))
    path.write_bytes(bytes(data))
    with zipfile.ZipFile(path) as archive:
        assert archive.getinfo("manifest.json").file_size == len(real)
    tracemalloc.start()
    try:
        load(path, max_bytes=10**7)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # The declared sizes, not the 64 MB the entry would inflate to.
    assert peak < 16 << 20
