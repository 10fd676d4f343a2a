"""Plant library: valves, actuators, loads, fluid and composed servo plants.

Every model is written once (nonlinear, numbers and CasADi symbols alike); linear models are
derived from it by exact differentiation (:meth:`Plant.linearize`).
"""

from workbench.plants.actuators import AsymmetricCylinder, RotaryActuator, SymmetricCylinder
from workbench.plants.base import OperatingPoint, Plant
from workbench.plants.compliant_servo import (
    CompliantResonances,
    CompliantServo,
    FlexibleCoupling,
    FlexibleMounting,
    Mode,
    SeriesSprings,
    load_feedback,
)
from workbench.plants.ehs_thesis import LuGreFriction, LuGreServo
from workbench.plants.flapper_nozzle import (
    ARMATURE_STIFFNESS_AS_PRINTED,
    ARMATURE_STIFFNESS_CORRECTED,
    FlapperNozzleValve,
)
from workbench.plants.flapper_nozzle_servo import FlapperNozzleForceServo, Pendulum
from workbench.plants.fluid import Fluid
from workbench.plants.fluid_properties import (
    MIL_PRF_5606H_LIMIT,
    MIL_PRF_5606H_PRODUCT_A,
    MIL_PRF_5606H_PRODUCT_B,
    ViscosityTable,
    fluid_at,
)
from workbench.plants.lever_load import LeverLoad, LeverServo
from workbench.plants.loads import MassLoad
from workbench.plants.manipulator_joint import (
    HystereticSecondOrderValve,
    LoadForceDynamics,
    SweptRotaryActuator,
    load_force_dynamics,
    supply_power,
)
from workbench.plants.pump_drives import PumpControlledDrive
from workbench.plants.rotary_vane import (
    DoubleVaneActuator,
    RotaryVaneChannel,
    ScaledVaneModel,
    load_pressure_linearization,
    null_point,
    vane_displacement,
)
from workbench.plants.servo import HydraulicCharacteristics, StrokeResonance, ValveControlledServo
from workbench.plants.transmission_line import TransmissionLine
from workbench.plants.valve_dynamics import FirstOrderValve, SecondOrderValve, StaticValve
from workbench.plants.valves import FourWayValve, ServoValve, ThreeWayValve, ValveCoefficients

__all__ = [
    "ARMATURE_STIFFNESS_AS_PRINTED", "ARMATURE_STIFFNESS_CORRECTED", "AsymmetricCylinder", "CompliantResonances",
    "CompliantServo", "DoubleVaneActuator", "FirstOrderValve", "FlapperNozzleForceServo", "FlapperNozzleValve",
    "FlexibleCoupling", "FlexibleMounting", "Fluid", "FourWayValve", "HydraulicCharacteristics",
    "HystereticSecondOrderValve", "LeverLoad", "LeverServo", "LoadForceDynamics", "LuGreFriction", "LuGreServo",
    "MIL_PRF_5606H_LIMIT", "MIL_PRF_5606H_PRODUCT_A", "MIL_PRF_5606H_PRODUCT_B", "MassLoad", "Mode",
    "OperatingPoint", "Pendulum", "Plant", "PumpControlledDrive", "RotaryActuator", "RotaryVaneChannel",
    "ScaledVaneModel", "SecondOrderValve", "SeriesSprings", "ServoValve", "StaticValve", "StrokeResonance",
    "SweptRotaryActuator", "SymmetricCylinder", "ThreeWayValve", "TransmissionLine", "ValveCoefficients",
    "ValveControlledServo", "ViscosityTable", "fluid_at", "load_feedback", "load_force_dynamics",
    "load_pressure_linearization", "null_point", "supply_power", "vane_displacement",
]
