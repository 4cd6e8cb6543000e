"""Vehicle models: a builder of lumped vertical multibody models and the thesis presets."""

from railenv.vehicles.builder import VehicleBuilder, mirrored
from railenv.vehicles.catalogue import DEFAULT_VEHICLE, VEHICLE_NAMES, resolve_vehicle
from railenv.vehicles.components import (
    BodyPoint,
    ElasticMode,
    RailContact,
    RigidBody,
    SpringDamper,
)
from railenv.vehicles.model import VehicleModel
from railenv.vehicles.presets import (
    PRESETS,
    FullCar17Parameters,
    HalfCar6Parameters,
    HalfCar10Parameters,
    full_car_17dof,
    half_car_6dof,
    half_car_10dof,
)
from railenv.vehicles.toml_io import example_path, from_dict, load

__all__ = [
    "DEFAULT_VEHICLE",
    "PRESETS",
    "VEHICLE_NAMES",
    "BodyPoint",
    "ElasticMode",
    "FullCar17Parameters",
    "HalfCar6Parameters",
    "HalfCar10Parameters",
    "RailContact",
    "RigidBody",
    "SpringDamper",
    "VehicleBuilder",
    "VehicleModel",
    "example_path",
    "from_dict",
    "full_car_17dof",
    "half_car_6dof",
    "half_car_10dof",
    "load",
    "mirrored",
    "resolve_vehicle",
]
