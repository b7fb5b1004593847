"""The paper's kinematic calibration: poses, capture, constraints, observability, solver, report.

Modules, in the order a calibration uses them:

* :mod:`calibration.poses` — random poses 5–10 cm from a singularity of the
  nominal workspace, with the fixed ball in view; visiting order.
* :mod:`calibration.capture` — moves, settles and averages ball measurements
  through :class:`delta.interfaces.RobotInterface` only; skips and reports
  poses where the ball is not usable.
* :mod:`calibration.data` — the raw, parameter-free data file (resolver
  readings, ball positions in the camera frame, their spread, R_robot_cam).
* :mod:`calibration.model` — constraint equations (4)–(5), observation matrix (7).
* :mod:`calibration.observability` — QR with pivoting / SVD for the full set.
* :mod:`calibration.solver` — Gauss–Newton with pseudoinverse (eq. 8), LM, TRF;
  standard errors.
* :mod:`calibration.report` — Table 1, errors vs standard errors, held-out accuracy.
* :mod:`calibration.synthetic` — data from a known robot (tests, studies).

Never imports ``sim``: the simulated world is put behind the interface by
:mod:`evaluation.calibrate_sim`.
"""
