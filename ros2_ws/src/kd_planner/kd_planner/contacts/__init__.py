"""Dynamics-aware contact planning (thesis Sec. 3.3.2): surface selection by branch and bound.

Entry point: ``plan_contacts(terrain, robot, sequence, settings) -> ContactPlanResult``.
Scenarios: ``load_scenario(name)``, ``parse_scenario(text)``, ``list_scenarios()``.
"""

from kd_planner.contacts.branch_and_bound import (
    BranchAndBoundResult,
    BranchAndBoundSettings,
    solve_assignment,
    solve_branch_and_bound,
)
from kd_planner.contacts.conic_program import Affine, ConicProgramBuilder, MixedIntegerConicProgram
from kd_planner.contacts.formulation import ContactProblem, Linearization, build_contact_problem
from kd_planner.contacts.planner import plan_contacts
from kd_planner.contacts.result import ContactPlanResult
from kd_planner.contacts.scenario import ContactScenario, list_scenarios, load_scenario, parse_scenario
from kd_planner.contacts.sequence import (
    ContactPlannerSettings,
    ContactSequence,
    ContactSpec,
    ContactWeights,
    EffectorLimits,
    Goal,
)

__all__ = [
    "Affine",
    "BranchAndBoundResult",
    "BranchAndBoundSettings",
    "ConicProgramBuilder",
    "ContactPlanResult",
    "ContactPlannerSettings",
    "ContactProblem",
    "ContactScenario",
    "ContactSequence",
    "ContactSpec",
    "ContactWeights",
    "EffectorLimits",
    "Goal",
    "Linearization",
    "MixedIntegerConicProgram",
    "build_contact_problem",
    "list_scenarios",
    "load_scenario",
    "parse_scenario",
    "plan_contacts",
    "solve_assignment",
    "solve_branch_and_bound",
]
