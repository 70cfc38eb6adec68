"""Time of EulerFeatures on the whole JIGSAWS dataset: SVD path against closed form.

Runs, on the gesture instances of both tasks as
:func:`sksiam.datasets.load_jigsaws` gives them (1226 rows, 194032 frames),
``fit_transform`` of

* the SVD path, EulerFeatures as it was before the closed form (re-implemented
  below): the same rotation check, then scipy's ``Rotation.from_matrix``
  (nearest rotation by an SVD per matrix) and ``as_euler``, then
  :func:`numpy.unwrap` and assembly row by row;
* :class:`sksiam.transformations.EulerFeatures` as it is now: Newton's polar
  iteration and closed-form angles, vectorized over frames, unwrapping all
  rows at once,

and prints the best and median wall seconds of ``--repeats`` runs, the best
CPU seconds (with one thread, close to the wall time on a quiet machine and
less sensitive to other jobs), their ratios and the largest difference between
the two outputs (radians). The figures depend on the machine and its load.
Example::

    OMP_NUM_THREADS=1 python benchmarks/bench_euler.py \\
        --data-home ~/sksiam_data/JIGSAWS
"""

import argparse
import os
import time
import warnings

import numpy as np
from scipy.spatial.transform import Rotation
from sklearn.utils.validation import check_is_fitted

from sksiam.datasets import load_jigsaws
from sksiam.transformations import EulerFeatures
from sksiam.transformations._euler import _AFTER, _BEFORE, _ROT
from sksiam.utils import block_slice


class SVDEulerFeatures(EulerFeatures):
    """EulerFeatures before the closed form: an SVD per matrix, rows one by one."""

    def transform(self, X):
        check_is_fitted(self)
        manips = self._check_manipulators()
        arrays, where, kind = self._validate_rows(X, reset=False)
        self._check_finite(arrays, where, self._used_columns(manips))
        offsets = np.concatenate([[0], np.cumsum([len(a) for a in arrays])])
        frames = np.concatenate(arrays, axis=0) if len(arrays) > 1 else arrays[0]
        parts = []
        for m in manips:
            block = frames[:, block_slice(m)]
            R = block[:, _ROT].reshape(-1, 3, 3)
            det = np.einsum("ni,ni->n", R[:, 0], np.cross(R[:, 1], R[:, 2]))
            gram = np.einsum("nij,nkj->nik", R, R) - np.eye(3)
            err = np.abs(gram).max(axis=(1, 2))
            if ((det <= 0) | (err > self.rotation_tol)).any():
                raise ValueError(f"{m}: not a rotation")
            angles = Rotation.from_matrix(R).as_euler(
                self.convention, suppress_warnings=True
            )
            parts.append((block, angles))
        outputs = []
        for i in range(len(arrays)):
            sl = slice(offsets[i], offsets[i + 1])
            cols = []
            for block, angles in parts:
                a = np.unwrap(angles[sl], axis=0) if self.unwrap else angles[sl]
                if self.degrees:
                    a = np.degrees(a)
                cols += [block[sl][:, _BEFORE], a, block[sl][:, _AFTER]]
            outputs.append(np.concatenate(cols, axis=1))
        return self._wrap(X, outputs, kind)


def _time(est, X, repeats):
    """Wall and CPU seconds of ``est.fit_transform(X)``, `repeats` times."""
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        out = est.fit_transform(X)
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return np.array(wall), np.array(cpu), out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--data-home",
        default=os.environ.get("SKSIAM_DATA_HOME"),
        help="JIGSAWS copy (default: $SKSIAM_DATA_HOME)",
    )
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--convention", default="xyz")
    args = parser.parse_args(argv)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the missing Suturing_G001 kinematics
        X = load_jigsaws(args.data_home).data
    n_frames = sum(len(k) for k in X["kinematics"])
    print(f"{len(X)} rows, {n_frames} frames, convention {args.convention!r}")

    svd, svd_cpu, ref = _time(
        SVDEulerFeatures(convention=args.convention), X, args.repeats
    )
    new, new_cpu, out = _time(
        EulerFeatures(convention=args.convention), X, args.repeats
    )
    diff = max(
        np.abs(a - b).max()
        for a, b in zip(out["kinematics"], ref["kinematics"], strict=True)
    )
    print(f"{'path':<12}{'best s':>10}{'median s':>10}{'best CPU s':>12}")
    for name, s, c in (("SVD", svd, svd_cpu), ("closed form", new, new_cpu)):
        print(f"{name:<12}{s.min():>10.3f}{np.median(s):>10.3f}{c.min():>12.3f}")
    print(
        f"speed-up: {svd.min() / new.min():.1f}x (best), "
        f"{np.median(svd) / np.median(new):.1f}x (median), "
        f"{svd_cpu.min() / new_cpu.min():.1f}x (CPU)"
    )
    print(f"max |difference|: {diff:.2g} rad")


if __name__ == "__main__":
    main()
