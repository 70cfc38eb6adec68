"""Rotation matrices to Euler angles: the paper's kinematic features."""

import copy
import warnings
from numbers import Real

import numpy as np
from sklearn.base import _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted

from ..utils import BLOCK_FIELDS, KINEMATICS_FEATURE_NAMES, MANIPULATORS, block_slice
from ._base import _RowTransformer, check_choices
from ._streaming import check_chunk, check_finite_chunk

__all__ = ["EulerFeatures"]

#: Every axis sequence scipy accepts: lowercase extrinsic, uppercase intrinsic.
_CONVENTIONS = {
    a + b + c for a in "xyz" for b in "xyz" for c in "xyz" if a != b and b != c
}
_CONVENTIONS |= {c.upper() for c in _CONVENTIONS}

_ROT = [i for i, f in enumerate(BLOCK_FIELDS) if f.startswith("rot_")]
_BEFORE = [i for i in range(len(BLOCK_FIELDS)) if i < _ROT[0]]
_AFTER = [i for i in range(len(BLOCK_FIELDS)) if i > _ROT[-1]]

# Distance (radians) of the middle angle to its singular value below which the
# first and third angles are reported as ill-defined (gimbal lock).
_GIMBAL_EPS = 1e-6


def _angle_names(convention):
    axes = convention.lower()
    if axes[0] == axes[2]:
        # Proper Euler sequence (zxz, ...): an axis repeats, so number them.
        return [f"euler_{a}{i + 1}" for i, a in enumerate(axes)]
    return [f"euler_{a}" for a in axes]


# The angle code works on the (n, 3, 3) matrices stored entry-major, (3, 3, n),
# M[i, j] being entry (i, j) of every frame, in chunks of frames small enough
# to stay in cache: elementwise arithmetic on vectors, no per-matrix linear
# algebra (an SVD per matrix took most of the time of EulerFeatures).
_CHUNK = 8192
# Newton's polar iteration converges quadratically: once a step changes a
# matrix by at most this, the next would change it below float64 rounding.
_POLAR_TOL = 1e-8
_POLAR_MAX_ITER = 100
# Middle-angle distance (radians) to its singular value within which the third
# angle is set to 0, as scipy's Rotation.as_euler does.
_LOCK_EPS = 1e-7


def _chunks(n):
    return (slice(s, min(s + _CHUNK, n)) for s in range(0, n, _CHUNK))


def _cofactors(Y):
    """Cofactor matrices (3, 3, n) of (3, 3, n) matrices: X^-T = cof / det."""
    C = np.empty_like(Y)
    tmp = np.empty(Y.shape[-1])
    for r, (p, q) in enumerate(((1, 2), (2, 0), (0, 1))):
        for c, (u, v) in enumerate(((1, 2), (2, 0), (0, 1))):
            np.multiply(Y[p, u], Y[q, v], out=C[r, c])
            C[r, c] -= np.multiply(Y[p, v], Y[q, u], out=tmp)
    return C


def _rotation_errors(M):
    """``det(R)`` and ``max |R R^T - I|`` of every (3, 3, n) matrix."""
    n = M.shape[-1]
    det, err = np.empty(n), np.zeros(n)
    for sl in _chunks(n):
        Y = M[..., sl]
        # Triple product of the rows.
        c0 = Y[1, 1] * Y[2, 2] - Y[1, 2] * Y[2, 1]
        c1 = Y[1, 2] * Y[2, 0] - Y[1, 0] * Y[2, 2]
        c2 = Y[1, 0] * Y[2, 1] - Y[1, 1] * Y[2, 0]
        det[sl] = Y[0, 0] * c0 + Y[0, 1] * c1 + Y[0, 2] * c2
        e = err[sl]
        for i in range(3):
            for j in range(i, 3):
                g = np.einsum("kn,kn->n", Y[i], Y[j])
                np.maximum(e, np.abs(g - 1 if i == j else g), out=e)
    return det, err


def _nearest_rotation(M):
    """Orthogonal polar factor of every (3, 3, n) matrix with positive determinant.

    Newton's iteration ``X <- (g X + X^-T / g) / 2`` (Higham, *Functions of
    Matrices*, ch. 8), with Frobenius scaling ``g`` while far from
    convergence. For a positive determinant the polar factor is the nearest
    rotation, the one scipy's ``Rotation.from_matrix`` finds by SVD. JIGSAWS
    matrices (``max |R R^T - I|`` <= 4.1e-3, mostly about 1e-6) converge in 2
    or 3 steps.
    """
    n = M.shape[-1]
    Q = np.empty(M.shape)
    for sl in _chunks(n):
        X = M[..., sl]
        far = None
        for _ in range(_POLAR_MAX_ITER):
            Z = _cofactors(X)
            det = np.einsum("in,in->n", X[0], Z[0])
            if far is None:
                Z /= 2 * det
                Z += X / 2
            else:
                # g = sqrt(|X^-1|_F / |X|_F), with |X^-1|_F = |cof|_F / |det|.
                ratio = np.einsum("ijn,ijn->n", Z, Z) / np.einsum("ijn,ijn->n", X, X)
                g = np.where(far, (ratio / det**2) ** 0.25, 1.0)
                Z /= 2 * g * det
                Z += X * (g / 2)
            delta = np.abs(Z - X).max(axis=(0, 1))
            X = Z
            if delta.max() <= _POLAR_TOL:
                break
            far = delta > 1e-2
            if not far.any():
                far = None
        Q[..., sl] = X
    return Q


def _unwrap_rows(angles, offsets):
    """:func:`numpy.unwrap` along axis 0 of each row ``offsets[i]:offsets[i + 1]``.

    Only the rows with a step of at least pi between two frames, the only ones
    numpy's unwrap changes, are unwrapped (JIGSAWS: about a third of them).
    """
    jump = (np.abs(np.diff(angles, axis=0)) >= np.pi).any(axis=1)
    jump[offsets[1:-1] - 1] = False  # from one row to the next
    rows = np.unique(np.searchsorted(offsets, np.flatnonzero(jump) + 1, "right") - 1)
    if not len(rows):
        return angles
    out = angles.copy()
    for i in rows:
        sl = slice(offsets[i], offsets[i + 1])
        out[sl] = np.unwrap(angles[sl], axis=0)
    return out


def _parity(i, j, k):
    return 1 if (j - i) % 3 == 1 and (k - j) % 3 == 1 else -1


def _euler_from_rotation(M, convention):
    """Euler angles (n, 3) of rotation matrices stored as (3, 3, n).

    Closed form from the matrix entries, equal to scipy's
    ``Rotation.as_euler`` to rounding, including at gimbal lock where, like
    scipy, the third angle is set to 0. Also returns the distance (n,) of the
    middle angle to gimbal lock.
    """
    intrinsic = convention.isupper()
    # An extrinsic sequence is the reversed intrinsic one with reversed angles.
    seq = convention.lower() if intrinsic else convention.lower()[::-1]
    i, j, t = ("xyz".index(ch) for ch in seq)
    k = 3 - i - j  # the axis that is neither the first nor the middle one
    s = _parity(i, j, k)
    if i == t:  # proper Euler sequence: R = R_i(a) R_j(b) R_i(c)
        b = np.arctan2(np.hypot(M[i, j], M[i, k]), M[i, i])
        a = np.arctan2(M[j, i], -s * M[k, i])
        c = np.arctan2(M[i, j], s * M[i, k])
        dist = np.minimum(b, np.pi - b)
    else:  # Tait-Bryan: R = R_i(a) R_j(b) R_k(c)
        b = np.arctan2(s * M[i, k], np.hypot(M[i, i], M[i, j]))
        a = np.arctan2(-s * M[j, k], M[k, k])
        c = np.arctan2(-s * M[i, j], M[i, i])
        dist = np.pi / 2 - np.abs(b)
    angles = np.stack([a, b, c] if intrinsic else [c, b, a]).T
    lock = np.flatnonzero(dist <= _LOCK_EPS)
    if len(lock):
        # Only the rotation R_i(a) R_j(b) (intrinsic) or R_j(b) R_k(c)
        # (extrinsic) is left; column / row j of R gives its free angle.
        if intrinsic:
            first = np.arctan2(s * M[k, j, lock], M[j, j, lock])
        elif i == t:
            first = np.arctan2(-s * M[j, k, lock], M[j, j, lock])
        else:
            first = np.arctan2(s * M[j, i, lock], M[j, j, lock])
        angles[lock, 0] = first
        angles[lock, 2] = 0.0
    return angles, dist


class EulerFeatures(_RowTransformer):
    """Replace each manipulator's rotation matrix by three Euler angles.

    From every frame of the 76 JIGSAWS kinematics columns (see
    :data:`sksiam.utils.KINEMATICS_FEATURE_NAMES`), keep the blocks of
    `manipulators` and turn each 3x3 rotation matrix (``rot_R11`` ..
    ``rot_R33``, row-major) into 3 Euler angles. Each manipulator gives 13
    features, in this order: position (3), Euler angles (3), linear velocity
    (3), rotational velocity (3), gripper angle (1). The default, the two
    patient-side manipulators, gives the paper's 26 features.

    Parameters
    ----------
    manipulators : tuple of {"MTML", "MTMR", "PSML", "PSMR"}, \
            default=("PSML", "PSMR")
        Manipulator blocks to keep, in output order.
    convention : str, default="xyz"
        Axis sequence of the angles, as in
        :meth:`scipy.spatial.transform.Rotation.as_euler`: lowercase for
        rotations about the fixed (extrinsic) axes, uppercase for the rotating
        (intrinsic) axes. The paper does not name its convention. The default
        ``"xyz"`` is roll-pitch-yaw about the fixed axes,
        ``R = Rz(euler_z) @ Ry(euler_y) @ Rx(euler_x)``, the usual robotics
        convention and the one of the widely used formula
        ``atan2(R32, R33), asin(-R31), atan2(R21, R11)``. Angles come
        in sequence order: the first and third in [-pi, pi], the middle one in
        [-pi/2, pi/2] (or [0, pi] for sequences such as ``"zxz"`` whose first
        and third axes are the same).
    degrees : bool, default=False
        Return angles in degrees instead of radians.
    unwrap : bool, default=True
        Unwrap each angle along time within each row (:func:`numpy.unwrap`),
        so that an angle crossing +-pi continues past it instead of jumping by
        2*pi. On the JIGSAWS patient-side manipulators the third ``"xyz"``
        angle crosses +-pi about a thousand times; without unwrapping each
        crossing is a 2*pi step between two frames, far larger than any real
        motion; 392 of the 1068 labelled gesture instances (G1-G6 without G5,
        both tasks) contain such a crossing. Rows are unwrapped
        independently: the first frame of a row is in the principal range and
        the angle may leave it afterwards.
    check_rotation : bool, default=True
        Check that every rotation block is a rotation: ``max |R R^T - I|``
        at most `rotation_tol` and ``det(R) > 0``. A failing frame raises a
        ``ValueError`` naming its row and frame. A block with ``det(R) <= 0``
        (a reflection or a singular matrix) is rejected even when the check is
        off, since no rotation represents it.
    rotation_tol : float, default=1e-2
        Largest accepted ``max |R R^T - I|``. The matrices of JIGSAWS carry 6
        decimals and are orthonormal only to about 1e-3 (largest 4.1e-3 over
        all trials), so the default leaves a margin above real data while a
        corrupted block (a wrong column layout, a scaled or zero matrix) is
        off by order 1.

    Attributes
    ----------
    n_channels_in_ : int
        Channels per input frame seen in ``fit`` (76).
    n_features_in_ : int
        Number of columns seen in ``fit``, only set when `X` was a numeric
        array.
    feature_names_in_ : ndarray of shape (`n_features_in_`,)
        Column names seen in ``fit``, only set when `X` was a numeric
        DataFrame with string column names.

    See Also
    --------
    sksiam.transformations.Downsample : The next step of the paper's pipeline.

    Notes
    -----
    Since the JIGSAWS matrices are only approximately orthonormal, each one
    is first projected onto the nearest rotation (its orthogonal polar
    factor, by Newton's iteration, vectorized over frames; 2 or 3 steps on
    real data); the angles are those of that rotation, in closed form from
    its entries. They equal those of
    :meth:`scipy.spatial.transform.Rotation.from_matrix` (projection by SVD)
    then :meth:`~scipy.spatial.transform.Rotation.as_euler` to 1e-12 rad: at
    most 3e-13 over every frame of the 66 trials, all four manipulators,
    conventions ``"xyz"`` and ``"ZXY"``. The projection matters: the angles
    of the unprojected matrices differ by up to 1.9e-3 rad (PSML).

    At gimbal lock (middle angle at +-pi/2, or 0 / pi for sequences such as
    ``"zxz"``) only the sum or difference of the first and third angles is
    defined; within 1e-7 rad of it the third angle is set to 0, as scipy
    does. The angles still give the rotation (to twice that distance), but
    the first and third angles may jump between neighbouring frames near
    gimbal lock, which unwrapping cannot remove. A
    warning names the first row and frame within 1e-6 rad of gimbal lock. On
    the JIGSAWS patient-side manipulators the ``"xyz"`` middle angle comes
    within 0.1 degree of gimbal lock but never reaches it (1% of frames are
    within 9 degrees of it; with ``"ZXY"``, within 22 degrees).

    Unwrapping depends on the first frame of a row. Applied to each window
    of a stream on its own, EulerFeatures gives angles that can differ by a
    multiple of 2*pi from those of the same frames unwrapped over the whole
    instance (on JIGSAWS, 581 of the 3375 windows of the paper's setup start
    outside [-pi, pi]). At runtime, apply it to the instance (or trial) so
    far, not to each window.

    Input: rows (a DataFrame with a ``kinematics`` column, or a list of
    arrays) whose arrays have shape ``(n_frames, 76)``; or a numeric 2-D
    array, one sequence whose rows are frames.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.transformations import EulerFeatures
    >>> from sksiam.utils import KINEMATICS_FEATURE_NAMES, block_slice
    >>> frame = np.zeros(76)
    >>> for m in ("MTML", "MTMR", "PSML", "PSMR"):
    ...     frame[block_slice(m)][3:12] = np.eye(3).ravel()
    >>> X = [np.tile(frame, (5, 1))]          # one row of 5 frames
    >>> euler = EulerFeatures().fit(X)
    >>> euler.transform(X)[0].shape
    (5, 26)
    >>> euler.get_feature_names_out()[:7].tolist()
    ['PSML_pos_x', 'PSML_pos_y', 'PSML_pos_z', 'PSML_euler_x', 'PSML_euler_y',
     'PSML_euler_z', 'PSML_vel_x']
    """

    _parameter_constraints: dict = {
        "manipulators": [list, tuple],
        "convention": [StrOptions(_CONVENTIONS)],
        "degrees": ["boolean"],
        "unwrap": ["boolean"],
        "check_rotation": ["boolean"],
        "rotation_tol": [Interval(Real, 0, None, closed="neither")],
    }

    def __init__(
        self,
        manipulators=("PSML", "PSMR"),
        *,
        convention="xyz",
        degrees=False,
        unwrap=True,
        check_rotation=True,
        rotation_tol=1e-2,
    ):
        self.manipulators = manipulators
        self.convention = convention
        self.degrees = degrees
        self.unwrap = unwrap
        self.check_rotation = check_rotation
        self.rotation_tol = rotation_tol

    def _check_manipulators(self):
        return check_choices(
            "EulerFeatures", "manipulators", self.manipulators, MANIPULATORS
        )

    def _check_row_channels(self, n_channels, where):
        n = len(KINEMATICS_FEATURE_NAMES)
        if n_channels != n:
            raise ValueError(
                f"EulerFeatures: {where} has {n_channels} feature(s) per frame; "
                f"expected the {n} JIGSAWS kinematics columns "
                "(sksiam.utils.KINEMATICS_FEATURE_NAMES). Apply EulerFeatures to the "
                "raw kinematics, before any other step."
            )

    def _used_columns(self, manips):
        cols = np.arange(len(KINEMATICS_FEATURE_NAMES))
        return np.concatenate([cols[block_slice(m)] for m in manips])

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Check that `X` holds 76-column kinematics sequences.

        Parameters
        ----------
        X : DataFrame with a ``kinematics`` column, list of arrays, or ndarray
            Rows of sequences of shape ``(n_frames, 76)``, or one such
            sequence as a numeric 2-D array.
        y : None
            Ignored.

        Returns
        -------
        self : object
            Fitted transformer.
        """
        manips = self._check_manipulators()
        arrays, where, _ = self._validate_rows(X, reset=True)
        self._check_finite(arrays, where, self._used_columns(manips))
        return self

    def transform(self, X):
        """Replace the rotation matrices of the kept blocks by Euler angles.

        Parameters
        ----------
        X : DataFrame with a ``kinematics`` column, list of arrays, or ndarray
            Rows of sequences of shape ``(n_frames, 76)``, or one such
            sequence as a numeric 2-D array.

        Returns
        -------
        X_new : same container as `X`
            Each row of shape ``(n_frames, 13 * len(manipulators))``; other
            DataFrame columns pass through.
        """
        check_is_fitted(self)
        arrays, where, kind = self._validate_rows(X, reset=False)
        self._check_finite(
            arrays, where, self._used_columns(self._check_manipulators())
        )
        return self._wrap(X, self._transform_arrays(arrays, where), kind)

    def _transform_arrays(self, arrays, where, locate=None):
        """The output arrays of checked, finite frame `arrays`.

        `locate(g)` names frame ``g`` of the arrays put end to end, as
        ``(row, frame)`` for the messages; by default the row by `where` and
        the frame within it (the stream names its own positions).
        """
        manips = self._check_manipulators()
        lengths = np.array([len(a) for a in arrays])
        offsets = np.concatenate([[0], np.cumsum(lengths)])

        def by_row(g):
            i = int(np.searchsorted(offsets, g, side="right") - 1)
            return where(i), int(g - offsets[i])

        locate = by_row if locate is None else locate

        # Each output row gathered at once from its input row, the angles
        # written afterwards over the first three rotation entries; cheaper
        # than concatenating all frames and then all columns.
        used = self._used_columns(manips).reshape(len(manips), -1)
        taken = used[:, np.r_[_BEFORE, _ROT[:3], _AFTER]].ravel()
        outputs = [np.take(a, taken, axis=1) for a in arrays]
        for k, m in enumerate(manips):
            rot = slice(used[k, _ROT[0]], used[k, _ROT[-1]] + 1)
            # Gathered entry-major, (9, n), the layout of the angle code.
            R = np.concatenate([a[:, rot].T for a in arrays], axis=1)
            angles = self._angles(R.T.reshape(-1, 3, 3), m, locate)
            if self.unwrap:
                angles = _unwrap_rows(angles, offsets)
            if self.degrees:
                angles = np.degrees(angles)
            at = 13 * k + len(_BEFORE)
            for i, out in enumerate(outputs):
                out[:, at : at + 3] = angles[offsets[i] : offsets[i + 1]]
        return outputs

    def _angles(self, R, manipulator, locate):
        """Check the rotation matrices of one block and return their angles."""
        M = np.ascontiguousarray(R.transpose(1, 2, 0))
        self._check_rotations(M, manipulator, locate)
        angles, dist = _euler_from_rotation(_nearest_rotation(M), self.convention)
        locked = np.flatnonzero(dist < _GIMBAL_EPS)
        if len(locked):
            row, frame = locate(int(locked[0]))
            warnings.warn(
                f"EulerFeatures: the {manipulator} orientation is at gimbal lock "
                f"for convention {self.convention!r} in {len(locked)} frame(s), "
                f"first in {row}, frame {frame}: there only the sum or difference "
                "of the first and third angles is defined and the third is set to "
                "0, so these angles may jump. Another convention may avoid it.",
                UserWarning,
            )
        return angles

    def _check_rotations(self, M, manipulator, locate):
        """Raise if a matrix of the entry-major (3, 3, n) `M` is not a rotation."""
        det, err = _rotation_errors(M)
        bad = det <= 0
        if self.check_rotation:
            bad |= err > self.rotation_tol
        if bad.any():
            g = int(np.flatnonzero(bad)[0])
            row, frame = locate(g)
            first = block_slice(manipulator).start + _ROT[0]
            orth = err[g]
            raise ValueError(
                f"EulerFeatures: {row}, frame {frame}: the {manipulator} rotation "
                f"block (columns {first}..{first + 8}, {manipulator}_rot_R11.."
                f"{manipulator}_rot_R33) is not a rotation matrix: "
                f"max|R R^T - I| = {orth:.3g} (rotation_tol={self.rotation_tol}), "
                f"det(R) = {det[g]:.4g} (expected > 0). Real JIGSAWS matrices are "
                "orthonormal to about 4e-3 with det(R) close to 1; check the column "
                "layout of the data, or raise rotation_tol."
            )

    def get_feature_names_out(self, input_features=None):
        """Names of the output features, e.g. ``PSML_pos_x``, ``PSML_euler_x``.

        Parameters
        ----------
        input_features : array-like of str or None, default=None
            Input column names; only checked for length (76).

        Returns
        -------
        feature_names_out : ndarray of str objects
            ``13 * len(manipulators)`` names.
        """
        self._channel_names_in(input_features)
        fields = (
            [BLOCK_FIELDS[i] for i in _BEFORE]
            + _angle_names(self.convention)
            + [BLOCK_FIELDS[i] for i in _AFTER]
        )
        names = [f"{m}_{f}" for m in self._check_manipulators() for f in fields]
        return np.asarray(names, dtype=object)

    def stream(self):
        """The streaming form: angles unwrapped over the whole stream.

        Frames pushed in chunks give what :meth:`transform` gives on one row
        holding all of them: :func:`numpy.unwrap` is causal (the correction
        of a frame depends on the frames before it only), so the stream
        carries the last raw angles and the running sum of corrections from
        one chunk to the next, and adds them as one cumulative sum over the
        whole row would. Applying :meth:`transform` to each chunk instead
        would restart the unwrapping at every chunk. The equality is to
        float64 rounding: numpy's vectorized arithmetic may round a frame's
        angle one unit in the last place differently depending on how many
        frames it is computed with.

        Returns
        -------
        stream : object
            With ``push(frames)`` (an array ``(n_frames, 76)``; returns its
            ``(n_frames, 13 * len(manipulators))`` features), ``check(frames,
            first=None)`` (raises as ``push`` would on a block that is not a
            rotation, naming the frame by its position in the stream, and
            changes nothing), ``reset()`` and ``factor`` (1).

        Examples
        --------
        >>> import numpy as np
        >>> from sksiam.transformations import EulerFeatures
        >>> from sksiam.utils import block_slice
        >>> theta = np.linspace(0, 4 * np.pi, 9)     # two turns about z
        >>> frames = np.zeros((9, 76))
        >>> for m in ("MTML", "MTMR", "PSML", "PSMR"):
        ...     frames[:, block_slice(m)][:, 3:12] = np.eye(3).ravel()
        >>> psml = frames[:, block_slice("PSML")]     # a view: R11 R12 R21 R22
        >>> psml[:, 3], psml[:, 4] = np.cos(theta), -np.sin(theta)
        >>> psml[:, 6], psml[:, 7] = np.sin(theta), np.cos(theta)
        >>> euler = EulerFeatures().fit([frames])
        >>> stream = euler.stream()
        >>> out = np.concatenate([stream.push(frames[:4]), stream.push(frames[4:])])
        >>> np.allclose(out, euler.transform([frames])[0], rtol=0, atol=1e-12)
        True
        >>> np.allclose(out[:, 5], theta)            # PSML_euler_z, unwrapped
        True
        >>> np.allclose(euler.transform([frames[4:]])[0][:, 5], theta[4:])
        False
        """
        check_is_fitted(self)
        return _EulerStream(self)


class _EulerStream:
    """EulerFeatures.stream(): see there."""

    factor = 1

    def __init__(self, step):
        self.step = step
        # The same transformer giving raw angles, unwrapped here over the stream.
        self._raw = copy.copy(step)
        self._raw.unwrap, self._raw.degrees = False, False
        names = step.get_feature_names_out()
        self._used = step._used_columns(step._check_manipulators())
        self._angle_columns = np.flatnonzero(["_euler_" in n for n in names])
        self._n_out = len(names)
        self.reset()

    def reset(self):
        self.n_frames_seen = 0
        self._last = None  # raw angles of the previous frame
        self._correction = None  # running sum of np.unwrap's corrections

    def check(self, frames, first=None):
        """Raise if a rotation block of `frames` is not a rotation.

        `first` is the stream position of ``frames[0]`` (by default, the
        frames pushed so far), for the error message.
        """
        frames = check_chunk(self.step, frames)
        first = self.n_frames_seen if first is None else int(first)
        for m in self.step._check_manipulators():
            R = frames[:, block_slice(m)][:, _ROT].reshape(-1, 3, 3)
            # The test of transform (entry-major matrices), frames named in
            # the stream.
            self.step._check_rotations(
                R.transpose(1, 2, 0), m, lambda g: ("the stream", first + g)
            )
        return frames

    def push(self, frames):
        frames = self.check(frames)
        if len(frames) == 0:
            return np.empty((0, self._n_out))
        # Messages name frames by their position in the stream, as check does.
        first = self.n_frames_seen
        check_finite_chunk(self.step, frames[:, self._used], first)
        out = self._raw._transform_arrays(
            [frames], lambda i: "the stream", lambda g: ("the stream", first + g)
        )[0]
        a = out[:, self._angle_columns]
        if self.step.unwrap:
            a, self._last, self._correction = _unwrap_after(
                a, self._last, self._correction
            )
        if self.step.degrees:
            a = np.degrees(a)
        out[:, self._angle_columns] = a
        self.n_frames_seen += len(frames)
        return out


def _unwrap_after(a, last, correction):
    """``np.unwrap(a, axis=0)`` continued from a stream's previous chunk.

    `last` holds the raw angles of the frame before `a` and `correction` the
    running sum of corrections up to it (both None at the stream's start).
    Returns the unwrapped `a` and the new `last` and `correction`. The
    arithmetic is numpy's (period 2 pi), and the corrections are summed from
    the carried sum, so that every partial sum is the same float as in one
    cumulative sum over the whole stream.
    """
    period = 2 * np.pi
    if last is None:
        head, p = a[:1], a
        correction = np.zeros(a.shape[1])
    else:
        head, p = a[:0], np.concatenate([last[None], a])
    last = a[-1].copy()
    dd = np.diff(p, axis=0)
    if len(dd) == 0:
        return head, last, correction
    high = period / 2
    ddmod = np.mod(dd + high, period) - high
    np.copyto(ddmod, high, where=(ddmod == -high) & (dd > 0))
    ph_correct = ddmod - dd
    np.copyto(ph_correct, 0, where=np.abs(dd) < high)
    running = np.cumsum(np.concatenate([correction[None], ph_correct]), axis=0)
    return np.concatenate([head, p[1:] + running[1:]]), last, running[-1]
