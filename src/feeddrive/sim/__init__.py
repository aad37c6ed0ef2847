"""The nonlinear feed-drive simulator (the paper's Figure 1) and its linearization."""

from feeddrive.sim.drive import DEFAULT_LINE_PHASE, FeedDrive
from feeddrive.sim.linear import LinearDrive, linearize
from feeddrive.sim.params import DriveParams
from feeddrive.sim.record import SimRecord

__all__ = [
    "FeedDrive",
    "DriveParams",
    "SimRecord",
    "LinearDrive",
    "linearize",
    "DEFAULT_LINE_PHASE",
]
