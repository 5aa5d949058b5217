"""underact: mechanics of underactuated robot hands (Odhner & Dollar 2015) on Pinocchio.

The public API, imported lazily so that ``import underact`` stays cheap::

    import underact
    hand = underact.load_hand("ihy-pinch")                 # HandModel
    grasp = underact.Grasp(hand, underact.parse_object("cylinder:diameter=25mm"), "rolling")
    ig = underact.initial_grasp(grasp, squeeze=0.002)      # close, contact, squeeze 2 mm
    stability = underact.analyse_stability(ig.equilibrium)
    sensitivity = underact.analyse_sensitivity(ig.equilibrium, stability)  # C, M, K
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_EXPORTS = {
    "load_hand": "underact.api",
    "HandModel": "underact.model",
    "Grasp": "underact.grasp",
    "ContactClosure": "underact.grasp",
    "ObjectShape": "underact.objects",
    "parse_object": "underact.objects",
    "mobility": "underact.analysis.mobility",
    "MobilityCount": "underact.analysis.mobility",
    "UnderactError": "underact.errors",
    "HandDescriptionError": "underact.errors",
    "InvalidArgumentError": "underact.errors",
    "UnknownNameError": "underact.errors",
    "GraspError": "underact.errors",
    "ModelError": "underact.errors",
    "build_equilibrium": "underact.equilibrium",
    "solve_equilibrium": "underact.equilibrium",
    "solve_equilibria": "underact.equilibrium",
    "SolverSettings": "underact.equilibrium",
    "Equilibrium": "underact.equilibrium",
    "EquilibriumProblem": "underact.equilibrium",
    "EquilibriumNotFound": "underact.equilibrium",
    "initial_grasp": "underact.grasping",
    "InitialGrasp": "underact.grasping",
    "analyse_stability": "underact.analysis.stability",
    "Stability": "underact.analysis.stability",
    "analyse_sensitivity": "underact.analysis.sensitivity",
    "Sensitivity": "underact.analysis.sensitivity",
    "SensitivityUndefined": "underact.analysis.sensitivity",
    "design_rules": "underact.analysis.design_rules",
    "DesignRules": "underact.analysis.design_rules",
    "build_report": "underact.report",
    "Report": "underact.report",
    "sweep": "underact.sweeping",
    "SweepResult": "underact.sweeping",
}

__all__ = [
    "ContactClosure",
    "DesignRules",
    "Equilibrium",
    "EquilibriumNotFound",
    "EquilibriumProblem",
    "Grasp",
    "GraspError",
    "HandDescriptionError",
    "HandModel",
    "InitialGrasp",
    "InvalidArgumentError",
    "MobilityCount",
    "ModelError",
    "ObjectShape",
    "Report",
    "Sensitivity",
    "SensitivityUndefined",
    "SolverSettings",
    "Stability",
    "SweepResult",
    "UnderactError",
    "UnknownNameError",
    "analyse_sensitivity",
    "analyse_stability",
    "build_equilibrium",
    "build_report",
    "design_rules",
    "initial_grasp",
    "load_hand",
    "mobility",
    "parse_object",
    "solve_equilibria",
    "solve_equilibrium",
    "sweep",
]

if TYPE_CHECKING:
    from underact.analysis.design_rules import DesignRules, design_rules
    from underact.analysis.mobility import MobilityCount, mobility
    from underact.analysis.sensitivity import Sensitivity, SensitivityUndefined, analyse_sensitivity
    from underact.analysis.stability import Stability, analyse_stability
    from underact.api import load_hand
    from underact.equilibrium import (
        Equilibrium,
        EquilibriumNotFound,
        EquilibriumProblem,
        SolverSettings,
        build_equilibrium,
        solve_equilibria,
        solve_equilibrium,
    )
    from underact.errors import (
        GraspError,
        HandDescriptionError,
        InvalidArgumentError,
        ModelError,
        UnderactError,
        UnknownNameError,
    )
    from underact.grasp import ContactClosure, Grasp
    from underact.grasping import InitialGrasp, initial_grasp
    from underact.model import HandModel
    from underact.objects import ObjectShape, parse_object
    from underact.report import Report, build_report
    from underact.sweeping import SweepResult, sweep


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'underact' has no attribute {name!r}")
    return getattr(import_module(module), name)
