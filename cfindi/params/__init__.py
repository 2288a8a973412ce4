"""Vehicle parameters as data: ``data/vehicles.toml`` -> frozen :class:`VehicleParams`."""
from __future__ import annotations

from cfindi.params.vehicle import (
    ROTOR_SPIN_Z,
    MotorMap,
    VehicleParams,
    available_vehicles,
    load_vehicle,
    vehicle_from_table,
)

__all__ = ["ROTOR_SPIN_Z", "MotorMap", "VehicleParams", "available_vehicles", "load_vehicle",
           "vehicle_from_table"]
