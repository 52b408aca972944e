"""The control core: pure functions and small stateful filters, no I/O, no clocks."""

from .contact import DeltaWindow, FootContactDetector, SlipMonitor, SurfaceNormal, beta_of, dcc_of, delta_of
from .law import ForceController, HybridController, MotionController, approach_force, pose_errors, selection_matrix
from .observer import MomentumObserver, ee_force_on_surface
from .state import MotionReference, VehicleState

__all__ = [
    "DeltaWindow",
    "FootContactDetector",
    "ForceController",
    "HybridController",
    "MomentumObserver",
    "MotionController",
    "MotionReference",
    "SlipMonitor",
    "SurfaceNormal",
    "VehicleState",
    "approach_force",
    "beta_of",
    "dcc_of",
    "delta_of",
    "ee_force_on_surface",
    "pose_errors",
    "selection_matrix",
]
