"""Control allocation: body wrench -> rotor thrusts (and tilts) -> normalised commands."""

from __future__ import annotations

from ..vehicle import VehicleModel
from .base import AllocationResult, Allocator
from .fixed_tilt import FixedTiltAllocator
from .thrust_curve import command_to_thrust, thrust_to_command
from .tiltable import TiltableArmAllocator

__all__ = [
    "AllocationResult",
    "Allocator",
    "FixedTiltAllocator",
    "TiltableArmAllocator",
    "command_to_thrust",
    "make_allocator",
    "thrust_to_command",
]


def make_allocator(model: VehicleModel) -> Allocator:
    """The allocator the vehicle model asks for (``vehicle.allocator``)."""
    if model.allocator == "tiltable_arm":
        return TiltableArmAllocator(model)
    return FixedTiltAllocator(model)
