"""Scenarios as data: YAML files of flight phases and disturbance events, and the engine that
turns them into set points and plant actions, seeded and deterministic."""

from .engine import FlightPlan
from .model import EVENTS, PHASES, Scenario, ScenarioError, load_scenario, scenario_from_mapping

__all__ = ["EVENTS", "PHASES", "FlightPlan", "Scenario", "ScenarioError", "load_scenario", "scenario_from_mapping"]
