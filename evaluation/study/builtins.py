"""The built-in studies (``robotenis study NAME``), each a :class:`StudyDefinition`.

* ``protocol`` — Table 2 with uncertainty: per trajectory, paired trials of
  nominal, calibrated and as-built parameters on the same randomised motions.
* ``error-scale`` — the improvement vs the size K of the kinematic errors
  (the as-built robot K times table1's departure from nominal, calibrated anew).
* ``controller`` — the improvement vs gain, latency, estimator and feedforward,
  one factor at a time around the default operating point.
* ``split`` — an **ablation**, not a controller anyone should run: the
  estimator's camera->robot transform and the joint mapping through different
  parameter sets (all four nominal/as-built combinations).
* ``robots`` — Monte-Carlo over as-built robots drawn from
  :data:`~evaluation.study.definition.TOLERANCES`, each calibrated, then tracked.

Sizes: ``default`` is what the README's figures come from; ``quick`` is a
smoke-size run (well under 3 minutes for ``protocol`` on 2 cores). Every size
can be overridden from the command line (``--trials``, ``--duration``,
``--trajectories``, ``--robot``).
"""

from __future__ import annotations

from dataclasses import replace

from evaluation.study.definition import ControllerEntry, RobotEntry, StudyDefinition, StudyDefinitionError

STANDARD = ("line", "circle", "figure-eight", "smooth-random")
QUICK_TRAJECTORIES = ("line", "circle", "figure-eight")
#: Calibration of studies that calibrate many robots: a tenth of the paper's
#: capture, which still recovers table1-size errors to ~0.05 mm.
LIGHT_CALIBRATION = {"poses": 100, "images": 50}
QUICK_CALIBRATION = {"poses": 60, "images": 30}
PAPER_CALIBRATION = {"poses": 300, "images": 500}

GAINS = (5.0, 10.0, 20.0, 30.0, 60.0)
LATENCIES = (0, 1, 2, 3, 4)
ESTIMATORS = ("cv", "ca", "fd")
ERROR_SCALES = (0.0, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0)


def _protocol(quick: bool) -> StudyDefinition:
    return StudyDefinition(
        name="protocol", trials=4 if quick else 16, duration=4.0 if quick else 10.0,
        trajectories=QUICK_TRAJECTORIES if quick else STANDARD,
        robots=(RobotEntry("table1"),),
        calibration=QUICK_CALIBRATION if quick else PAPER_CALIBRATION,
        comparisons=(("nominal", "calibrated"), ("nominal", "as_built")))


def _error_scale(quick: bool) -> StudyDefinition:
    scales = (0.0, 1.0, 10.0) if quick else ERROR_SCALES
    return StudyDefinition(
        name="error-scale", trials=2 if quick else 8, duration=4.0 if quick else 10.0,
        trajectories=QUICK_TRAJECTORIES if quick else STANDARD,
        robots=tuple(RobotEntry(f"K={k:g}", "table1", k) for k in scales),
        calibration=QUICK_CALIBRATION if quick else LIGHT_CALIBRATION,
        comparisons=(("nominal", "calibrated"), ("nominal", "as_built")), factor="error_scale")


def _controller(quick: bool) -> StudyDefinition:
    entries = [ControllerEntry("default")]
    for g in ((10.0, 60.0) if quick else GAINS):
        if g != 30.0:
            entries.append(ControllerEntry(f"gain={g:g}", (("gain", g),)))
    for lat in ((0, 4) if quick else LATENCIES):
        if lat != 2:
            entries.append(ControllerEntry(f"latency={lat}", (("latency_periods", lat),)))
    for est in ESTIMATORS:
        if est != "ca":
            entries.append(ControllerEntry(f"estimator={est}", (("estimator_model", est),)))
    entries.append(ControllerEntry("feedforward=off", (("feedforward", False),)))
    return StudyDefinition(
        name="controller", trials=2 if quick else 6, duration=4.0 if quick else 10.0,
        trajectories=QUICK_TRAJECTORIES if quick else STANDARD,
        robots=(RobotEntry("table1"),), controllers=tuple(entries),
        params_sets=("nominal", "calibrated"),
        calibration=QUICK_CALIBRATION if quick else PAPER_CALIBRATION)


def _split(quick: bool) -> StudyDefinition:
    combos = ("as_built/as_built", "nominal/nominal", "as_built/nominal", "nominal/as_built")
    return StudyDefinition(
        name="split", trials=2 if quick else 8, duration=4.0 if quick else 10.0,
        trajectories=QUICK_TRAJECTORIES if quick else STANDARD,
        robots=tuple(RobotEntry(f"K={k:g}", "table1", k) for k in ((1.0,) if quick else (1.0, 3.0))),
        params_sets=combos, comparisons=tuple((c, "as_built/as_built") for c in combos[1:]),
        calibration=QUICK_CALIBRATION, factor="error_scale")


def _robots(quick: bool) -> StudyDefinition:
    n = 3 if quick else 12
    return StudyDefinition(
        name="robots", trials=2 if quick else 4, duration=4.0 if quick else 10.0,
        trajectories=QUICK_TRAJECTORIES if quick else STANDARD,
        robots=tuple(RobotEntry(f"draw {i}", draw=i) for i in range(n)),
        calibration=QUICK_CALIBRATION if quick else LIGHT_CALIBRATION,
        comparisons=(("nominal", "calibrated"), ("nominal", "as_built")), factor="robot")


BUILTIN_STUDIES = {"protocol": _protocol, "error-scale": _error_scale, "controller": _controller,
                   "split": _split, "robots": _robots}


def builtin_study(name: str, *, quick: bool = False, trials: int | None = None,
                  duration: float | None = None, trajectories: tuple[str, ...] | None = None,
                  robot: str | None = None, seed: int = 0) -> StudyDefinition:
    """A built-in study by name, with the command line's overrides.

    ``robot`` replaces the base robot of every as-built entry (Monte-Carlo
    draws excepted) — e.g. a user's own as-built file.
    """
    if name not in BUILTIN_STUDIES:
        raise StudyDefinitionError(f"unknown study {name!r}; choose one of {list(BUILTIN_STUDIES)} "
                                   "or give a study file (JSON)")
    d = BUILTIN_STUDIES[name](quick)
    changes: dict = {"seed": seed}
    if trials is not None:
        changes["trials"] = trials
    if duration is not None:
        changes["duration"] = duration
    if trajectories is not None:
        changes["trajectories"] = tuple(trajectories)
    if robot is not None:
        changes["robots"] = tuple(r if r.draw is not None else replace(r, robot=robot) for r in d.robots)
    return replace(d, **changes)
