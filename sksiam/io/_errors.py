"""What sksiam.io raises and warns."""


class ModelFileError(ValueError):
    """A model file that :func:`sksiam.io.load` refuses to rebuild.

    Raised for a file that is not a sksiam model file or is damaged (a
    truncated or altered archive, an entry that does not decompress), was
    written by another sksiam major.minor version, names a class outside the
    allow-list, holds pickled data, lacks an entry it refers to, or stores
    scikit-learn internals that this scikit-learn cannot read. The message
    names the file, and the entry and why.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from sksiam.io import ModelFileError, load
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "notes.skm"
    >>> _ = path.write_text("not a model")
    >>> try:
    ...     load(path)
    ... except ModelFileError as exc:
    ...     print("not a zip archive" in str(exc), str(path) in str(exc))
    True True
    """


class ModelVersionWarning(UserWarning):
    """A model file written with other versions of sksiam's dependencies.

    The file loads, but scikit-learn, skorch, torch or numpy (or sksiam's
    patch level) differ from the ones that wrote it, so predictions may
    differ slightly.

    Examples
    --------
    A file whose manifest says it was written with another numpy:

    >>> import json, pathlib, tempfile, warnings, zipfile
    >>> from sksiam.io import ModelVersionWarning, load, save
    >>> from sksiam.transformations import Downsample
    >>> path = save(Downsample(3), pathlib.Path(tempfile.mkdtemp()) / "d.skm")
    >>> with zipfile.ZipFile(path) as archive:
    ...     manifest = json.loads(archive.read("manifest.json"))
    >>> manifest["versions"]["numpy"] = "1.0.0"
    >>> with zipfile.ZipFile(path, "w") as archive:
    ...     archive.writestr("manifest.json", json.dumps(manifest))
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     print(load(path).get_params()["factor"])
    3
    >>> [w.category.__name__ for w in caught]
    ['ModelVersionWarning']
    """
