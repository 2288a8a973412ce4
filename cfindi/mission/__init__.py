"""Missions: TOML files (or the equivalent Python API) flown by :class:`MissionRunner`.

    from cfindi.mission import load_mission, MissionRunner
    report = MissionRunner(load_mission("missions/demo.toml"), uri="udp://127.0.0.1:19850",
                           mode="onboard", out_dir="out").run()
"""
from __future__ import annotations

from cfindi.mission.builder import MissionBuilder
from cfindi.mission.criteria import Criterion, CriterionResult
from cfindi.mission.report import MissionReport, StepReport
from cfindi.mission.runner import MissionRunner, Progress
from cfindi.mission.spec import Mission, Step, load_mission, mission_from_dict

__all__ = ["Criterion", "CriterionResult", "Mission", "MissionBuilder", "MissionReport",
           "MissionRunner", "Progress",
           "Step", "StepReport", "load_mission", "mission_from_dict"]
