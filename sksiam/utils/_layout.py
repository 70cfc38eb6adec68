"""The JIGSAWS kinematics column layout (76 columns, four manipulators)."""

__all__ = [
    "MANIPULATORS",
    "BLOCK_FIELDS",
    "BLOCK_SIZE",
    "KINEMATICS_FEATURE_NAMES",
    "block_slice",
]

#: Manipulators in file order: master left/right, patient-side left/right.
MANIPULATORS = ("MTML", "MTMR", "PSML", "PSMR")

#: Fields of one manipulator block of 19 columns, in file order.
BLOCK_FIELDS = (
    ["pos_x", "pos_y", "pos_z"]
    + [f"rot_R{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]
    + ["vel_x", "vel_y", "vel_z"]
    + ["angvel_x", "angvel_y", "angvel_z"]
    + ["gripper"]
)

BLOCK_SIZE = len(BLOCK_FIELDS)  # 19

#: The 76 column names, e.g. ``"PSML_rot_R11"``.
KINEMATICS_FEATURE_NAMES = [f"{m}_{f}" for m in MANIPULATORS for f in BLOCK_FIELDS]


def block_slice(manipulator):
    """Column slice of one manipulator's block in the 76-column layout.

    Parameters
    ----------
    manipulator : {"MTML", "MTMR", "PSML", "PSMR"}
        Manipulator name.

    Returns
    -------
    slice
        Its 19 columns.

    Examples
    --------
    >>> from sksiam.utils import block_slice
    >>> block_slice("PSML")
    slice(38, 57, None)
    """
    if manipulator not in MANIPULATORS:
        raise ValueError(
            f"Unknown manipulator {manipulator!r}; choose from {list(MANIPULATORS)}."
        )
    i = MANIPULATORS.index(manipulator)
    return slice(i * BLOCK_SIZE, (i + 1) * BLOCK_SIZE)
