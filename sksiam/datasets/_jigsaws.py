"""Loader for the JIGSAWS kinematics and the consensus executional-error labels."""

import codecs
import csv
import gzip
import hashlib
import io
import os
import re
import tempfile
import warnings
import zlib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.utils._param_validation import validate_params

from ..utils import KINEMATICS, KINEMATICS_FEATURE_NAMES, natural_sort_key
from ._common import (
    ERROR_MODES,
    FRAME_COLUMNS,
    MissingKinematicsWarning,
    make_bunch,
)
from ._text import NumberError, parse_fixed_decimal, plain_floats, split_fields

__all__ = ["get_data_home", "load_jigsaws"]

#: Tasks that have consensus error labels, with the folder suffix of their labels.
TASKS = {"Needle_Passing": "needle_passing", "Suturing": "suturing"}

_N_COLUMNS = len(KINEMATICS_FEATURE_NAMES)
_LABEL = "label_err1_nor0"
_CLIP_COLUMNS = ("files", "name")
_SKILLS = ("N", "I", "E")

# Token of an Error_specific file name (lower case, underscores removed) -> column.
_MODE_TOKENS = {
    "attempts": "error_multiple_attempts",
    "multipleattempts": "error_multiple_attempts",
    "outofview": "error_out_of_view",
    "needledrop": "error_needle_drop",
    "drop": "error_needle_drop",
    "position": "error_needle_position",
    "needleposition": "error_needle_position",
    "curve": "error_needle_curve",
    "needlecurve": "error_needle_curve",
}

# "Suturing_B001_80_219.avi", "NeedlePassing_B001_166_586.avi", possibly behind a path.
_CLIP_RE = re.compile(
    r"(?P<task>[A-Za-z_]+?)_(?P<surgeon>[A-Za-z])(?P<number>\d{3})"
    r"_(?P<start>\d+)_(?P<end>\d+)\.avi"
)
_TRIAL_RE = re.compile(r"(?P<task>[A-Za-z_]+)_(?P<surgeon>[A-Za-z])(?P<number>\d{3})")
_GESTURE_RE = re.compile(r"(?<![A-Za-z0-9])G(\d+)(?![0-9])")

_LAYOUT = (
    "expected <data_home>/<Task>/kinematics/AllGestures/<Task>_<Surgeon><NNN>.txt "
    "(or .txt.gz), <data_home>/<Task>/meta_file_<Task>.txt and "
    "<data_home>/error_labels/Consensus_error_labels_<task>/error_*_G<n>.csv "
    "(task folders: Suturing, Needle_Passing)"
)

_CACHE_VERSION = "1"


@validate_params(
    {"data_home": [str, os.PathLike, None]}, prefer_skip_nested_validation=True
)
def get_data_home(data_home=None):
    """Return the folder of the JIGSAWS copy that :func:`load_jigsaws` reads.

    Parameters
    ----------
    data_home : str or path-like, default=None
        The folder. When None, the environment variable ``SKSIAM_DATA_HOME``
        if set, else ``~/sksiam_data/JIGSAWS``.

    Returns
    -------
    data_home : pathlib.Path
        The folder (not checked for existence).

    Examples
    --------
    >>> from sksiam.datasets import get_data_home
    >>> str(get_data_home("/data/JIGSAWS"))
    '/data/JIGSAWS'
    """
    if data_home is None:
        data_home = os.environ.get("SKSIAM_DATA_HOME") or Path(
            "~", "sksiam_data", "JIGSAWS"
        )
    return Path(data_home).expanduser()


def _source_of_home(data_home):
    if data_home is not None:
        return "data_home argument"
    if os.environ.get("SKSIAM_DATA_HOME"):
        return "SKSIAM_DATA_HOME"
    return "default location"


# --------------------------------------------------------------------- layout


def _unique_names(names, expected):
    """`names` (one name or an iterable of them) as a list without repeats.

    `expected` starts the TypeError raised for anything else.
    """
    if isinstance(names, str):
        names = [names]
    try:
        return list(dict.fromkeys(names))
    except TypeError:
        raise TypeError(f"{expected}; got {names!r}.") from None


def _check_tasks(tasks):
    tasks = _unique_names(tasks, "tasks must be a task name or a list of them")
    if not tasks:
        raise ValueError(f"tasks is empty; choose one or more of {sorted(TASKS)}.")
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise ValueError(
            f"Unknown task(s) {unknown}; valid tasks (those with consensus error "
            f"labels) are {sorted(TASKS)}."
        )
    return tasks


def _task_paths(home, task):
    return {
        "kinematics": home / task / "kinematics" / "AllGestures",
        "meta": home / task / f"meta_file_{task}.txt",
        "labels": home / "error_labels" / f"Consensus_error_labels_{TASKS[task]}",
    }


def _check_layout(home, source, tasks):
    if not home.is_dir():
        raise FileNotFoundError(
            f"JIGSAWS data not found: {str(home)!r} ({source}) is not a folder; "
            f"{_LAYOUT}. Pass data_home= or set SKSIAM_DATA_HOME."
        )
    for task in tasks:
        for kind, path in _task_paths(home, task).items():
            ok = path.is_file() if kind == "meta" else path.is_dir()
            if not ok:
                raise FileNotFoundError(
                    f"JIGSAWS layout not found in {str(home)!r} ({source}): missing "
                    f"{str(path)!r}; {_LAYOUT}."
                )


# ------------------------------------------------------------------ meta file


def _read_meta(path, task):
    """trial -> skill letter, from `task`'s tab separated meta file."""
    skills = {}
    # utf-8-sig: a byte-order mark (Windows editors' UTF-8) is not a trial name.
    text = path.read_text(encoding="utf-8-sig", errors="replace")
    for lineno, line in enumerate(text.splitlines(), 1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) < 2 or fields[1] not in _SKILLS:
            raise ValueError(
                f"{path}, line {lineno}: expected '<trial> <skill N/I/E> <GRS> ...', "
                f"got {line.strip()[:80]!r}."
            )
        if fields[0] in skills:
            raise ValueError(f"{path}, line {lineno}: trial {fields[0]!r} twice.")
        m = _TRIAL_RE.fullmatch(fields[0])
        if m is not None and m["task"] != task:
            # Merged over the tasks, it would replace that trial's own level.
            raise ValueError(
                f"{path}, line {lineno}: trial {fields[0]!r} is not a {task} trial; "
                f"its skill level belongs in meta_file_{m['task']}.txt."
            )
        skills[fields[0]] = fields[1]
    return skills


# ----------------------------------------------------------------- kinematics


def _kinematics_files(folder, task):
    """trial -> path of its kinematics file (.txt or .txt.gz)."""
    files = {}
    for path in sorted(folder.iterdir()):
        name = path.name
        if name.startswith("."):
            # Hidden files: macOS's "._<name>" resource forks, editors' swap files.
            continue
        # Any case: a copy made on Windows may spell the suffix ".TXT".
        if name.lower().endswith(".txt.gz"):
            trial = name[: -len(".txt.gz")]
        elif name.lower().endswith(".txt"):
            trial = name[: -len(".txt")]
        else:
            continue
        m = _TRIAL_RE.fullmatch(trial)
        if m is None or m["task"] != task:
            raise ValueError(
                f"{path}: kinematics file name not understood; expected "
                f"{task}_<Surgeon><NNN>.txt or .txt.gz, e.g. {task}_B001.txt."
            )
        if trial in files:
            raise ValueError(
                f"Trial {trial} has two kinematics files, {files[trial].name} and "
                f"{name}, in {folder}; keep one."
            )
        files[trial] = path
    return files


def _read_bytes(path):
    raw = path.read_bytes()
    if path.name.lower().endswith(".gz"):
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError, zlib.error) as exc:
            raise ValueError(f"{path}: cannot decompress ({exc}).") from exc
    return raw


def _diagnose(path, raw):
    """Find the first bad line of a kinematics file and raise about it.

    Only called when the parsers refused the file, so it may be slow; it reads
    the values as strictly as they do (a no-break space, or an underscore that
    ``float()`` would take, is named, not passed over).
    """
    n_lines, blank = 0, None
    # The parsers read a file that starts with a byte-order mark (pandas drops
    # it): it is not the bad value of line 1.
    raw = raw.removeprefix(codecs.BOM_UTF8)
    # Bytes' splitlines: the parsers' line ends only (str's also splits at
    # \x0b, \x85, U+2028, ..., which would shift the line numbers).
    for lineno, line in enumerate(raw.splitlines(), 1):
        fields = split_fields(line.decode("utf-8", errors="replace"))
        if not fields:
            blank = blank or lineno
            continue
        if blank is not None:
            raise ValueError(
                f"{path}, line {blank}: an empty line before the frames end (the "
                "file holds one frame a line, so every later frame would move up "
                "one); remove it."
            )
        n_lines += 1
        try:
            # Before the count: a no-break space joins two values into one.
            values = plain_floats(fields)
        except NumberError as exc:
            raise ValueError(
                f"{path}, line {lineno}, column {exc.index + 1}: {exc}."
            ) from None
        if len(fields) != _N_COLUMNS:
            raise ValueError(
                f"{path}, line {lineno}: expected {_N_COLUMNS} whitespace-separated "
                f"values (the JIGSAWS kinematics layout), got {len(fields)}."
            )
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            col = int(bad[0])
            raise ValueError(
                f"{path}, line {lineno}, column {col + 1}: non-finite value "
                f"{fields[col]!r}."
            )
    if n_lines == 0:
        raise ValueError(f"{path}: the kinematics file holds no data line.")
    raise ValueError(f"{path}: could not be parsed as kinematics ({_LAYOUT}).")


def _parse_kinematics(path):
    raw = _read_bytes(path)
    arr = parse_fixed_decimal(raw, _N_COLUMNS)
    if arr is not None:
        return arr
    try:
        # Not fixed-width: pandas' C engine; anything odd
        # (short lines come back as NaN) is diagnosed line by line below.
        # Blank lines at the end are allowed; any other one comes back as a
        # row of NaN, for the diagnosis (skipped, it would shift the frames).
        arr = pd.read_csv(
            io.BytesIO(raw.rstrip()),
            sep=r"\s+",
            header=None,
            dtype=np.float64,
            engine="c",
            skip_blank_lines=False,
        ).to_numpy()
    except (ValueError, pd.errors.EmptyDataError):
        _diagnose(path, raw)
    if arr.ndim != 2 or arr.shape[1] != _N_COLUMNS or not np.isfinite(arr).all():
        _diagnose(path, raw)
    return np.ascontiguousarray(arr)


def _cache_dir(cache):
    if cache is False or cache is None:
        return None
    if cache is True:
        root = os.environ.get("SKSIAM_CACHE") or Path("~", ".cache", "sksiam")
        return Path(root).expanduser() / "jigsaws"
    return Path(cache).expanduser()


def _cache_path(cache_dir, path):
    st = path.stat()
    key = f"{_CACHE_VERSION}|{path.resolve()}|{st.st_size}|{st.st_mtime_ns}"
    digest = hashlib.sha256(key.encode()).hexdigest()[:32]
    return cache_dir / f"{path.name.split('.')[0]}-{digest}.npy"


def _load_kinematics(path, cache_dir):
    target = None
    if cache_dir is not None:
        try:
            target = _cache_path(cache_dir, path)
            arr = np.load(target, allow_pickle=False)
            if arr.dtype == np.float64 and arr.ndim == 2 and arr.shape[1] == _N_COLUMNS:
                return arr
        except (OSError, ValueError, EOFError):
            pass  # no entry or a damaged one: parse the file
    arr = _parse_kinematics(path)
    if target is not None:
        # A cache that cannot be written (read-only home, full disk) only costs
        # speed, so failures are ignored; os.replace keeps entries whole.
        try:
            cache_dir.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=cache_dir, suffix=".tmp")
            try:
                with os.fdopen(fd, "wb") as fh:
                    np.save(fh, arr, allow_pickle=False)
                os.replace(tmp, target)
            except BaseException:
                os.unlink(tmp)
                raise
        except OSError:
            pass
    return arr


def _load_all_kinematics(paths, cache_dir):
    names = list(paths)
    # zlib and the pandas tokenizer release the GIL, so threads help.
    n_workers = max(1, min(4, os.cpu_count() or 1, len(names)))
    with ThreadPoolExecutor(n_workers) as pool:
        arrays = list(pool.map(lambda n: _load_kinematics(paths[n], cache_dir), names))
    out = {}
    for name, arr in zip(names, arrays, strict=True):
        arr.setflags(write=False)
        out[name] = arr
    return out


# ---------------------------------------------------------------- label files


def _label_files(folder, include_drafts):
    """The consensus files (one per gesture) and the Error_specific ones."""
    main, modes, drafts = [], [], []
    for path in _csv_files(folder):
        (drafts if _is_draft(path) else main).append(path)
    specific = folder / "Error_specific"
    if specific.is_dir():
        for path in _csv_files(specific):
            if _is_draft(path) and not include_drafts:
                drafts.append(path)
            else:
                modes.append(path)
    if not main:
        raise FileNotFoundError(
            f"No consensus error-label file (error_*_G<n>.csv) in {str(folder)!r}; "
            f"{_LAYOUT}."
        )
    return main, modes, drafts


def _csv_files(folder):
    """The label files of `folder`: ``.csv`` in any case, hidden files skipped.

    A copy made on Windows may spell the suffix ``.CSV``; macOS leaves
    ``._<name>.csv`` resource forks beside the files, which are not labels.
    """
    return sorted(
        path
        for path in folder.iterdir()
        if path.suffix.lower() == ".csv"
        and not path.name.startswith(".")
        and path.is_file()
    )


def _is_draft(path):
    return path.stem.upper().endswith("_DRAFT")


def _gesture_of(path):
    found = _GESTURE_RE.findall(path.stem)
    if len(found) != 1:
        raise ValueError(
            f"{path}: cannot tell the gesture from the file name; expected one "
            "token like 'G3' (e.g. error_S_G3.csv, G3_OutofView.csv)."
        )
    return f"G{int(found[0])}"


def _mode_of(path, gesture):
    stem = re.sub(r"_DRAFT$", "", path.stem, flags=re.IGNORECASE)
    rest = stem.split(gesture, 1)[-1] if gesture in stem else stem
    token = rest.replace("_", "").replace("-", "").lower()
    if token not in _MODE_TOKENS:
        known = sorted({k for k in _MODE_TOKENS})
        raise ValueError(
            f"{path}: unknown error mode {rest.strip('_')!r} in the file name; "
            f"known modes: {known}."
        )
    return _MODE_TOKENS[token]


def _normalise_task(name):
    key = name.replace("_", "").lower()
    for task in TASKS:
        if task.replace("_", "").lower() == key:
            return task
    return None


def _read_label_file(path, task, *, allow_missing):
    """One label CSV -> list of dicts (trial, surgeon, supertrial, start, end,
    label, where), ``where`` being "file, line n" (line 1 is the header).

    The csv module rather than pandas: these files are small, and per-file
    pandas overhead dominated the whole load.
    """
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            table = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f"{path}: not a readable CSV label file ({exc}).") from exc
    header = [h.strip() for h in table[0]] if table else []
    both = [c for c in _CLIP_COLUMNS if c in header]
    if len(both) > 1:
        raise ValueError(
            f"{path}: the header has both clip columns {both}; keep one, so that "
            "every row names its clip once."
        )
    clip_col = next((header.index(c) for c in _CLIP_COLUMNS if c in header), None)
    if clip_col is None or _LABEL not in header:
        raise ValueError(
            f"{path}: expected a header with a clip column ('files' or 'name') and "
            f"a {_LABEL!r} column; got columns {header}."
        )
    label_col = header.index(_LABEL)
    records = []
    for lineno, row in enumerate(table[1:], 2):
        where = f"{path}, line {lineno}"
        if not any(cell.strip() for cell in row):
            continue  # an empty trailing row
        extra = [c for c in row[len(header) :] if c.strip()]
        if extra:
            raise ValueError(
                f"{where}: {len(row)} cells, but the header has {len(header)} "
                f"columns; the cells beyond it ({extra[:3]}) would be ignored "
                "(a shifted label?)."
            )
        cells = row + [""] * (len(header) - len(row))
        clip, label = cells[clip_col].strip(), cells[label_col].strip()
        base = re.split(r"[\\/]", clip)[-1]
        m = _CLIP_RE.fullmatch(base)
        if m is None:
            raise ValueError(
                f"{where}: cannot parse the clip name {clip!r}; expected "
                "'<Task>_<Surgeon><NNN>_<start>_<end>.avi', e.g. "
                "'Suturing_B001_80_219.avi'."
            )
        clip_task = _normalise_task(m["task"])
        if clip_task != task:
            raise ValueError(
                f"{where}: clip {base!r} names task {m['task']!r}, but the file is "
                f"in the {task} label folder."
            )
        start, end = int(m["start"]), int(m["end"])
        if start < 1 or end < start:
            raise ValueError(
                f"{where}: clip {base!r} has frames {start}..{end}; expected "
                "1 <= start <= end (1-based, inclusive)."
            )
        if label in ("0", "0.0"):
            value = 0
        elif label in ("1", "1.0"):
            value = 1
        elif label == "" and allow_missing:
            value = None
        else:
            expected = "0, 1 or empty" if allow_missing else "0 or 1"
            raise ValueError(f"{where}: {_LABEL} is {label!r}; expected {expected}.")
        surgeon = m["surgeon"].upper()
        records.append(
            {
                "trial": f"{task}_{surgeon}{m['number']}",
                "surgeon": surgeon,
                "supertrial": int(m["number"]),
                "start": start,
                "end": end,
                "label": value,
                "where": where,
            }
        )
    return records


def _key(record):
    return record["trial"], record["start"], record["end"]


def _index_records(records, what):
    """key -> record, raising on a duplicate instance."""
    index = {}
    for rec in records:
        other = index.setdefault(_key(rec), rec)
        if other is not rec:
            raise ValueError(
                f"Duplicate {what} {rec['trial']} frames {rec['start']}..{rec['end']}:"
                f" {other['where']} and {rec['where']}."
            )
    return index


def _check_overlaps(records):
    previous = None
    for rec in sorted(records, key=_key):
        if (
            previous is not None
            and previous["trial"] == rec["trial"]
            and rec["start"] <= previous["end"]
        ):
            raise ValueError(
                f"Overlapping gesture instances in trial {rec['trial']}: frames "
                f"{previous['start']}..{previous['end']} ({previous['where']}) and "
                f"{rec['start']}..{rec['end']} ({rec['where']})."
            )
        previous = rec


def _read_task_labels(folder, task, include_drafts):
    """The label records of one task, error modes filled in (None = NA)."""
    main_files, mode_files, drafts = _label_files(folder, include_drafts)
    records, seen = [], {}
    for path in main_files:
        gesture = _gesture_of(path)
        if gesture in seen:
            raise ValueError(
                f"Two consensus label files for {task} {gesture}: {seen[gesture]} "
                f"and {path}."
            )
        seen[gesture] = path
        rows = _read_label_file(path, task, allow_missing=False)
        if not rows:
            raise ValueError(
                f"{path}: the consensus label file holds no label row (a header "
                f"only); its gesture {gesture} would be lost without a word. Restore "
                "the file or remove it."
            )
        for rec in rows:
            rec.update(task=task, gesture=gesture, error=rec.pop("label"))
            rec.update(dict.fromkeys(ERROR_MODES))
            records.append(rec)
    index = _index_records(records, "gesture instance")
    _check_overlaps(records)

    filled = {}
    for path in mode_files:
        gesture = _gesture_of(path)
        mode = _mode_of(path, gesture)
        if gesture not in seen:
            raise ValueError(
                f"{path}: per-mode labels for {task} {gesture}, which has no "
                f"consensus label file in {folder}."
            )
        if (gesture, mode) in filled:
            raise ValueError(
                f"Two label files for {task} {gesture} {mode}: "
                f"{filled[gesture, mode]} and {path}."
            )
        filled[gesture, mode] = path
        part = _read_label_file(path, task, allow_missing=True)
        _index_records(part, f"row in {path.name} for")
        for rec in part:
            target = index.get(_key(rec))
            if target is None or target["gesture"] != gesture:
                raise ValueError(
                    f"{rec['where']}: instance {rec['trial']} frames "
                    f"{rec['start']}..{rec['end']} is not in the consensus file "
                    f"{seen[gesture]}."
                )
            target[mode] = rec["label"]
    return records, [*main_files, *mode_files], drafts


# --------------------------------------------------------------------- loader


@validate_params(
    {
        "data_home": [str, os.PathLike, None],
        "tasks": [str, list, tuple],
        "gestures": [str, list, tuple, None],
        "return_X_y": ["boolean"],
        "include_drafts": ["boolean"],
        "cache": ["boolean", str, os.PathLike, None],
    },
    prefer_skip_nested_validation=True,
)
def load_jigsaws(
    data_home=None,
    *,
    tasks=("Suturing", "Needle_Passing"),
    gestures=None,
    return_X_y=False,
    include_drafts=False,
    cache=False,
):
    """Load the JIGSAWS kinematics with the consensus executional-error labels.

    One row per labelled gesture instance, with its slice of the trial's
    76-column kinematics; see the ``DESCR`` of the result for the columns, the
    label-file variants understood and the error-mode mapping.

    Parameters
    ----------
    data_home : str or path-like, default=None
        Folder of the JIGSAWS copy (see :func:`get_data_home`): it must hold
        ``<Task>/kinematics/AllGestures/<trial>.txt`` (or ``.txt.gz``),
        ``<Task>/meta_file_<Task>.txt`` and
        ``error_labels/Consensus_error_labels_<task>/`` with the label CSVs.
    tasks : str or sequence of str, default=("Suturing", "Needle_Passing")
        Tasks to load; those with error labels are "Suturing" and
        "Needle_Passing".
    gestures : str or sequence of str, default=None
        Keep only these gestures (e.g. ``["G1", "G2"]``); None keeps all.
        ``trials`` always holds the whole trials.
    return_X_y : bool, default=False
        If True, return ``(data, target)`` instead of the Bunch.
    include_drafts : bool, default=False
        Whether label files whose name ends in ``_DRAFT`` are read. The only
        one in the consensus release, ``error_S_G3_curve_DRAFT.csv``, is the
        sole source of ``error_needle_curve``, which is therefore all NA unless
        this is True. A draft never changes ``error``.
    cache : bool or str or path-like, default=False
        On-disk cache of the parsed kinematics, keyed on each file's path,
        size and modification time (a changed file is parsed again). True uses
        ``$SKSIAM_CACHE`` or ``~/.cache/sksiam/jigsaws``, a path uses that
        folder, False reads the text files every time. Off by default: parsing
        all 66 trials takes about 1.5 s, while the cache takes about 130 MB of
        disk and its first, writing, load is slower than parsing on a slow
        disk; it pays off on fast disks and repeated loads. An unwritable
        cache folder is ignored.

    Returns
    -------
    bunch : :class:`~sklearn.utils.Bunch`
        With attributes:

        - ``frame``: DataFrame, one row per gesture instance that has
          kinematics, sorted by task, trial and start, with columns
          ``trial, task, surgeon, supertrial, skill, gesture, start, end,
          error``, the error modes and ``kinematics``;
        - ``data``: ``frame`` without ``error``; ``target``: ``frame["error"]``;
        - ``target_names``: ``["normal", "erroneous"]``;
        - ``feature_names``: the 76 kinematics column names;
        - ``error_modes``: the names of the error-mode columns;
        - ``trials``: dict trial name -> read-only float64 array
          ``(n_frames, 76)`` of every trial of the loaded tasks;
        - ``missing``: the label rows whose trial has no kinematics (same
          columns as ``frame`` less ``kinematics``);
        - ``DESCR``: description of the dataset.

    (data, target) : tuple
        If `return_X_y` is True.

    Warns
    -----
    MissingKinematicsWarning
        Once, naming the labelled trials that have no kinematics file and how
        many instances were left out (they are in ``bunch.missing``).

    Raises
    ------
    FileNotFoundError
        If `data_home` or part of the expected layout does not exist.
    ValueError
        For an unknown task or gesture and for malformed files (the message
        names the file and line).

    Examples
    --------
    >>> from sksiam.datasets import load_jigsaws
    >>> bunch = load_jigsaws("/path/to/JIGSAWS")  # doctest: +SKIP
    >>> bunch.frame[["trial", "gesture", "start", "end", "error"]].head(2)
    ... # doctest: +SKIP
                     trial gesture  start  end  error
    0  Needle_Passing_B001      G1    166  586      1
    1  Needle_Passing_B001      G2    587  794      1
    >>> bunch.frame.kinematics[0].shape  # doctest: +SKIP
    (421, 76)
    """
    home = get_data_home(data_home)
    source = _source_of_home(data_home)
    tasks = _check_tasks(tasks)
    gesture_filter = _check_gesture_arg(gestures)
    _check_layout(home, source, tasks)
    cache_dir = _cache_dir(cache)

    labels, paths, skills, read_files, drafts = [], {}, {}, [], []
    metas, kin_dirs = {}, {}
    for task in tasks:
        where = _task_paths(home, task)
        metas[task], kin_dirs[task] = where["meta"], where["kinematics"]
        task_skills = _read_meta(where["meta"], task)
        files = _kinematics_files(where["kinematics"], task)
        if not files:
            raise FileNotFoundError(
                f"No kinematics file (*.txt or *.txt.gz) in "
                f"{str(where['kinematics'])!r}; {_LAYOUT}."
            )
        task_labels, used, skipped = _read_task_labels(
            where["labels"], task, include_drafts
        )
        labels += task_labels
        paths.update(files)
        skills.update(task_skills)
        read_files += used
        drafts += skipped
    labels = pd.DataFrame(labels, columns=[*FRAME_COLUMNS[:-1], "where"])

    if gesture_filter is not None:
        available = sorted(set(labels["gesture"]), key=natural_sort_key)
        absent = [g for g in gesture_filter if g not in available]
        if absent:
            raise ValueError(
                f"No labelled instance of gesture(s) {absent} in tasks {tasks}; "
                f"valid gestures: {available}."
            )
        labels = labels[labels["gesture"].isin(gesture_filter)]

    lacking_meta = sorted(set(labels["trial"]) - set(skills))
    has_kin = labels["trial"].isin(paths)
    lacking_meta_kin = [t for t in lacking_meta if t in paths]
    if lacking_meta_kin:
        task_of = dict(zip(labels["trial"], labels["task"], strict=True))
        files = sorted({str(metas[task_of[t]]) for t in lacking_meta_kin})
        raise ValueError(
            f"{len(lacking_meta_kin)} labelled trial(s) have no line in their meta "
            f"file {', '.join(files)}, so their skill level is unknown: "
            f"{lacking_meta_kin[:5]}{' ...' if len(lacking_meta_kin) > 5 else ''}."
        )
    labels["skill"] = labels["trial"].map(skills)

    trials = _load_all_kinematics(paths, cache_dir)

    missing = labels[~has_kin]
    present = labels[has_kin]
    if len(missing):
        counts = missing.groupby("trial").size()
        names = ", ".join(f"{t} ({n} instances)" for t, n in counts.items())
        task_of = dict(zip(missing["trial"], missing["task"], strict=True))
        # A file of the trial under another name (.gz, .dat) is not read.
        misnamed = [
            f.name
            for t in counts.index
            for f in sorted(kin_dirs[task_of[t]].glob(f"{t}*"))
            if f.is_file()
        ]
        hint = (
            f" {kin_dirs[task_of[counts.index[0]]]} holds {misnamed[:3]}, not read: "
            "a kinematics file is named <trial>.txt or <trial>.txt.gz."
            if misnamed
            else ""
        )
        warnings.warn(
            f"{len(counts)} labelled trial(s) have no kinematics file and were "
            f"left out: {names}; {len(missing)} labelled gesture instances in all. "
            "They are listed in bunch.missing and counted by "
            f"sksiam.datasets.summarize.{hint}",
            MissingKinematicsWarning,
            # load_jigsaws' caller, past validate_params' wrapper.
            stacklevel=3,
        )

    n_frames = present["trial"].map({t: len(a) for t, a in trials.items()})
    past = present[present["end"] > n_frames]
    if len(past):
        row = past.iloc[0]
        raise ValueError(
            f"{row['where']}: instance {row.trial} frames {row.start}..{row.end} runs "
            f"past the end of its kinematics ({n_frames.loc[past.index[0]]} frames "
            f"in {paths[row.trial]}); {len(past)} such label row(s)."
        )
    present = present.assign(
        **{
            KINEMATICS: [
                trials[t][s - 1 : e]
                for t, s, e in zip(
                    present["trial"], present["start"], present["end"], strict=True
                )
            ]
        }
    )
    bunch = make_bunch(
        present[list(FRAME_COLUMNS)],
        trials,
        missing[list(FRAME_COLUMNS[:-1])],
        _describe(home, tasks, read_files, drafts, include_drafts),
    )
    if return_X_y:
        return bunch.data, bunch.target
    return bunch


def _check_gesture_arg(gestures):
    if gestures is None:
        return None
    gestures = _unique_names(
        gestures, "gestures must be None, a gesture name or a list of them"
    )
    bad = [g for g in gestures if not isinstance(g, str)]
    if bad or not gestures:
        raise ValueError(
            f"gestures must be gesture names such as 'G1'; got {gestures!r}."
        )
    return gestures


_DESCR = """\
JIGSAWS kinematics with consensus executional-error labels
==========================================================

JHU-ISI Gesture and Skill Assessment Working Set (Gao et al., 2014): dry-lab
trials performed with a da Vinci robot, kinematics recorded at 30 Hz, 76
values per frame (master left MTML, master right MTMR, patient-side left PSML,
patient-side right PSMR; per manipulator: position xyz, rotation matrix
R11..R33 row-major, linear velocity xyz, rotational velocity xyz, gripper
angle). Error labels: consensus labels of Hutchinson et al. (2021), one label
per gesture instance (1 = erroneous). Trial names are
<Task>_<Surgeon><NNN>; the trial number NNN is the supertrial.

Loaded from: {home}
Tasks: {tasks}

frame columns
-------------
trial        trial name, e.g. Suturing_B001
task         Suturing or Needle_Passing
surgeon      surgeon letter (B..I)
supertrial   trial number (int, 1..5 in JIGSAWS)
skill        self-reported skill level from the meta file (N, I, E)
gesture      gesture class, e.g. G1
start, end   1-based inclusive frame numbers, as in the label file names
error        consensus executional-error label (0 normal, 1 erroneous)
error_*      per-mode labels (pandas Int8: 0, 1 or <NA> = not labelled)
kinematics   float64 array (end - start + 1, 76): rows start-1 .. end-1 of
             the trial's kinematics file (a read-only view into bunch.trials)

Error modes (Error_specific files; the name after the gesture picks the column)
-------------------------------------------------------------------------------
error_multiple_attempts  Suturing *_attempts
error_out_of_view        Suturing *_outofview, Needle Passing *_OutofView
error_needle_drop        Suturing *_needledrop, Needle Passing *_Needledrop
error_needle_position    Suturing *_position, Needle Passing *_needle_position
                         (the mode Li et al. 2022, Table II, call "needle
                         orientation")
error_needle_curve       Suturing error_S_G3_curve_DRAFT (needle not driven
                         along its curve); a draft, read only when
                         include_drafts=True, otherwise all <NA>
A mode is <NA> for gestures without that file and for instances the file
omits. Mode labels are kept as given, even where they disagree with `error`
(e.g. some Needle Passing needle_position rows are 1 where error is 0).

Label-file variants understood
------------------------------
- an unnamed index column plus a 'files' column of absolute clip paths
  (Suturing) or a 'name' column of bare clip names (Needle Passing);
- clip names Needle_Passing_B001_... and NeedlePassing_B001_...;
- Windows (CRLF) and Unix line ends, trailing empty columns, empty cells
  (read as <NA> in mode files only);
- Error_specific files whose name ends in _DRAFT: skipped unless
  include_drafts=True; a consensus file (error_*_G<n>) ending in _DRAFT is
  never read, since a draft never changes `error`.
A label must be 0 or 1; duplicate or overlapping instances, clips outside
their trial, and unparseable clip names are errors that name file and line.

Missing kinematics
------------------
Labelled trials without a kinematics file (in JIGSAWS: Suturing_G001) are left
out of `frame` with one MissingKinematicsWarning; their label rows are in
bunch.missing, and sksiam.datasets.summarize counts them by default, which
reproduces the "Data" rows of Table I of Li et al. (2022).

Files read: {n_read} label files{drafts}.
"""


def _describe(home, tasks, read_files, drafts, include_drafts):
    if drafts:
        skipped = ", ".join(p.name for p in drafts)
        drafts_text = f"; draft files skipped: {skipped}"
    else:
        drafts_text = "; drafts included" if include_drafts else ""
    return _DESCR.format(
        home=home, tasks=", ".join(tasks), n_read=len(read_files), drafts=drafts_text
    )
