"""The ``sksiam monitor`` command: a fitted model run on streamed kinematics frames.

Frames are read one line at a time from a file or stdin (JIGSAWS kinematics
text lines, or CSV with a header), fed to a :class:`RuntimeMonitor`, and every
completed window is written to stdout as one JSON line as soon as it
completes. Only light modules are imported here; the model, the monitor (and
torch) load when the command runs.
"""

import argparse
import csv
import gzip
import json
import math
import sys
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np

from .._cli_types import number_type, positive_int

__all__ = ["HELP", "add_monitor_arguments", "add_monitor_parser", "run_monitor"]

#: One-line description of the command, for ``sksiam --help``.
HELP = (
    "Run a fitted detector on kinematics frames from a file or stdin (JIGSAWS text "
    "or CSV), writing one JSON line per completed window."
)

_DESCRIPTION = (
    HELP + " Each line holds window, time (s, of the frame that completed the window), "
    "frame (counted from 0), line (of the input), gesture, probability (of an "
    "error; null without a detector for the window's gesture), alarm, latency_ms "
    "(from the completing frame's arrival to the event) and held_frames."
)


_non_negative = number_type(float, lambda v: v >= 0, "must be >= 0")
_positive = number_type(float, lambda v: v > 0, "must be > 0")
_probability = number_type(float, lambda v: 0 <= v <= 1, "must be in [0, 1]")


def _context_item(text):
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE; got {text!r}")
    if key == "gesture":
        raise argparse.ArgumentTypeError("give the gesture with --gesture")
    return key, value


def add_monitor_arguments(parser):
    """Add the arguments of ``sksiam monitor`` to an argparse parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.

    Examples
    --------
    >>> import argparse
    >>> from sksiam.runtime._cli import add_monitor_arguments
    >>> parser = argparse.ArgumentParser()
    >>> add_monitor_arguments(parser)
    >>> args = parser.parse_args(["--model", "m.skm", "trial.txt", "--pace", "30"])
    >>> args.input, args.pace, args.on_error, args.batch
    ('trial.txt', 30.0, 'skip', 1)
    """
    parser.add_argument(
        "input",
        nargs="?",
        default="-",
        help="kinematics file (.txt, .csv, optionally .gz), or '-' for stdin "
        "(default: -)",
    )
    parser.add_argument(
        "--model",
        required=True,
        metavar="PATH",
        help="fitted pipeline: a sksiam.io model file, or a joblib file (which "
        "runs code when loaded: only files you trust)",
    )
    parser.add_argument(
        "--format",
        choices=("auto", "jigsaws", "csv"),
        default="auto",
        help="jigsaws: whitespace-separated values a line, as in the JIGSAWS "
        "kinematics files; csv: a header line naming the columns (the "
        "kinematics names of sksiam.utils.KINEMATICS_FEATURE_NAMES, optionally "
        "'gesture'); auto: csv for a .csv file, or stdin whose first line has a "
        "comma, else jigsaws (default: auto)",
    )
    parser.add_argument(
        "--pace",
        type=_non_negative,
        default=0.0,
        metavar="HZ",
        help="feed frames no faster than HZ frames per second, e.g. 30 to replay "
        "a JIGSAWS trial in real time (default: 0, as fast as they come)",
    )
    parser.add_argument(
        "--frame-rate",
        type=_positive,
        default=30.0,
        metavar="HZ",
        help="frames per second of the recording, for the events' time (default: 30)",
    )
    parser.add_argument(
        "--threshold",
        type=_probability,
        default=None,
        metavar="P",
        help="alarm when the error probability is at least P (default: the "
        "model's tuned threshold when it has one, else 0.5)",
    )
    parser.add_argument(
        "--gesture",
        default=None,
        help="gesture of every frame, for a model that routes windows by gesture "
        "(a CSV 'gesture' column overrides it where not empty)",
    )
    parser.add_argument(
        "--task",
        default=None,
        help="task of the recording, for a model that routes by task (GSTS, G*TS)",
    )
    parser.add_argument(
        "--context",
        type=_context_item,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="another routing value of the recording (repeatable)",
    )
    parser.add_argument(
        "--on-error",
        choices=("skip", "stop"),
        default="skip",
        help="on a bad line (wrong number of values, not a number, not a "
        "rotation): report it on stderr with its line number and skip it, or "
        "stop with exit code 2 (default: skip)",
    )
    parser.add_argument(
        "--batch",
        type=positive_int,
        default=1,
        metavar="N",
        help="frames per monitor update; the events do not depend on it, their "
        "latency does (default: 1)",
    )


def add_monitor_parser(subparsers):
    """Add the ``monitor`` subcommand to an argparse subparsers object.

    Parameters
    ----------
    subparsers : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.

    Returns
    -------
    parser : argparse.ArgumentParser
        The subcommand's parser; its defaults hold ``run=run_monitor``.

    Examples
    --------
    >>> import argparse
    >>> from sksiam.runtime._cli import add_monitor_parser, run_monitor
    >>> parser = argparse.ArgumentParser(prog="sksiam")
    >>> _ = add_monitor_parser(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["monitor", "--model", "m.skm", "--batch", "4"])
    >>> args.command, args.input, args.batch, args.run is run_monitor
    ('monitor', '-', 4, True)
    """
    parser = subparsers.add_parser("monitor", help=HELP, description=_DESCRIPTION)
    add_monitor_arguments(parser)
    parser.set_defaults(run=run_monitor)
    return parser


# ------------------------------------------------------------------- model


def _load_model(path, check_pos_label=True):
    """Load the model file and return ``(pipeline, threshold)``."""
    from sklearn.pipeline import Pipeline

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"--model {path}: no such file.")
    if zipfile.is_zipfile(path) or path.suffix.lower() == ".skm":
        # A .skm file is read as data only, never handed to pickle: a damaged
        # or foreign one is refused by sksiam.io.
        from ..io import load

        model = load(path)
    else:
        import joblib

        try:
            model = joblib.load(path)
        except Exception as exc:  # pickle raises many kinds on a foreign file
            raise ValueError(
                f"--model {path}: neither a sksiam.io model file nor a joblib file "
                f"({type(exc).__name__}: {exc})."
            ) from None
    from ._monitor import unwrap_threshold

    try:
        # A threshold classifier around the whole pipeline, or ending it: the
        # monitor alarms at its threshold.
        model, threshold = unwrap_threshold(
            model, pos_label=1 if check_pos_label else None
        )
    except ValueError as exc:
        raise ValueError(f"--model {path}: {exc}") from None
    if not isinstance(model, Pipeline):
        raise ValueError(
            f"--model {path}: holds a {type(model).__name__}, not a fitted sklearn "
            "Pipeline (EulerFeatures, Downsample, SlidingWindows, ..., a "
            "window-protocol classifier) that RuntimeMonitor can stream."
        )
    return model, 0.5 if threshold is None else threshold


# ------------------------------------------------------------------- input


class _BadLine(ValueError):
    """A line that is not a frame; the message says why."""


class _Rows:
    """Parses input lines into frames; subclasses read one layout."""

    has_gestures = False

    def __init__(self, n_columns):
        # Bound once here: an import statement a line costs more than the check.
        from ..datasets._text import NumberError, plain_floats, split_fields

        self.n_columns = n_columns
        self._split, self._plain, self._error = split_fields, plain_floats, NumberError

    def floats(self, cells, names):
        """The cells as float64, or a _BadLine naming the first bad one.

        As strict as the JIGSAWS loader: ``float()`` alone would read
        ``'1_000.5'`` as 1000.5, a frame the loader refuses.
        """
        try:
            return self._plain(cells)
        except self._error as exc:
            raise _BadLine(f"{names[exc.index]}: {exc}.") from None


class _JigsawsRows(_Rows):
    """Whitespace-separated values a line (the JIGSAWS kinematics layout)."""

    def __init__(self, n_columns):
        super().__init__(n_columns)
        self.names = [f"column {i}" for i in range(1, n_columns + 1)]

    def parse(self, line):
        fields = self._split(line)
        if not fields:
            return None
        if len(fields) != self.n_columns:
            if "," in line:
                raise _BadLine(
                    f"expected {self.n_columns} whitespace-separated values (the "
                    f"JIGSAWS kinematics layout), got {len(fields)}. The line holds "
                    "commas: CSV input needs --format csv."
                )
            # A bad value first: a no-break space joins two values into one.
            self.floats(fields, [f"column {i}" for i in range(1, len(fields) + 1)])
            raise _BadLine(
                f"expected {self.n_columns} whitespace-separated values (the JIGSAWS "
                f"kinematics layout), got {len(fields)}."
            )
        return self.floats(fields, self.names), None


class _CsvRows(_Rows):
    """CSV lines after a header naming the columns."""

    def __init__(self, n_columns):
        super().__init__(n_columns)
        self.header = None
        self.ignored = []  # header columns that are neither kinematics nor gesture

    @staticmethod
    def _cells(line):
        return next(csv.reader([line]), [])

    def _set_header(self, cells):
        from ..utils import KINEMATICS_FEATURE_NAMES

        names = [c.strip() for c in cells]
        try:
            float(names[0])
        except ValueError:
            pass
        else:
            raise _BadLine(
                "CSV input needs a header line naming its columns (the kinematics "
                "names of sksiam.utils.KINEMATICS_FEATURE_NAMES, optionally "
                "'gesture'); the first line holds numbers."
            )
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            # Which of the two columns holds the values? Neither guess is safe.
            raise _BadLine(
                f"the CSV header names {repeated[:5]}"
                f"{' ...' if len(repeated) > 5 else ''} more than once; name "
                "every column once."
            )
        gesture = names.index("gesture") if "gesture" in names else None
        kinematics = list(KINEMATICS_FEATURE_NAMES)
        if self.n_columns == len(kinematics):
            # The JIGSAWS layout: every column by its name, never by position
            # (a misspelt name would otherwise shift the blocks silently).
            missing = [c for c in kinematics if c not in names]
            if missing:
                unknown = [n for n in names if n not in kinematics and n != "gesture"]
                raise _BadLine(
                    f"the CSV header lacks {len(missing)} of the model's "
                    f"{len(kinematics)} kinematics columns: {missing[:5]}"
                    f"{' ...' if len(missing) > 5 else ''}"
                    + (
                        f" (it has other columns, which are ignored: {unknown[:5]}"
                        f"{' ...' if len(unknown) > 5 else ''})"
                        if unknown
                        else ""
                    )
                    + "; the names are those of sksiam.utils.KINEMATICS_FEATURE_NAMES."
                )
            columns = [names.index(c) for c in kinematics]
            self.ignored = [n for n in names if n not in kinematics and n != "gesture"]
        else:
            # A pipeline fitted on other features: its columns in file order.
            columns = [i for i, n in enumerate(names) if n != "gesture"]
            if len(columns) != self.n_columns:
                raise _BadLine(
                    f"the CSV header has {len(columns)} value columns but the "
                    f"model reads {self.n_columns}."
                )
        self.gesture, self.has_gestures = gesture, gesture is not None
        self.columns = columns
        self.names = [names[i] for i in columns]
        # Last: a header that is refused stays unset, and the run stops on it.
        self.header = names

    def parse(self, line):
        if not line.strip():
            return None
        cells = self._cells(line)
        if self.header is None:
            self._set_header(cells)
            return None
        if len(cells) != len(self.header):
            raise _BadLine(
                f"expected {len(self.header)} comma-separated cells, as in the "
                f"header; got {len(cells)}."
            )
        frame = self.floats([cells[i] for i in self.columns], self.names)
        gesture = None
        if self.gesture is not None:
            gesture = cells[self.gesture].strip() or None
        return frame, gesture


def _open_input(source):
    """``(text stream, name to report, format guessed from the name)``."""
    if source == "-":
        return sys.stdin, "<stdin>", None
    path = Path(source)
    if not path.is_file():
        raise FileNotFoundError(f"{source}: no such input file.")
    name = path.name.lower()
    guess = "csv" if name.endswith((".csv", ".csv.gz")) else "jigsaws"
    # newline="": csv reads the line endings itself; split() drops them.
    if name.endswith(".gz"):
        return gzip.open(path, "rt", newline=""), str(path), guess
    return open(path, newline=""), str(path), guess


# ------------------------------------------------------------------ stream


class _Session:
    """Feeds parsed frames to the monitor and writes its events."""

    def __init__(self, monitor, args, name, out, err, need_gesture):
        self.monitor, self.name, self.out, self.err = monitor, name, out, err
        self.stop = args.on_error == "stop"
        self.gesture = args.gesture
        self.need_gesture = need_gesture
        self.batch_size, self.pace = args.batch, args.pace
        self.pending = []  # (line number, frame, gesture)
        self.n_frames = self.n_bad = self.n_events = 0
        self.start = None

    def bad(self, lineno, message):
        where = f"{self.name}, line {lineno}: {message}"
        if self.stop:
            # The frames before the bad line make their windows first, whatever
            # --batch holds back.
            self.flush()
            raise ValueError(f"{where} (--on-error stop)")
        self.n_bad += 1
        print(f"sksiam monitor: {where} Line skipped.", file=self.err, flush=True)

    def add(self, lineno, frame, gesture):
        if gesture is None:
            gesture = self.gesture
        if gesture is None and self.need_gesture:
            self.bad(
                lineno,
                "no gesture for this frame, and the model needs the gesture of "
                "every window (give --gesture, or a 'gesture' value in the CSV "
                "line).",
            )
            return
        self.pending.append((lineno, frame, gesture))
        if len(self.pending) >= self.batch_size:
            self.flush()

    def flush(self):
        if not self.pending:
            return
        rows, self.pending = self.pending, []
        if self.pace:
            # Frame i is due i / pace seconds after the first one.
            if self.start is None:
                self.start = time.perf_counter()
            due = self.start + (self.n_frames + len(rows) - 1) / self.pace
            delay = due - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        self.feed(rows)

    def feed(self, rows):
        from ._monitor import NonFiniteFrameWarning

        frames = np.stack([r[1] for r in rows])
        gestures = [r[2] for r in rows]
        gesture = gestures[0] if len(set(gestures)) == 1 else gestures
        finite = np.isfinite(frames).all()
        if not finite and len(rows) > 1:
            # The monitor warns once a call: one call a frame names each line.
            for row in rows:
                self.feed([row])
            return
        first = self.monitor.n_frames_seen
        try:
            if finite:
                events = self.monitor.update(frames, gesture=gesture)
            else:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", NonFiniteFrameWarning)
                    events = self.monitor.update(frames, gesture=gesture)
                held = rows[0][0]
                for w in caught:
                    if issubclass(w.category, NonFiniteFrameWarning):
                        message = str(w.message).removeprefix("RuntimeMonitor: ")
                        print(
                            f"sksiam monitor: {self.name}, line {held}: {message}",
                            file=self.err,
                            flush=True,
                        )
                    else:
                        warnings.warn_explicit(
                            w.message, w.category, w.filename, w.lineno
                        )
        except ValueError as exc:
            # A refused update consumes no frame: find the bad one, keep the rest.
            if len(rows) > 1:
                for row in rows:
                    self.feed([row])
                return
            self.bad(rows[0][0], str(exc).removeprefix("RuntimeMonitor: "))
            return
        self.n_frames += len(rows)
        for e in events:
            self.write(e, rows[e.end_frame - first][0])

    def write(self, event, lineno):
        p = event.probability
        gesture = event.gesture
        if isinstance(gesture, np.generic):
            gesture = gesture.item()
        record = {
            "window": event.window,
            "time": event.time,
            "frame": event.end_frame,
            "line": lineno,
            "gesture": gesture,
            "probability": None if math.isnan(p) else p,
            "alarm": event.alarm,
            "latency_ms": round(event.latency * 1e3, 4),
            "held_frames": event.held_frames,
        }
        self.out.write(json.dumps(record, default=str) + "\n")
        self.out.flush()
        self.n_events += 1


def _model_columns(monitor):
    """The routing and indicator columns the model reads (gesture included)."""
    from ._monitor import context_readers

    columns = set(monitor._detector.columns)
    for _, read, _ in context_readers(monitor.pipeline):
        columns.update(read)
    return columns


def _check_fixed_values(monitor, args):
    """Refuse a --gesture no model knows, and --task/--context the model ignores.

    At the start, as a misspelt --task is: a fixed gesture that no detector
    and no indicator has would give every window no alarm, or all-zero
    gesture indicators, for the whole stream. A --gesture for a model that
    reads none is said once on stderr: it only labels the events.
    """
    used = _model_columns(monitor)
    given = {**dict(args.context), **({"task": args.task} if args.task else {})}
    unused = sorted(k for k in given if k not in used)
    if unused:
        raise ValueError(
            f"--model {args.model} reads no {unused} (it reads "
            f"{sorted(used) or 'no routing or context column'}): "
            + ", ".join(
                "--task" if k == "task" else f"--context {k}=..." for k in unused
            )
            + " would do nothing."
        )
    gesture = args.gesture
    if gesture is None:
        return
    if "gesture" not in used:
        # Not an error: labelling the events is a use; but a user who meant
        # to route by it should know that it changes no probability.
        print(
            f"sksiam monitor: warning: --model {args.model} reads no gesture (it "
            f"reads {sorted(used) or 'no routing or context column'}): --gesture "
            f"{gesture!r} only labels the events.",
            file=sys.stderr,
        )
        return
    router = monitor._detector.router
    if router is not None and "gesture" in monitor._detector.columns:
        i = monitor._detector.columns.index("gesture")
        keys = {k[i] if isinstance(k, tuple) else k for k in router.keys_}
        if gesture not in keys and router.unknown_key != "fallback":
            raise ValueError(
                f"--gesture {gesture!r}: the model has no detector for it (its "
                f"gestures: {sorted(map(str, keys))})."
            )
    known = monitor._chain.unseen("gesture", gesture)
    if known is not None:
        raise ValueError(
            f"--gesture {gesture!r}: the model's WindowContext never saw it (its "
            f"gestures: {known}); its gesture indicators would all be zero."
        )


def _routes_by_gesture(monitor):
    """Whether windows need a gesture from the caller (no gesture classifier)."""
    try:
        monitor._detector.check_gesture_source()
    except ValueError:
        return True
    return False


def run_monitor(args):
    """Run ``sksiam monitor`` with parsed arguments; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        As parsed by the parser of :func:`add_monitor_parser`.

    Returns
    -------
    code : int
        0 when the input was read to its end (bad lines skipped with
        ``--on-error skip`` included), 130 on Ctrl-C.

    Raises
    ------
    ValueError, FileNotFoundError
        A model or input that cannot be used, a routing value that is
        missing, or a bad line with ``--on-error stop``; the message names
        the option, file and line.
    """
    from ._monitor import RuntimeMonitor

    # A --threshold of one's own replaces the model's: its class is not checked.
    pipeline, threshold = _load_model(args.model, args.threshold is None)
    if args.threshold is not None:
        threshold = args.threshold
    context = dict(args.context)
    if args.task is not None:
        context["task"] = args.task
    try:
        monitor = RuntimeMonitor(
            pipeline, threshold=threshold, context=context, frame_rate=args.frame_rate
        )
    except TypeError as exc:  # a final step outside the window protocol
        raise ValueError(f"--model {args.model}: {exc}") from None
    except ValueError as exc:
        hint = ""
        if "context" in str(exc):  # a routing value the model needs
            hint = " On the command line: --task NAME or --context KEY=VALUE."
        raise ValueError(f"--model {args.model}: {exc}{hint}") from None
    _check_fixed_values(monitor, args)
    stream, name, guess = _open_input(args.input)
    need_gesture = _routes_by_gesture(monitor)
    session = _Session(monitor, args, name, sys.stdout, sys.stderr, need_gesture)
    rows, fmt = None, None if args.format == "auto" else args.format
    try:
        for lineno, line in enumerate(stream, 1):
            if lineno == 1:
                # A byte-order mark (a spreadsheet's "CSV UTF-8", a Windows
                # editor's UTF-8) is no part of the first value or column
                # name, as the JIGSAWS loader reads such a file.
                line = line.removeprefix("\ufeff")
            if rows is None:
                if not line.strip():
                    continue
                fmt = fmt or guess or ("csv" if "," in line else "jigsaws")
                kind = _CsvRows if fmt == "csv" else _JigsawsRows
                rows = kind(monitor.n_columns)
                if need_gesture and args.gesture is None and fmt == "jigsaws":
                    raise ValueError(
                        f"{name}: the model needs the gesture of every window "
                        "(it routes by gesture, or encodes it) and JIGSAWS text "
                        "lines hold none: give --gesture, or CSV input with a "
                        "'gesture' column."
                    )
            header = getattr(rows, "header", None)
            try:
                parsed = rows.parse(line)
            except _BadLine as exc:
                if isinstance(rows, _CsvRows) and rows.header is None:
                    raise ValueError(f"{name}, line {lineno}: {exc}") from None
                session.bad(lineno, str(exc))
                continue
            if header is None and getattr(rows, "ignored", None):
                ignored = rows.ignored
                print(
                    f"sksiam monitor: {name}, line {lineno}: the CSV columns "
                    f"{ignored[:5]}{' ...' if len(ignored) > 5 else ''} are neither "
                    "kinematics nor 'gesture' (lower case): they are ignored.",
                    file=sys.stderr,
                )
            if parsed is not None:
                session.add(lineno, *parsed)
        session.flush()
    except BrokenPipeError:
        # The reader went away (e.g. `| head`): stop quietly.
        _silence_stdout()
        return 0
    except KeyboardInterrupt:
        return 130
    finally:
        if stream is not sys.stdin:
            stream.close()
    if session.n_bad:
        print(
            f"sksiam monitor: {name}: skipped {session.n_bad} bad line(s); "
            f"{session.n_frames} frames, {session.n_events} windows.",
            file=sys.stderr,
        )
    if session.n_frames == 0:
        # A monitor that watched nothing must not look like one that saw no
        # error.
        print(f"sksiam monitor: error: {name}: no frame was read.", file=sys.stderr)
        return 2
    if session.n_events == 0:
        print(
            f"sksiam monitor: {name}: {session.n_frames} frame(s), fewer than one "
            f"window ({monitor.window_frames} frames): no window was monitored.",
            file=sys.stderr,
        )
    return 0


def _silence_stdout():
    """Point stdout at /dev/null so that Python's exit flush cannot fail."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass
