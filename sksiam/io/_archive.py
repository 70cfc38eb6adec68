"""The zip archive of a model file: its entries, written and read.

A model file holds ``manifest.json`` (deflated) and ``arrays/<n>.npy``
(stored). Reading checks sizes before inflating anything, reads arrays
header first with ``allow_pickle`` never involved, and turns every failure of
the archive (a truncated file, a flipped byte, an entry that does not
decompress) into a :class:`ModelFileError` that names the file.
"""

import contextlib
import io
import json
import math
import os
import re
import zipfile

import numpy as np

from ._errors import ModelFileError

FORMAT = "sksiam-model"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
ARRAY_NAME = re.compile(r"arrays/[0-9]+\.npy")
# Fixed zip timestamps: the same model gives the same bytes.
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
# sksiam.io stores arrays uncompressed and deflates only the JSON manifest,
# which compresses about 10x; a member claiming more than this ratio (beyond a
# small allowance) is a decompression bomb, refused before it is inflated.
MAX_RATIO = 100
_RATIO_ALLOWANCE = 1 << 20


def write(path, manifest, arrays):
    """Write the archive at `path` (replaced if it exists), all or nothing.

    The file is written next to the target, then renamed: a failed save
    leaves no half file. ``open`` (unlike ``mkstemp``) gives the file the
    usual permissions. An error opening it names `path`, not the temporary
    file.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{id(arrays)}.tmp")
    try:
        f = open(tmp, "xb")
    except OSError as exc:
        reason = exc.strerror or str(exc)
        if not path.parent.is_dir():
            reason = f"its folder {path.parent} does not exist"
        # OSError(errno, ...) gives the matching subclass (FileNotFoundError, ...).
        raise OSError(
            exc.errno, f"cannot write the model file: {reason}", str(path)
        ) from exc
    try:
        with f, zipfile.ZipFile(f, "w") as archive:
            info = zipfile.ZipInfo(MANIFEST, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, json.dumps(manifest, indent=1, allow_nan=False))
            for name, a in arrays.items():
                buffer = io.BytesIO()
                np.lib.format.write_array(buffer, a, allow_pickle=False)
                info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
                info.compress_type = zipfile.ZIP_STORED  # weights barely compress
                archive.writestr(info, buffer.getvalue())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _check_sizes(archive, path, max_bytes):
    """Refuse members that would inflate far beyond their size on disk."""
    total = 0
    for info in archive.infolist():
        if info.file_size > MAX_RATIO * info.compress_size + _RATIO_ALLOWANCE:
            raise ModelFileError(
                f"{path}: the entry {info.filename} would inflate from "
                f"{info.compress_size} to {info.file_size} bytes (more than "
                f"{MAX_RATIO}x); sksiam.io never writes such entries, so the file "
                "was refused"
            )
        total += info.file_size
    if max_bytes is not None and total > max_bytes:
        raise ModelFileError(
            f"{path}: its entries hold {total} bytes, more than max_bytes={max_bytes}"
        )


def _read_manifest(archive, path):
    try:
        info = archive.getinfo(MANIFEST)
    except KeyError:
        raise ModelFileError(
            f"{path} is not a sksiam model file: it has no {MANIFEST}."
        ) from None
    try:
        # Never more than the declared size: a deflated entry can hold far
        # more than its header says, and archive.read would inflate it all.
        with archive.open(info) as f:
            raw = f.read(info.file_size + 1)
        if len(raw) != info.file_size:
            raise ValueError(
                f"it holds {'more' if len(raw) > info.file_size else 'fewer'} "
                f"bytes than the {info.file_size} its header declares"
            )
    except Exception as exc:  # zlib, CRC, truncation: the archive is damaged
        raise ModelFileError(
            f"{path}: the entry {MANIFEST} is damaged ({type(exc).__name__}: {exc})"
        ) from exc
    try:
        manifest = json.loads(raw)
    except (ValueError, RecursionError) as exc:
        raise ModelFileError(f"{path}: {MANIFEST} is not valid JSON ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise ModelFileError(f"{path}: {MANIFEST} does not describe a {FORMAT} file.")
    version = manifest.get("format_version")
    if type(version) is not int or version != FORMAT_VERSION:
        writer = manifest.get("versions", {})
        writer = writer.get("sksiam") if isinstance(writer, dict) else None
        newer = type(version) is int and version > FORMAT_VERSION
        raise ModelFileError(
            f"{path} uses format version {version!r}"
            + (f", written by sksiam {writer}" if isinstance(writer, str) else "")
            + f"; this sksiam reads version {FORMAT_VERSION}"
            + (": upgrade sksiam to read it." if newer else ".")
        )
    return manifest


@contextlib.contextmanager
def open_model_file(path, max_bytes=None):
    """Open a model file: yield ``(archive, manifest)``, checked for its format.

    Raises FileNotFoundError if there is no file at `path`, ModelFileError if
    it is not an intact sksiam model file (or larger than `max_bytes`).
    """
    if not path.is_file():
        raise FileNotFoundError(f"No sksiam model file at {path}.")
    with open(path, "rb") as f:
        try:
            archive = zipfile.ZipFile(f)
        except zipfile.BadZipFile as exc:
            raise ModelFileError(
                f"{path} is not a sksiam model file (not a zip archive: {exc}). A "
                "joblib/pickle file cannot be read by sksiam.io; load it with "
                "joblib only if you trust its source."
            ) from None
        except Exception as exc:  # a central directory with impossible values
            raise ModelFileError(
                f"{path} is not a sksiam model file (a damaged zip archive: "
                f"{type(exc).__name__}: {exc})"
            ) from exc
        with archive:
            _check_sizes(archive, path, max_bytes)
            yield archive, _read_manifest(archive, path)


def read_array(archive, name, fail, check_header):
    """Read the ``.npy`` entry `name` as a plain array, never unpickling.

    The header comes first: ``check_header(dtype, shape)`` may refuse it
    (calling `fail`), and the data size is checked against it, before any
    memory is allocated for the data. ``fail(what)`` raises the
    ModelFileError; every other failure (a damaged entry) is passed to it.
    """
    fmt = np.lib.format
    try:
        info = archive.getinfo(name)
        with archive.open(info) as f:
            try:
                version = fmt.read_magic(f)
                if version == (1, 0):
                    shape, fortran, dtype = fmt.read_array_header_1_0(f)
                elif version == (2, 0):
                    shape, fortran, dtype = fmt.read_array_header_2_0(f)
                else:
                    raise ValueError(f"unsupported .npy version {version}")
            except ValueError as exc:
                fail(f"the entry {name} is not a .npy array ({exc})")
            if dtype.hasobject:
                fail(
                    f"the entry {name} holds pickled Python objects; sksiam.io never "
                    "unpickles, so the file was refused (it was not written by "
                    "sksiam.io.save, or was tampered with)"
                )
            check_header(dtype, shape)
            size = math.prod(shape) * dtype.itemsize
            left = info.file_size - f.tell()
            if left != size:
                fail(
                    f"the entry {name} holds {left} bytes of data; its header says "
                    f"{size}"
                )
            # Reading to the end of the entry checks its CRC.
            data = f.read(size)
            if len(data) != size:
                fail(f"the entry {name} is truncated")
    except ModelFileError:
        raise
    except Exception as exc:  # zlib, CRC, truncation: the archive is damaged
        fail(f"the entry {name} is damaged ({type(exc).__name__}: {exc})")
    a = np.frombuffer(bytearray(data), dtype=dtype)
    if fortran:
        return a.reshape(shape[::-1]).transpose()
    return a.reshape(shape)
