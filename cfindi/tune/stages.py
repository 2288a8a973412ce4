"""The seven stages of :class:`cfindi.tune.pipeline.TuneRun` (each returns its JSON data)."""
from __future__ import annotations

import threading
from pathlib import Path

from cfindi.clock import as_clock
from cfindi.errors import ConfigError, LinkError, ParamError
from cfindi.fw import ident_names as FN
from cfindi.fw import link_names as N
from cfindi.tune.flights import (StageFailed, TuneRun, _await_landed, _flying,  # noqa: F401
                                 _ident_mission, _identification_flight, _mission, fly_runs)
from cfindi.tune.report import clean
from cfindi.tune.usd import deck_present


TUNED = (*FN.G1, FN.G2, *FN.ACT_DYN)
FW_CUTOFF_HZ = 8.0   #: firmware default of both cut-offs (firmware-indi.md 1.4), if unreadable


def _read_vbat(v, timeout: float = 3.0) -> float:
    got = threading.Event()
    s = v.telemetry.subscribe([N.VBAT], 10.0, name="tune-vbat")
    try:
        s.on_sample.connect(lambda _s: got.set())
        as_clock(getattr(v, "clock", None)).wait_for(got.is_set, timeout, wake=got)
        last = s.latest()
        return float("nan") if last is None else float(last.values[N.VBAT])
    finally:
        s.stop()


# -- 1 preflight ------------------------------------------------------------------------------
def stage_preflight(run: TuneRun) -> dict:
    """Link, not flying, battery, controller and TOC, missions valid; nothing sent to fly."""
    from cfindi.ident.signals import tau_from_alpha
    from cfindi.ident.thrust_map import K_THR_FIRMWARE
    from cfindi.mission import load_mission

    o = run.opts
    for m in (o.identification, o.validation):
        load_mission(m)   # ConfigError on a bad file
    try:
        v = run.vehicle
    except LinkError as exc:   # nothing was sent: a refusal, not a failed flight
        raise ConfigError(f"cannot connect to {o.uri}: {exc}") from exc
    if not _await_landed(v, timeout=4.0):   # just landed: the supervisor needs a moment
        raise ConfigError("the vehicle is flying: land it before tuning")
    ptoc, ltoc = v.params.toc(), v.telemetry.toc()
    missing = [n for n in (*TUNED, N.CONTROLLER) if n not in ptoc] + \
              [n for n in (*FN.GYRO, *FN.ACC_BODY, *FN.CMD_RPY_INDI, FN.CMD_THRUST_INDI, N.VBAT)
               if n not in ltoc]
    if missing:
        raise ConfigError(f"the vehicle lacks what the tune needs (INDI firmware?): {missing}")
    vbat = _read_vbat(v)
    if not vbat >= o.min_vbat:
        raise ConfigError(f"battery {vbat:.2f} V is below {o.min_vbat:.2f} V: charge it first")
    current = {n: float(v.params.get(n)) for n in TUNED}
    current["tau"] = float(tau_from_alpha(current[FN.ACT_DYN[0]]))
    current["K_cmd"] = float(K_THR_FIRMWARE)
    is_mock = all(n in ptoc for n in (N.SIM_ADD_MASS, *N.SIM_WIND))
    usd_deck = deck_present(ptoc, v.params.get)
    run.say("preflight", f"battery {vbat:.2f} V, controller {v.params.get(N.CONTROLLER)}, "
                         f"{'mock (sim.* present)' if is_mock else 'real vehicle'}, "
                         f"µSD deck {'yes' if usd_deck else 'no'}")
    filters = {n: float(v.params.get(n)) for n in (FN.FILT_CUTOFF, FN.FILT_CUTOFF_R) if n in ptoc}
    return {"vbat": vbat, "current": current, "mock": is_mock, "usd_deck": usd_deck,
            "controller": int(v.params.get(N.CONTROLLER)), "filters": filters}


# -- 2 baseline / 3 identify -----------------------------------------------------------------
def stage_baseline(run: TuneRun) -> dict:
    """The validation mission with the vehicle's current parameters (``validate_runs`` times)."""
    return fly_runs(run, "baseline", run.opts.validation, run.opts.validate_runs)


def stage_identify(run: TuneRun) -> dict:
    """The identification flights (excitation per axis, thrust steps), ``ident_flights`` of
    them: their scatter enters the intervals (estimate.py, random-effects combination)."""
    flights = []
    for k in range(run.opts.ident_flights):
        sub = "identify" if k == 0 else f"identify_{k + 1}"
        flights.append(_identification_flight(run, "identify", _ident_mission(run),
                                              run.opts.out / sub))
    return {"flights": flights}


# -- 4 estimate -------------------------------------------------------------------------------
def stage_estimate(run: TuneRun) -> dict:
    """All estimators, gated; wide intervals re-excited (bounded); G1 must be identifiable."""
    from cfindi.tune.estimate import estimate_all, needs_reexcitation

    current = run.data("preflight")["current"]
    flights = list(run.data("identify")["flights"])
    logs = [f.get("estimate_log", f["log"]) for f in flights]
    est = estimate_all(logs, current)
    for k in range(run.opts.reexcite):
        wide = needs_reexcitation(est)
        if not wide:
            break
        run.say("estimate", f"re-exciting ({k + 1}/{run.opts.reexcite}) for {wide}")
        m = _ident_mission(run, scale=1.5)
        d = _identification_flight(run, "estimate", m,
                                   run.opts.out / f"identify_{len(flights) + 1}")
        flights.append(d)
        logs.append(d["estimate_log"])
        est = estimate_all(logs, current)
    for e in est.values():
        run.say("estimate", f"{e.name}: {e.value:.6g} ± {e.ci95:.2g} ({e.status}; current "
                            f"{e.current:.6g}){' SIGNIFICANT' if e.significant else ''}")
    bad = [n for n in FN.G1 if est[n].status == "unidentifiable"]
    data = {"estimates": {n: e.to_dict() for n, e in est.items()}, "logs": logs,
            "sources": [f.get("source", "radio") for f in flights],
            "source_notes": [f.get("source_note", "") for f in flights]}
    why = ""
    if bad:
        why = f"not identifiable: {bad} ({est[bad[0]].detail}); nothing uploaded"
    elif not any(e.status == "ok" for e in est.values()):
        why = ("not identifiable: every interval is too wide ("
               + ", ".join(f"{n} ±{100 * e.rel_ci:.0f} %" for n, e in est.items()
                           if e.status == "wide") + "); nothing uploaded")
    if why:
        exc = ConfigError(why)
        exc.data = data  # type: ignore[attr-defined]  # the estimates go into the state too
        raise exc
    return data


# -- 5 apply ----------------------------------------------------------------------------------
def stage_apply(run: TuneRun) -> dict:
    """Diff, confirmation, upload with read-back (never while flying) / offboard thrust map."""
    from cfindi.params.indi_set import ParamSet
    from cfindi.params.upload import upload
    from cfindi.tune.estimate import Estimate, fw_updates

    est = {n: Estimate(**{k: d[k] for k in ("name", "value", "ci95", "status", "current",
                                             "detail")})
           for n, d in run.data("estimate")["estimates"].items()}
    rows = [{"name": n, "current": e.current, "estimate": e.value, "ci95": e.ci95,
             "status": e.status, "significant": e.significant, "proposed": e.proposed}
            for n, e in est.items()]
    updates = fw_updates(est)
    thrust_map = None
    if run.opts.mode == "offboard" and est["K_cmd"].significant:
        from cfindi.ident.paramfile import write_params

        thrust_map = write_params(run.opts.out / "thrust_map.toml", {},
                                  not_uploadable={"K_cmd": est["K_cmd"].value},
                                  source="cfindi tune", estimator="thrust-map", merge=False)
    data: dict[str, Any] = {"diff": rows, "updates": updates, "uploaded": False,
                            "thrust_map": None if thrust_map is None else str(thrust_map)}
    if not updates and thrust_map is None:
        run.say("apply", "nothing significant changes: every interval contains the current value"
                         " (or the quantity was not identifiable); nothing uploaded")
        data["nothing_significant"] = True
        return data
    for r in rows:
        run.say("apply", f"{r['name']}: {r['current']:.6g} -> {r['proposed']:.6g} "
                         f"(estimate {r['estimate']:.6g} ± {r['ci95']:.2g}, {r['status']})")
    if not run.opts.yes and not (run.confirm is not None and run.confirm(rows)):
        raise ConfigError("upload not confirmed (use --yes to skip the question)")
    v = run.vehicle
    if not _await_landed(v):
        raise ParamError("refusing to upload while the vehicle is flying")
    previous = {n: float(v.params.get(n)) for n in updates}
    run.state["previous"] = previous           # saved with the stage: restore after failure
    if updates:
        try:
            rep = upload(v, ParamSet(dict(updates), "cfindi tune"),
                         progress=lambda s: run.say("apply", "param " + s))
        except ParamError as exc:
            done = _restore(v, previous, run)
            run.state["restored"] = done
            raise ParamError(f"upload failed ({exc}); " + (
                "the previous parameters were restored" if done else
                "restoring the previous parameters FAILED too: check the vehicle")) from exc
        data["upload"] = rep.to_dict()
        data["uploaded"] = True
    return data


def _restore(v, previous: dict[str, float], run: TuneRun) -> bool:
    from cfindi.params.indi_set import ParamSet
    from cfindi.params.upload import upload

    if not previous:
        return True
    try:
        upload(v, ParamSet(dict(previous), "cfindi tune: previous values"),
               progress=lambda s: run.say("restore", "param " + s))
        return True
    except Exception as exc:  # noqa: BLE001 - reported; the vehicle keeps what it has
        run.say("restore", f"could not restore the previous parameters: {exc}", "failed")
        return False


def restore_previous(run: TuneRun) -> None:
    """After a failed/worse tune (not --keep): the values saved before the upload go back."""
    prev = run.state.get("previous")
    if not prev or run.state.get("restored"):
        return
    try:
        v = run.vehicle
    except Exception as exc:  # noqa: BLE001
        run.say("restore", f"cannot reconnect to restore the previous parameters: {exc}",
                "failed")
        return
    if _restore(v, prev, run):
        run.state["restored"] = True
        run.say("restore", f"previous parameters restored: {sorted(prev)}")


# -- 6 validate / 7 report --------------------------------------------------------------------
def stage_validate(run: TuneRun) -> dict:
    """The validation mission again with the new parameters (skipped if nothing changed)."""
    a = run.data("apply")
    if a.get("nothing_significant"):
        run.say("validate", "nothing changed: no validation flight needed")
        return {"skipped": True}
    tm = a.get("thrust_map")
    return fly_runs(run, "validate", run.opts.validation, run.opts.validate_runs,
                    thrust_map=None if tm is None else Path(tm))


def _tracking(flight: dict, figures, *args) -> dict:
    try:
        return figures(flight["log"], *args) if flight.get("log") else {}
    except Exception:  # noqa: BLE001 - an unreadable log leaves the position criteria
        return {}


def _inner_model(run: TuneRun, tuned: bool) -> tuple[dict[str, float], dict[str, float]]:
    """Per axis the onboard α (act_dyn) and the filter cut-off [Hz] of one side's flights."""
    pre = run.data("preflight")
    cur = dict(pre["current"])
    if tuned:
        cur.update(run.data("apply").get("updates", {}))
    cut = pre.get("filters", {})
    return ({a: float(cur[n]) for a, n in zip("pqr", FN.ACT_DYN)},
            {a: float(cut.get(n, FW_CUTOFF_HZ)) for a, n in zip("pqr", (FN.FILT_CUTOFF,) * 2
                                                                 + (FN.FILT_CUTOFF_R,))})


def stage_report(run: TuneRun) -> dict:
    """Before/after comparison, disturbance recovery measured vs predicted, the verdict. The
    judged criteria: the mission's, and per axis the inner loop's model-following error; the
    ν − Ω̇_f tracking rms is reported, not judged (it drops when G1, G2 or T are too small)."""
    from cfindi.tune.compare import (compare_runs, disturbance_figures,
                                     model_following_figures, tracking_figures)

    v = run.data("validate")
    base = run.data("baseline")
    if v.get("skipped"):
        return {"verdict": "unchanged", "rows": []}
    rb, ra = base.get("runs", [base]), v.get("runs", [v])
    mb, ma = _inner_model(run, False), _inner_model(run, True)
    rows = compare_runs([r["report"] for r in rb], [r["report"] for r in ra],
                        [_tracking(r, model_following_figures, *mb) for r in rb],
                        [_tracking(r, model_following_figures, *ma) for r in ra])
    info = compare_runs([{}] * len(rb), [{}] * len(ra),
                        [_tracking(r, tracking_figures) for r in rb],
                        [_tracking(r, tracking_figures) for r in ra])
    rows = [{**r, "judged": True} for r in rows] + [{**r, "judged": False} for r in info]
    est = run.data("estimate")["estimates"]
    mass = run.opts.vehicle_mass
    dist = {"before": disturbance_figures(base["log"], est, mass, tuned=False),
            "after": disturbance_figures(v["log"], est, mass, tuned=True)}
    worse = [r for r in rows if r["judged"] and r["change"] == "worse"]
    better = [r for r in rows if r["judged"] and r["change"] == "better"]
    verdict = "better" if better and not worse else ("worse" if worse else "no better")
    if verdict != "better" and not run.opts.keep:
        restore_previous(run)
    return {"verdict": verdict, "rows": rows, "disturbance": dist}
