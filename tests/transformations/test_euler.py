"""Tests of EulerFeatures: angles, layout, wrap-around, gimbal lock, checks."""

import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation
from sklearn.base import clone
from sklearn.utils._param_validation import InvalidParameterError

from sksiam.transformations import EulerFeatures
from sksiam.utils import (
    BLOCK_FIELDS,
    KINEMATICS_FEATURE_NAMES,
    MANIPULATORS,
    block_slice,
)

ROT = slice(3, 12)
KEPT = [i for i, f in enumerate(BLOCK_FIELDS) if not f.startswith("rot_")]


def _principal_angles(rng, n, convention):
    """Random angles inside the range as_euler returns."""
    first = rng.uniform(-np.pi, np.pi, size=n)
    third = rng.uniform(-np.pi, np.pi, size=n)
    if convention[0].lower() == convention[2].lower():
        middle = rng.uniform(0.05, np.pi - 0.05, size=n)
    else:
        middle = rng.uniform(-np.pi / 2 + 0.05, np.pi / 2 - 0.05, size=n)
    return np.column_stack([first, middle, third])


@pytest.mark.parametrize("convention", ["xyz", "ZYX", "ZXY", "zxz", "YZY"])
def test_round_trip_recovers_known_angles(make_kinematics, convention):
    rng = np.random.default_rng(1)
    angles = _principal_angles(rng, 40, convention)
    X = make_kinematics(angles, convention)
    out = EulerFeatures(convention=convention, unwrap=False).fit_transform([X])[0]
    for k in range(2):  # PSML, PSMR
        np.testing.assert_allclose(out[:, 13 * k + 3 : 13 * k + 6], angles, atol=1e-9)


def test_layout_keeps_other_columns_exactly(identity_kinematics):
    X = identity_kinematics(7, seed=3)
    out = EulerFeatures(manipulators=("PSMR", "MTML")).fit_transform([X])[0]
    assert out.shape == (7, 26)
    for k, m in enumerate(("PSMR", "MTML")):
        block = X[:, block_slice(m)]
        got = out[:, 13 * k : 13 * (k + 1)]
        np.testing.assert_array_equal(got[:, :3], block[:, :3])  # position
        np.testing.assert_array_equal(got[:, 6:], block[:, 12:])  # velocities, grip
        np.testing.assert_allclose(got[:, 3:6], 0.0, atol=1e-12)  # identity


def test_feature_names():
    names = EulerFeatures().fit([np.eye(1, 76)]).get_feature_names_out()
    # The identity row above is not a rotation, but fit only checks the layout.
    assert len(names) == 26
    expected_psml = [
        "PSML_pos_x",
        "PSML_pos_y",
        "PSML_pos_z",
        "PSML_euler_x",
        "PSML_euler_y",
        "PSML_euler_z",
        "PSML_vel_x",
        "PSML_vel_y",
        "PSML_vel_z",
        "PSML_angvel_x",
        "PSML_angvel_y",
        "PSML_angvel_z",
        "PSML_gripper",
    ]
    assert names[:13].tolist() == expected_psml
    assert names[13:].tolist() == [n.replace("PSML", "PSMR") for n in expected_psml]
    zyx = EulerFeatures(convention="ZYX").fit([np.eye(1, 76)])
    assert zyx.get_feature_names_out()[3:6].tolist() == [
        "PSML_euler_z",
        "PSML_euler_y",
        "PSML_euler_x",
    ]
    zxz = EulerFeatures(convention="zxz").fit([np.eye(1, 76)])
    assert zxz.get_feature_names_out()[3:6].tolist() == [
        "PSML_euler_z1",
        "PSML_euler_x2",
        "PSML_euler_z3",
    ]
    with pytest.raises(ValueError, match="76 input channels"):
        zxz.get_feature_names_out(["a", "b"])


def test_all_manipulators_give_13_features_each(identity_kinematics):
    X = identity_kinematics(4)
    est = EulerFeatures(manipulators=MANIPULATORS).fit([X])
    assert est.transform([X])[0].shape == (4, 52)
    assert len(est.get_feature_names_out()) == 52


def _crossing_angles(n=61):
    """Third angle moving smoothly from pi - 0.3 to pi + 0.3 (crosses +pi)."""
    angles = np.zeros((n, 3))
    angles[:, 0] = 0.2
    angles[:, 1] = 0.1
    angles[:, 2] = np.linspace(np.pi - 0.3, np.pi + 0.3, n)
    return angles


def test_unwrap_removes_the_two_pi_jump_at_plus_minus_pi(make_kinematics):
    angles = _crossing_angles()
    X = make_kinematics(angles)
    wrapped = EulerFeatures(unwrap=False).fit_transform([X])[0][:, 5]
    unwrapped = EulerFeatures(unwrap=True).fit_transform([X])[0][:, 5]
    # Without unwrapping the angle jumps by about -2*pi once, at the crossing.
    steps = np.diff(wrapped)
    assert np.sum(np.abs(steps) > np.pi) == 1
    assert steps.min() == pytest.approx(-2 * np.pi + 0.01, abs=1e-6)
    np.testing.assert_allclose(wrapped, np.angle(np.exp(1j * angles[:, 2])), atol=1e-9)
    # With unwrapping it continues smoothly past pi, as the motion does.
    np.testing.assert_allclose(unwrapped, angles[:, 2], atol=1e-9)
    assert unwrapped.max() > np.pi


def test_unwrap_is_per_row(make_kinematics):
    angles = _crossing_angles()
    X = make_kinematics(angles)
    est = EulerFeatures().fit([X])
    # The second row starts after the crossing: it starts in the principal range
    # instead of continuing the first row's unwrapped angle.
    first, second = est.transform([X[:40], X[40:]])
    np.testing.assert_allclose(first[:, 5], angles[:40, 2], atol=1e-9)
    np.testing.assert_allclose(second[:, 5], angles[40:, 2] - 2 * np.pi, atol=1e-9)


def test_degrees(make_kinematics):
    X = make_kinematics(_crossing_angles())
    rad = EulerFeatures().fit_transform([X])[0]
    deg = EulerFeatures(degrees=True).fit_transform([X])[0]
    np.testing.assert_allclose(deg[:, 3:6], np.degrees(rad[:, 3:6]))
    np.testing.assert_array_equal(deg[:, :3], rad[:, :3])


@pytest.mark.parametrize("convention, middle", [("xyz", np.pi / 2), ("zxz", 0.0)])
def test_gimbal_lock_warns_and_still_gives_the_rotation(
    make_kinematics, convention, middle
):
    angles = np.array([[0.3, 0.5, 0.2]] * 5)
    angles[3, 1] = middle
    X = make_kinematics(angles, convention)
    est = EulerFeatures(convention=convention, unwrap=False).fit([X])
    with pytest.warns(
        UserWarning, match=r"gimbal lock .* 1 frame\(s\), first in X row 1, frame 3"
    ):
        out = est.transform([X[:1], X])[1]
    # At gimbal lock the third angle is set to 0 and the first absorbs it...
    assert out[3, 5] == 0.0
    # ... and the angles still give the same rotation.
    R_in = X[3, block_slice("PSML")][ROT].reshape(3, 3)
    R_out = Rotation.from_euler(convention, out[3, 3:6]).as_matrix()
    np.testing.assert_allclose(R_out, R_in, atol=1e-9)
    # Frames away from the singularity keep their angles.
    np.testing.assert_allclose(out[[0, 1, 2, 4], 3:6], angles[[0, 1, 2, 4]], atol=1e-9)


def test_near_gimbal_lock_is_exact_and_silent(make_kinematics):
    # Closer to gimbal lock than any real JIGSAWS frame (about 1.4e-3 rad).
    angles = np.array([[0.3, np.pi / 2 - 1e-4, -0.2]])
    X = make_kinematics(angles)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = EulerFeatures().fit_transform([X])[0]
    np.testing.assert_allclose(out[0, 3:6], angles[0], atol=1e-6)


def test_rotation_check_names_row_frame_and_block(identity_kinematics):
    good = identity_kinematics(6)
    bad = good.copy()
    sl = block_slice("PSMR")
    bad[4, sl.start + 3 : sl.start + 12] *= 1.1  # no longer orthonormal
    est = EulerFeatures().fit([good])
    with pytest.raises(ValueError, match=r"X row 1, frame 4: the PSMR rotation block"):
        est.transform([good, bad])
    # With the check off the matrix is projected onto the nearest rotation.
    loose = EulerFeatures(check_rotation=False).fit([good])
    np.testing.assert_allclose(
        loose.transform([bad])[0], loose.transform([good])[0], atol=1e-12
    )


def test_rotation_tol_is_a_parameter(make_kinematics):
    X = make_kinematics(_principal_angles(np.random.default_rng(0), 3, "xyz"))
    sl = block_slice("PSML")
    X[1, sl.start + 3] += 5e-3  # like the worst real JIGSAWS frames
    EulerFeatures().fit_transform([X])  # default tolerance 1e-2 accepts it
    with pytest.raises(ValueError, match=r"frame 1: the PSML.*rotation_tol=0.001"):
        EulerFeatures(rotation_tol=1e-3).fit_transform([X])


def test_reflection_is_rejected_even_without_the_check(identity_kinematics):
    X = identity_kinematics(3)
    sl = block_slice("PSML")
    X[2, sl.start + 3 : sl.start + 12] = np.diag([1.0, 1.0, -1.0]).ravel()
    for check in (True, False):
        est = EulerFeatures(check_rotation=check).fit([X])
        with pytest.raises(ValueError, match=r"frame 2: the PSML.*det\(R\) = -1"):
            est.transform([X])


def test_dataframe_columns_and_index_pass_through(identity_kinematics):
    df = pd.DataFrame(
        {
            "trial": ["a", "b"],
            "kinematics": [identity_kinematics(5), identity_kinematics(3, seed=1)],
            "gesture": ["G1", "G2"],
        },
        index=[10, 20],
    )
    out = EulerFeatures().fit_transform(df)
    assert list(out.columns) == list(df.columns)
    assert out.index.tolist() == [10, 20]
    assert out["trial"].tolist() == ["a", "b"]
    assert [k.shape for k in out["kinematics"]] == [(5, 26), (3, 26)]
    assert df["kinematics"].iloc[0].shape == (5, 76)  # input untouched


def test_numeric_array_is_one_sequence(identity_kinematics):
    X = identity_kinematics(5)
    out = EulerFeatures().fit_transform(X)
    assert isinstance(out, np.ndarray) and out.shape == (5, 26)
    np.testing.assert_array_equal(out, EulerFeatures().fit_transform([X])[0])


def test_wrong_column_count_names_row_and_counts(identity_kinematics):
    est = EulerFeatures().fit([identity_kinematics(2)])
    with pytest.raises(
        ValueError, match=r"X row 1 has 75 feature\(s\).*expected the 76"
    ):
        est.transform([identity_kinematics(2), identity_kinematics(2)[:, :75]])


def test_nan_in_used_columns_raises_but_not_in_unused(identity_kinematics):
    X = identity_kinematics(4)
    est = EulerFeatures().fit([X])
    unused = X.copy()
    unused[2, block_slice("MTML").start] = np.nan
    assert est.transform([unused])[0].shape == (4, 26)
    used = X.copy()
    used[2, block_slice("PSMR").start] = np.inf
    with pytest.raises(ValueError, match=r"X row 0 contains NaN or infinity .*frame 2"):
        est.transform([used])


@pytest.mark.parametrize(
    "params, error, match",
    [
        ({"manipulators": ("PSML", "XYZ")}, InvalidParameterError, "'XYZ'. unknown"),
        ({"manipulators": ("PSML", "PSML")}, InvalidParameterError, "twice"),
        ({"manipulators": ()}, InvalidParameterError, "empty"),
        ({"manipulators": "PSML"}, InvalidParameterError, "manipulators"),
        ({"convention": "xyx1"}, InvalidParameterError, "convention"),
        ({"convention": "xYz"}, InvalidParameterError, "convention"),
        ({"rotation_tol": 0.0}, InvalidParameterError, "rotation_tol"),
    ],
)
def test_invalid_parameters(identity_kinematics, params, error, match):
    with pytest.raises(error, match=match):
        EulerFeatures(**params).fit([identity_kinematics(2)])


def test_transform_before_fit_raises(identity_kinematics):
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        EulerFeatures().transform([identity_kinematics(2)])


def test_clone_and_params():
    est = EulerFeatures(manipulators=("PSMR",), convention="ZYX", degrees=True)
    assert clone(est).get_params() == est.get_params()


rotation_quats = arrays(
    np.float64,
    st.tuples(st.integers(1, 25), st.just(4)),
    elements=st.floats(-1, 1, allow_nan=False),
).filter(lambda q: (np.linalg.norm(q, axis=1) > 0.1).all())


@settings(max_examples=30, deadline=None)
@given(
    quats=rotation_quats,
    convention=st.sampled_from(["xyz", "XYZ", "zyx", "ZXZ", "yxz"]),
    unwrap=st.booleans(),
)
def test_property_angles_give_back_the_rotations(quats, convention, unwrap):
    n = len(quats)
    X = np.random.default_rng(n).normal(size=(n, len(KINEMATICS_FEATURE_NAMES)))
    R = Rotation.from_quat(quats).as_matrix()
    for m in MANIPULATORS:
        sl = block_slice(m)
        X[:, sl.start + 3 : sl.start + 12] = R.reshape(n, 9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # random data may hit gimbal lock
        out = EulerFeatures(convention=convention, unwrap=unwrap).fit_transform([X])[0]
    assert out.shape == (n, 26)
    for k, m in enumerate(("PSML", "PSMR")):
        got = Rotation.from_euler(convention, out[:, 13 * k + 3 : 13 * k + 6])
        # Within 1e-7 rad of gimbal lock the third angle is set to 0 (as scipy
        # does), which leaves an error of up to twice that distance.
        np.testing.assert_allclose(got.as_matrix(), R, atol=2.5e-7)
        np.testing.assert_array_equal(
            np.delete(out[:, 13 * k : 13 * (k + 1)], [3, 4, 5], axis=1),
            X[:, block_slice(m)][:, KEPT],
        )


def test_sklearn_contract_on_real_shaped_data(make_kinematics, tmp_path):
    # scikit-learn's common checks feed random data with few columns, which
    # EulerFeatures rejects; these are the same checks on 76-column data.
    import pickle

    X = make_kinematics(_principal_angles(np.random.default_rng(2), 12, "xyz"))
    X_before = X.copy()
    est = EulerFeatures()
    params = est.get_params()
    assert est.fit(X) is est
    assert est.get_params() == params  # fit does not change parameters
    assert est.n_features_in_ == 76 and est.n_channels_in_ == 76
    out = est.transform(X)
    np.testing.assert_array_equal(X, X_before)  # input not modified
    np.testing.assert_array_equal(est.fit(X).transform(X), out)  # idempotent
    np.testing.assert_array_equal(est.fit_transform(X), out)
    restored = pickle.loads(pickle.dumps(est))
    np.testing.assert_array_equal(restored.transform(X), out)
    readonly = X.copy()
    readonly.flags.writeable = False
    np.testing.assert_array_equal(est.transform(readonly), out)
    np.testing.assert_allclose(est.transform(X.astype(np.float32)), out, atol=1e-5)
    np.testing.assert_array_equal(est.transform(np.asfortranarray(X)), out)
    with pytest.raises(ValueError, match="X has 75 features, but EulerFeatures"):
        est.transform(X[:, :75])
    with pytest.raises(ValueError, match="NaN"):
        bad = X.copy()
        bad[0, 40] = np.nan
        EulerFeatures().fit(bad)
