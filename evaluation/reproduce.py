"""``robotenis reproduce``: calibrate the simulated robot, then reproduce Table 2.

The main job. Steps, each reported with a progress bar on stderr:

1. check the inputs (trajectories, output directory) before any long work;
2. calibrate the as-built robot on the simulator the paper's way
   (:mod:`evaluation.calibrate_sim`), giving the *calibrated* parameter set;
3. track every trajectory with the nominal, calibrated and as-built (oracle)
   parameter sets — the same seed, gains and filter for all three — in a
   process pool (one worker per core, single-threaded BLAS in each);
4. pool the TIP sums into Table 2 and write ``table2.md``, ``table2.json``,
   ``trials.json``, the calibration report, PNG figures and a Rerun recording.

Results are written into a staging directory first and moved into ``--out``
only when everything succeeded, so a failed run never leaves files that look
like results.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from controller.tracker import TrackerSettings
from delta.camera import Camera
from delta.errors import RobotenisError
from delta.jsonio import write_json
from delta.params import DeltaParams, scale_errors
from evaluation.calibrate import MAX_IMAGES, MAX_POSES, MAX_WORKERS, CalibrateConfig, calibrate
from evaluation.experiment import TrialResult, resolve_trajectory, run_trial
from evaluation.figures import plot_errors, plot_tip
from evaluation.outputs import OutputDir
from evaluation.parallel import process_pool
from evaluation.recording import check_viewer_options, log_trials, open_recording
from evaluation.study.stats import paired_improvement
from evaluation.table2 import LABELS, TipCell, table2_json, table2_markdown
from evaluation.tip import tip_sums
from sim.trajectories import check_trackable
from sim.world import WorldConfig


class ReproduceError(RobotenisError):
    """A ``reproduce`` run that cannot start or finish (bad options, unwritable output)."""


#: The standard trajectories of the reproduction (speeds < 1 m/s, as in the paper).
STANDARD_TRAJECTORIES = ("line", "circle", "figure-eight", "smooth-random")


#: Longest tracking trial (s): an hour of 120 Hz frames is ~1.5 GB of time series.
MAX_DURATION = 3600.0


@dataclass(frozen=True)
class ReproduceConfig:
    """Everything a run depends on; the defaults reproduce the paper's settings.

    ``robot`` is the as-built robot (``robot_label`` names it in the results:
    a built-in set or the file it came from). ``poses`` / ``images``:
    calibration poses and images averaged per pose (paper: 300 x 500).
    ``duration``: simulated seconds per tracking trial. ``error_scale``: build
    the as-built robot with its departure from nominal multiplied by this
    factor (see :func:`delta.params.scale_errors`; 1 = ``robot`` as given). ``seed`` seeds
    the calibration and, offset per trajectory, the trials. ``workers``:
    processes (0: one per core).
    """

    robot: DeltaParams = field(default_factory=DeltaParams.table1, compare=False)
    robot_label: str = "table1"
    trajectories: tuple[str, ...] = STANDARD_TRAJECTORIES
    poses: int = 300
    images: int = 500
    solver: str = "gn"
    duration: float = 20.0
    error_scale: float = 1.0
    seed: int = 0
    workers: int = 0  # 0: one per core
    showcase: str | None = None  # trajectory whose world goes into the recording (default: first)

    @classmethod
    def quick(cls, **overrides) -> ReproduceConfig:
        """A preset that runs in well under a minute: fewer poses, images, seconds."""
        base = cls(poses=60, images=30, duration=6.0, trajectories=("line", "circle", "figure-eight"))
        return replace(base, **overrides)

    def __post_init__(self) -> None:
        if not 10 <= self.poses <= MAX_POSES:
            raise ReproduceError(f"--poses must lie in [10, {MAX_POSES}] (the calibration needs at "
                                 f"least 10), got {self.poses}")
        if not 1 <= self.images <= MAX_IMAGES:
            raise ReproduceError(f"--images must lie in [1, {MAX_IMAGES}], got {self.images}")
        if not (math.isfinite(self.duration) and 2.0 < self.duration <= MAX_DURATION):
            raise ReproduceError(f"--duration must exceed the 2 s settling time and be at most "
                                 f"{MAX_DURATION:g} s, got {self.duration}")
        if not (math.isfinite(self.error_scale) and 0 < self.error_scale <= 20):
            raise ReproduceError(f"--error-scale must lie in (0, 20], got {self.error_scale}")
        if not 0 <= self.workers <= MAX_WORKERS:
            raise ReproduceError(f"--workers must lie in [0, {MAX_WORKERS}] (0: one per core), "
                                 f"got {self.workers}")
        if self.seed < 0:
            raise ReproduceError(f"--seed must be a non-negative integer, got {self.seed}")
        if not self.trajectories:
            raise ReproduceError("at least one trajectory is needed")
        if len(set(self.trajectories)) != len(self.trajectories):
            raise ReproduceError(f"trajectories repeat: {list(self.trajectories)}")
        if self.showcase is not None and self.showcase not in self.trajectories:
            raise ReproduceError(f"showcase {self.showcase!r} is not one of the trajectories "
                                 f"{list(self.trajectories)}")

    def settings_dict(self) -> dict:
        """The settings as recorded in ``table2.json`` (the robot by its label)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("robot", "robot_label")}
        out["trajectories"] = list(self.trajectories)
        out["robot"] = self.robot_label
        return out


@dataclass(frozen=True)
class _TrialJob:
    robot: DeltaParams
    params: DeltaParams
    label: str
    trajectory: str
    seed: int
    duration: float
    keep_images_every: int


def _run_job(job: _TrialJob) -> tuple[str, str, TrialResult]:
    result = run_trial(job.robot, job.params, job.trajectory, seed=job.seed, duration=job.duration,
                       keep_images_every=job.keep_images_every, params_label=job.label)
    return job.trajectory, job.label, result


def run_trials(jobs: Sequence[_TrialJob], workers: int,
               on_done: Callable[[str, str], None] | None = None) -> dict[str, dict[str, TrialResult]]:
    """Run trial jobs (in a pool when ``workers > 1``); results keyed [trajectory][label].

    Every trial is deterministic by itself, so the pool's scheduling order does
    not change any number.
    """
    results: dict[str, dict[str, TrialResult]] = {}

    def collect(item: tuple[str, str, TrialResult]) -> None:
        name, label, result = item
        results.setdefault(name, {})[label] = result
        if on_done:
            on_done(name, label)

    if workers <= 1 or len(jobs) == 1:
        for job in jobs:
            collect(_run_job(job))
    else:
        with process_pool(workers) as pool:
            for item in pool.map(_run_job, jobs):
                collect(item)
    # Keep the caller's trajectory and label order.
    order = list(dict.fromkeys(j.trajectory for j in jobs))
    return {name: {label: results[name][label] for label in LABELS if label in results[name]}
            for name in order}


def tip_cell(result: TrialResult) -> TipCell:
    """The TIP sums of one trial, over the samples its metrics use (after ``settle_time``)."""
    keep = result.t >= result.settle_time
    return TipCell(*tip_sums(result.error_vis[keep], result.ball_est_vel[keep]),
                   *tip_sums(result.error_true[keep], result.ball_true_vel[keep]))


#: Length (s) of the blocks behind the reproduction's confidence interval: far longer than the
#: loop's memory (the filter and the servo forget in ~0.1 s), so blocks are nearly independent.
SEGMENT_S = 1.0


def segment_sums(result: TrialResult, seconds: float = SEGMENT_S) -> np.ndarray:
    """The trial's scored window cut into ``seconds``-long blocks: their TIP sums, shape (n, 2).

    Summed over the blocks they give the trial's own sums; two trials of one
    trajectory (same motion, same noise seed) have paired blocks.
    """
    keep = result.t >= result.settle_time
    block = np.floor((result.t[keep] - result.settle_time) / seconds).astype(int)
    e, v = result.error_vis[keep], result.ball_est_vel[keep]
    return np.array([tip_sums(e[block == b], v[block == b]) for b in np.unique(block)])


def improvement_ci(results: dict[str, dict[str, TrialResult]], base: str = "nominal",
                   improved: str = "calibrated", seed: int = 0) -> dict:
    """The aggregate improvement with a 95 % CI: a paired bootstrap over 1 s blocks of every trial.

    One trial per (trajectory, set) gives no spread across motions (that is
    what ``robotenis study protocol`` measures); the blocks give the spread of
    the noise and of the motion within the trials, paired across the two sets.
    """
    b, i, strata = [], [], []
    for name, row in results.items():
        sb, si = segment_sums(row[base]), segment_sums(row[improved])
        n = min(len(sb), len(si))
        b.append(sb[:n])
        i.append(si[:n])
        strata += [name] * n
    return paired_improvement(np.concatenate(b), np.concatenate(i), np.array(strata), seed=seed)


def elapsed(t0: float) -> str:
    return f"{time.perf_counter() - t0:.1f} s"


UNITS = ("TIP = sum|e| / sum|v| T (eq. 23): e in mm, v in mm per visual sample (T = 1/120 s); "
         "dimensionless, an effective lag in samples. 'true' uses the simulator's true error and "
         "ball velocity.")


#: What ``reproduce`` writes into ``--out`` (an earlier run's files are replaced, others refused).
OUTPUTS = ("as_built.json", "calibration", "table2.json", "table2.md", "trials.json", "tracking_error.png",
           "tip.png", "reproduce.rrd")


def reproduce(config: ReproduceConfig, out: Path, *, viewer: argparse.Namespace | None = None,
              progress: bool = True, force: bool = False) -> dict:
    """Run the whole reproduction; returns the Table 2 JSON (also written to ``out``).

    Everything is checked before the first expensive step: the configuration
    (on construction), the trajectories (names, CSV files, reach), the output
    directory (:class:`evaluation.outputs.OutputDir`: new, empty, or an earlier
    run's; ``force`` writes beside foreign files) and the recording sink.
    """
    t0 = time.perf_counter()
    nominal = DeltaParams.nominal()
    robot = scale_errors(nominal, config.robot, config.error_scale)
    cal_config = CalibrateConfig(robot=robot, nominal=nominal, poses=config.poses, images=config.images,
                                 seed=config.seed, solver=config.solver,
                                 workers=config.workers or CalibrateConfig.workers)
    offset = WorldConfig().true_mount.offset
    for k, name in enumerate(config.trajectories):
        check_trackable(robot, resolve_trajectory(name, seed=config.seed + k), offset,
                        standoff=TrackerSettings().distance)
    check_viewer_options(viewer or argparse.Namespace())
    output = OutputDir(out, OUTPUTS, force, "reproduce")
    with output as stage:
        robot.to_json(stage / "as_built.json")
        calibrated = _calibrate(cal_config, stage / "calibration", progress)
        _log(progress, f"calibration done ({elapsed(t0)})")
        sets = {"nominal": nominal, "calibrated": calibrated, "as_built": robot}
        showcase = config.showcase or config.trajectories[0]
        jobs = [
            _TrialJob(robot, params, label, name, config.seed + k, config.duration,
                      keep_images_every=12 if name == showcase else 0)
            for k, name in enumerate(config.trajectories) for label, params in sets.items()
        ]
        results = _track(jobs, config.workers, progress)
        _log(progress, f"tracking done ({elapsed(t0)})")
        cells = {name: {label: tip_cell(r) for label, r in row.items()} for name, row in results.items()}
        table = table2_json(cells, units=UNITS)
        table["settings"] = {**config.settings_dict(), "as_built": robot.as_dict()}
        ci = improvement_ci(results, seed=config.seed)
        table["aggregate"]["improvement_ci95"] = ci["ci95"]
        table["aggregate"]["improvement_ci_method"] = (f"paired bootstrap over {SEGMENT_S:g} s blocks of the "
                                                       "trials, stratified by trajectory")
        table["stable"] = {name: {label: bool(r.stable) for label, r in row.items()}
                           for name, row in results.items()}
        table["wall_time_s"] = time.perf_counter() - t0
        _write_outputs(stage, table, cells, results, robot, showcase, viewer)
    print(table2_markdown(cells))
    agg = table["aggregate"]
    lo, hi = agg["improvement_ci95"]
    print(f"\naggregate improvement {agg['improvement_pct']:+.1f} % (95 % CI {lo:+.1f} … {hi:+.1f} %, "
          f"paired {SEGMENT_S:g} s blocks; across ball motions: robotenis study protocol)")
    print(f"\nresults in {out}/: {', '.join(p.name for p in output.written)} — {elapsed(t0)}")
    return table


def _log(progress: bool, message: str) -> None:
    if progress:
        print(f"reproduce: {message}", file=sys.stderr)


def _calibrate(config: CalibrateConfig, out: Path, progress: bool) -> DeltaParams:
    """Calibrate on the simulator, write the calibration's files into ``out``; the calibrated set."""
    bar = tqdm(total=config.poses, unit="pose", desc="capture", file=sys.stderr) if progress else None
    try:
        run = calibrate(config, progress=bar.update if bar else None)
    finally:
        if bar:
            bar.close()
    run.write(out)
    return run.params


def _track(jobs: Sequence[_TrialJob], workers: int, progress: bool) -> dict[str, dict[str, TrialResult]]:
    workers = workers or os.cpu_count() or 1
    bar = tqdm(total=len(jobs), unit="trial", desc="tracking", file=sys.stderr) if progress else None
    try:
        return run_trials(jobs, workers, on_done=(lambda *_: bar.update()) if bar else None)
    finally:
        if bar:
            bar.close()


def _write_outputs(out: Path, table: dict, cells, results, robot: DeltaParams, showcase: str,
                   viewer: argparse.Namespace | None) -> None:
    write_json(out / "table2.json", table)
    (out / "table2.md").write_text("# Table 2 — TIP, nominal vs calibrated vs as-built\n\n"
                                   + table2_markdown(cells) + "\n\n" + UNITS + "\n")
    write_json(out / "trials.json", {name: {label: r.metrics() for label, r in row.items()}
                                     for name, row in results.items()})
    plot_errors(results, out / "tracking_error.png")
    plot_tip(cells, out / "tip.png")
    rec = open_recording(viewer or argparse.Namespace(), out / "reproduce.rrd", recording_id="reproduce")
    if rec is not None:
        log_trials(rec, results[showcase], robot=robot, camera=Camera.default(),
                   mount=WorldConfig().true_mount)
        rec.disconnect()
