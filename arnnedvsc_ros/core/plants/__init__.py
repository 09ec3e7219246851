"""Plant models: the NARMA Examples 1-2 and the differential mobile robot (Example 3)."""

from .base import NominalModel, Plant
from .dmr import DMRPlant
from .dmr_model import dmr_derivative, linear_matrices
from .dmr_nominal import DMRNominal, euler_step
from .dmr_params import DMRParams
from .friction import (
    FrictionLaw,
    karnopp_friction,
    nominal_friction,
    slip_friction,
    stick_friction,
)
from .narma import Example1Nominal, NarmaPlant, disturbance, narma_output, true_parts

__all__ = [
    "DMRNominal",
    "DMRParams",
    "DMRPlant",
    "Example1Nominal",
    "FrictionLaw",
    "NarmaPlant",
    "NominalModel",
    "Plant",
    "disturbance",
    "dmr_derivative",
    "euler_step",
    "karnopp_friction",
    "linear_matrices",
    "narma_output",
    "nominal_friction",
    "slip_friction",
    "stick_friction",
    "true_parts",
]
