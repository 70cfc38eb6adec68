"""Rotation matrices to Euler angles: the paper's kinematic features."""

import warnings
from numbers import Real

import numpy as np
from scipy.spatial.transform import Rotation
from sklearn.base import _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted

from ..utils import BLOCK_FIELDS, KINEMATICS_FEATURE_NAMES, MANIPULATORS, block_slice
from ._base import _RowTransformer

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
    The conversion uses :class:`scipy.spatial.transform.Rotation`. Since the
    JIGSAWS matrices are only approximately orthonormal,
    :meth:`~scipy.spatial.transform.Rotation.from_matrix` first projects each
    one onto the nearest rotation (orthogonal Procrustes); the angles are
    those of that rotation. On real data the projection moves the entries by
    about 1e-6.

    At gimbal lock (middle angle at +-pi/2, or 0 / pi for sequences such as
    ``"zxz"``) only the sum or difference of the first and third angles is
    defined; scipy then sets the third angle to 0. The angles still give the
    right rotation, but the first and third angles may jump between
    neighbouring frames near gimbal lock, which unwrapping cannot remove. A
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
        manips = list(self.manipulators)
        if not manips:
            raise ValueError("EulerFeatures: manipulators is empty; name at least one.")
        for m in manips:
            if m not in MANIPULATORS:
                raise ValueError(
                    f"EulerFeatures: unknown manipulator {m!r} in manipulators; "
                    f"choose from {list(MANIPULATORS)}."
                )
        if len(set(manips)) != len(manips):
            raise ValueError(
                f"EulerFeatures: manipulators {manips} names a manipulator twice."
            )
        return manips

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
        manips = self._check_manipulators()
        arrays, where, kind = self._validate_rows(X, reset=False)
        self._check_finite(arrays, where, self._used_columns(manips))
        lengths = np.array([len(a) for a in arrays])
        offsets = np.concatenate([[0], np.cumsum(lengths)])
        frames = np.concatenate(arrays, axis=0) if len(arrays) > 1 else arrays[0]

        def locate(g):
            i = int(np.searchsorted(offsets, g, side="right") - 1)
            return where(i), int(g - offsets[i])

        parts = []
        for m in manips:
            block = frames[:, block_slice(m)]
            angles = self._angles(block[:, _ROT].reshape(-1, 3, 3), m, locate)
            parts.append((block, angles))

        outputs = []
        for i in range(len(arrays)):
            sl = slice(offsets[i], offsets[i + 1])
            cols = []
            for block, angles in parts:
                a = angles[sl]
                if self.unwrap:
                    a = np.unwrap(a, axis=0)
                if self.degrees:
                    a = np.degrees(a)
                cols += [block[sl][:, _BEFORE], a, block[sl][:, _AFTER]]
            outputs.append(np.concatenate(cols, axis=1))
        return self._wrap(X, outputs, kind)

    def _angles(self, R, manipulator, locate):
        """Check the rotation matrices of one block and return their angles."""
        # Triple product: much faster than np.linalg.det on many 3x3 matrices.
        det = np.einsum("ni,ni->n", R[:, 0], np.cross(R[:, 1], R[:, 2]))
        bad = det <= 0
        if self.check_rotation:
            gram = np.einsum("nij,nkj->nik", R, R) - np.eye(3)
            err = np.abs(gram).max(axis=(1, 2))
            bad |= err > self.rotation_tol
        if bad.any():
            g = int(np.flatnonzero(bad)[0])
            row, frame = locate(g)
            first = block_slice(manipulator).start + _ROT[0]
            orth = np.abs(R[g] @ R[g].T - np.eye(3)).max()
            raise ValueError(
                f"EulerFeatures: {row}, frame {frame}: the {manipulator} rotation "
                f"block (columns {first}..{first + 8}, {manipulator}_rot_R11.."
                f"{manipulator}_rot_R33) is not a rotation matrix: "
                f"max|R R^T - I| = {orth:.3g} (rotation_tol={self.rotation_tol}), "
                f"det(R) = {det[g]:.4g} (expected > 0). Real JIGSAWS matrices are "
                "orthonormal to about 4e-3 with det(R) close to 1; check the column "
                "layout of the data, or raise rotation_tol."
            )
        angles = Rotation.from_matrix(R).as_euler(
            self.convention, suppress_warnings=True
        )
        mid = angles[:, 1]
        if self.convention[0].lower() == self.convention[2].lower():
            dist = np.minimum(np.abs(mid), np.abs(np.pi - mid))
        else:
            dist = np.abs(np.pi / 2 - np.abs(mid))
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
