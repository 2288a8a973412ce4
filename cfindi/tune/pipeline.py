"""The tune's stages on one vehicle, resumable (every stage writes ``tune_state.json``).

    run = TuneRun(TuneOptions(uri="udp://127.0.0.1:19850", out=Path("out/tune")))
    run.progress.connect(lambda ev: print(ev.text))     # TuneEvent (runner threads)
    report = run.run()       # blocking; report.exit_code 0 better / 1 not better / 2 refused
    run.cancel()             # any thread: the flight in progress lands, the state is kept

Stages: preflight -> baseline -> identify -> estimate -> apply -> validate -> report. A stage
that is ``done`` in the state file of ``out`` is skipped when ``resume`` is set; a failed or
cancelled stage is run again. Refusals (:class:`cfindi.errors.ConfigError` /
:class:`~cfindi.errors.ParamError`) happen before any setpoint of the stage is sent.
"""
from __future__ import annotations

import json
import logging
import threading
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

from cfindi.clock import is_lockstep
from cfindi.errors import CfindiError, ConfigError, ParamError
from cfindi.link.events import Signal
from cfindi.tune import stages as S
from cfindi.tune.report import TuneReport, clean

_log = logging.getLogger(__name__)
STAGES = ("preflight", "baseline", "identify", "estimate", "apply", "validate", "report")
#: the tune's missions, packaged (copies of missions/tune_*.toml, checked equal by the tests):
#: an installed cfindi has no missions/ folder
MISSIONS = Path(__file__).resolve().parent / "data"


@dataclass(frozen=True)
class TuneOptions:
    """What ``cfindi tune`` was asked to do."""

    uri: str
    out: Path = Path("tune-out")
    mode: str = "onboard"           #: onboard (upload to the firmware INDI) | offboard
    yes: bool = False               #: no confirmation before the upload
    keep: bool = False              #: keep the new parameters even if the validation is worse
    resume: bool = False            #: continue from ``out``'s state file
    reexcite: int = 1               #: extra identification flights for wide intervals (bounded)
    #: identification flights always flown (>= 2: the flight-to-flight scatter, which the
    #: per-flight intervals do not cover, enters the intervals)
    ident_flights: int = 2
    #: validation flights before (baseline) and after (validate); the verdict compares their
    #: means against their spread (cfindi.tune.compare.compare_runs)
    validate_runs: int = 3
    min_vbat: float = 3.5           #: [V] refuse below this battery voltage
    #: [kg] nominal take-off mass for the disturbance prediction (the firmware's CF_MASS;
    #: the tune identifies K_cmd, not the mass)
    vehicle_mass: float = 0.029
    identification: Path = MISSIONS / "tune_identification.toml"
    validation: Path = MISSIONS / "tune_validation.toml"
    safety: dict[str, Any] = field(default_factory=dict)  #: [mission.safety] overrides
    #: the ground station's clock (None: wall time; a cfindi.clock.LockstepClock flies a
    #: lockstep mock: docs/lockstep.md)
    clock: Any = None
    #: folder holding the µSD card's files (mock: its --usd-dir; real: copied by the user
    #: after the identification flight); used when the vehicle has the deck (tune/usd.py)
    usd: Path | None = None

    def __post_init__(self) -> None:
        if self.mode not in ("onboard", "offboard"):
            raise ConfigError(f"--mode must be onboard or offboard, got {self.mode!r}")
        if not 0 <= self.reexcite <= 3:
            raise ConfigError("re-excitation flights must be within 0..3")
        if not 1 <= self.ident_flights <= 3:
            raise ConfigError("identification flights must be within 1..3")
        if not 1 <= self.validate_runs <= 5:
            raise ConfigError("validation flights per side must be within 1..5")


@dataclass(frozen=True)
class TuneEvent:
    stage: str
    kind: str        #: start | info | done | failed | refused | end
    text: str


class TuneRun:
    """One tune; ``confirm(rows) -> bool`` is asked before an upload unless ``opts.yes``;
    ``usd_ready(folder)`` is called (real vehicle with the µSD deck) when the card's files are
    to be copied into ``folder`` and returns when they are."""

    def __init__(self, opts: TuneOptions, *, vehicle: Any = None,
                 confirm: Callable[[list[dict]], bool] | None = None,
                 usd_ready: Callable[[Path], None] | None = None) -> None:
        self.opts = replace(opts, out=Path(opts.out),
                            usd=None if opts.usd is None else Path(opts.usd))
        self.confirm = confirm
        self.usd_ready = usd_ready
        self.progress: Signal[TuneEvent] = Signal("tune.progress")
        self._vehicle = vehicle
        self._owns_vehicle = vehicle is None
        self._cancel = threading.Event()
        self._runner = None
        self.state_path = self.opts.out / "tune_state.json"
        self.state: dict[str, Any] = {"uri": opts.uri, "mode": opts.mode, "stages": {}}
        if opts.resume:
            if not self.state_path.exists():
                raise ConfigError(f"--resume {self.opts.out}: no tune_state.json there")
            self.state = json.loads(self.state_path.read_text(encoding="utf-8"))
            if self.state.get("mode") != opts.mode:
                raise ConfigError(f"--resume: the tune in {self.opts.out} was in "
                                  f"{self.state.get('mode')} mode, not {opts.mode}")
        self.report = TuneReport(opts.uri, opts.mode, str(self.opts.out))

    # -- control ------------------------------------------------------------------------------
    def cancel(self) -> None:
        """Stop after landing (the flight in progress lands; the state file is kept)."""
        self._cancel.set()
        if self._runner is not None:
            self._runner.cancel()

    def say(self, stage: str, text: str, kind: str = "info") -> None:
        self.progress.emit(TuneEvent(stage, kind, text))

    @property
    def vehicle(self):
        if self._vehicle is None or not self._vehicle.connected:
            from cfindi.link.vehicle import Vehicle

            self.say("preflight", f"connecting to {self.opts.uri}")
            if self._vehicle is None:
                self._vehicle = Vehicle(self.opts.uri, clock=self.opts.clock)
            self._vehicle.connect(10.0)
        return self._vehicle

    def data(self, stage: str) -> dict[str, Any]:
        return self.state["stages"].get(stage, {}).get("data", {})

    def _save(self, stage: str, status: str, data: dict | None = None, reason: str = "") -> None:
        self.state["stages"][stage] = {"status": status, "reason": reason, "data": data or {}}
        self._write_state()

    def _write_state(self) -> None:
        self.opts.out.mkdir(parents=True, exist_ok=True)
        tmp = self.state_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(clean(self.state), indent=2) + "\n", encoding="utf-8")
        tmp.replace(self.state_path)

    # -- the run ------------------------------------------------------------------------------
    def run(self) -> TuneReport:
        """All stages (skipping done ones on resume); never raises for flight problems.

        The caller loads the numba kernels first (``cfindi.warmup.ensure_kernels("tune")``, as
        ``cfindi tune`` and the GUI do), so that no flight pays a compile."""
        rep = self.report
        clk = self.opts.clock
        if is_lockstep(clk):  # sim time advances only while the tune waits in the clock (or a
            clk.participate()  # flight runs): none passes while it computes (deterministic)
        try:
            for name in STAGES:
                if self.opts.resume and self.state["stages"].get(name, {}).get("status") == "done":
                    self.say(name, f"{name}: done earlier (resumed)")
                    continue
                if self._cancel.is_set():
                    rep.status, rep.reason = "cancelled", "cancelled by the user"
                    break
                self.say(name, f"== {name}", "start")
                try:
                    data = getattr(S, f"stage_{name}")(self)
                except (ConfigError, ParamError) as exc:
                    self._save(name, "refused", getattr(exc, "data", None), reason=str(exc))
                    rep.status, rep.reason = "refused", f"{name}: {exc}"
                    self.say(name, f"{name} refused: {exc}", "refused")
                    break
                except S.StageFailed as exc:
                    self._save(name, "failed", exc.data, str(exc))
                    rep.status, rep.reason = "failed", f"{name}: {exc}"
                    self.say(name, f"{name} failed: {exc}", "failed")
                    break
                self._save(name, "done", data)
                self.say(name, f"{name}: done", "done")
            else:
                rep.status = "completed"
        except CfindiError as exc:
            rep.status, rep.reason = "failed", f"{type(exc).__name__}: {exc}"
        except Exception as exc:  # noqa: BLE001 - the report must be written
            _log.exception("tune error")
            rep.status, rep.reason = "error", f"{type(exc).__name__}: {exc}"
        finally:
            self._finish()
        self.say("report", f"tune {rep.status}: {rep.verdict} (exit {rep.exit_code})", "end")
        return rep

    def _finish(self) -> None:
        rep = self.report
        if rep.status not in ("completed",) and not self.opts.keep:
            S.restore_previous(self)   # a failure after the upload: previous parameters back
            self._write_state()
        rep.fill(self.state)
        try:
            rep.write(self.opts.out)
        except Exception as exc:  # noqa: BLE001
            _log.warning("report write failed: %s", exc)
        if self._vehicle is not None and self._owns_vehicle:
            if self._vehicle.connected:   # closing the link while the supervisor still says
                S._await_landed(self._vehicle)   # "flying" makes the firmware lock it
        if is_lockstep(self.opts.clock):   # closing the link must not hold sim time
            self.opts.clock.leave()
        if self._vehicle is not None and self._owns_vehicle:
            self._vehicle.close()


def run_tune(uri: str, *, mode: str = "onboard", out: str | Path = "tune-out", yes: bool = True,
             keep: bool = False, resume: bool = False, **kw: Any) -> TuneReport:
    """Headless tune: the whole procedure, returns the :class:`TuneReport` (call
    ``cfindi.warmup.ensure_kernels("tune")`` once before, as the CLI does)."""
    opts = TuneOptions(uri=uri, mode=mode, out=Path(out), yes=yes, keep=keep, resume=resume, **kw)
    return TuneRun(opts).run()


__all__ = ["STAGES", "TuneEvent", "TuneOptions", "TuneRun", "run_tune"]
