"""Several vehicles from one host: swarm missions, the separation monitor, land all.

    from cfindi.swarm import SwarmRunner, load_swarm_mission
    report = SwarmRunner(load_swarm_mission("missions/swarm/pair.toml"), out_dir="out").run()

See docs/swarm.md. Each vehicle flies through the single-vehicle code (:mod:`cfindi.mission`,
:mod:`cfindi.offboard`); this package adds the barriers, the monitor and the swarm report.
"""
from __future__ import annotations

from cfindi.swarm.report import SwarmReport
from cfindi.swarm.runner import SwarmRunner, closest_pair
from cfindi.swarm.spec import SwarmMission, is_swarm_file, load_swarm_mission, swarm_from_dict

__all__ = ["SwarmMission", "SwarmReport", "SwarmRunner", "closest_pair", "is_swarm_file",
           "load_swarm_mission", "swarm_from_dict"]
