"""One-command tuning (`cfindi tune`): preflight, baseline flight, identification flight(s),
estimation with gating, parameter diff + upload (or offboard hand-over), validation flight and
one report. ``run_tune(uri, ...)`` is the headless library call; see docs/tune.md."""
from cfindi.tune.pipeline import STAGES, TuneOptions, TuneRun, run_tune

__all__ = ["STAGES", "TuneOptions", "TuneRun", "run_tune"]
