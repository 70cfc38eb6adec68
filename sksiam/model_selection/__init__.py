"""Cross-validation splitters of the JIGSAWS evaluation protocols."""

from ._split import LeaveOneSupertrialOut, LeaveOneUserOut

__all__ = ["LeaveOneSupertrialOut", "LeaveOneUserOut"]
