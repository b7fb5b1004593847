"""The paper's kinematic calibration: poses, capture, constraints, observability, solver, report."""
