"""Raw, parameter-free calibration data and its file format.

What is stored is what the sensors gave, nothing computed under a parameter
set: per pose the absolute resolver readings (mean and spread over the frames
averaged), the ball centre in the camera frame (mean, per-frame covariance),
the number of images used; once, the camera rotation ``R_robot_cam``. Any
parameter set can be re-fitted from it later (``robotenis calibrate --data``).

The ball being fixed in the world, the platform increment of pose k relative
to the reference pose r is ``Pi_k = -R_robot_cam (c_k - c_r)`` (eq. 3): the
camera offset on the platform and the ball's position both cancel.

File: JSON, SI units, ``{"format": "robotenis-calibration-data", "version": 1,
...}``; see :meth:`CalibrationData.as_dict`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calibration.errors import CalibrationDataError
from delta.jsonio import check_keys, load_json_file

FORMAT = "robotenis-calibration-data"
VERSION = 1
#: The keys of a data file and of each of its poses (see :meth:`CalibrationData.as_dict`).
FILE_KEYS = ("format", "version", "units", "R_robot_cam", "reference", "poses", "skipped", "meta")
POSE_KEYS = ("q", "q_std", "c", "c_cov", "n_images")


@dataclass(frozen=True)
class SkippedPose:
    """A pose that was planned but not used, and why (e.g. ball not visible)."""

    index: int
    reason: str
    q_target: tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class CalibrationData:
    """Measured calibration poses.

    Attributes
    ----------
    q : ndarray, shape (k, 3)
        Absolute resolver readings (rad), mean over the frames of each pose.
    q_std : ndarray, shape (k, 3)
        Their standard deviation over those frames (rad).
    c : ndarray, shape (k, 3)
        Ball centre in the camera frame (m), mean over the frames.
    c_cov : ndarray, shape (k, 3, 3)
        Covariance of a *single* frame's ball centre (m^2); the mean's
        covariance is ``c_cov / n_images``.
    n_images : ndarray of int, shape (k,)
        Frames averaged for each pose.
    R_robot_cam : ndarray, shape (3, 3)
        Camera-to-robot rotation (known, measured separately).
    reference : int
        Index of the reference pose (its increment is zero; P0 is the platform there).
    skipped : tuple of SkippedPose
        Planned poses that were not measured.
    meta : dict
        Free-form provenance (seed, settings, vision method, timings).
    """

    q: np.ndarray
    q_std: np.ndarray
    c: np.ndarray
    c_cov: np.ndarray
    n_images: np.ndarray
    R_robot_cam: np.ndarray
    reference: int = 0
    skipped: tuple[SkippedPose, ...] = ()
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        conv = {
            "q": np.asarray(self.q, dtype=float),
            "q_std": np.asarray(self.q_std, dtype=float),
            "c": np.asarray(self.c, dtype=float),
            "c_cov": np.asarray(self.c_cov, dtype=float),
            "n_images": np.asarray(self.n_images),
            "R_robot_cam": np.asarray(self.R_robot_cam, dtype=float),
        }
        k = conv["q"].shape[0] if conv["q"].ndim == 2 else -1
        shapes = {"q": (k, 3), "q_std": (k, 3), "c": (k, 3), "c_cov": (k, 3, 3), "n_images": (k,),
                  "R_robot_cam": (3, 3)}
        for name, shape in shapes.items():
            if conv[name].shape != shape or k < 0:
                raise CalibrationDataError(
                    f"{name} must have shape {shape} for k = {k} poses, got {conv[name].shape}"
                )
            if not np.all(np.isfinite(conv[name])):
                raise CalibrationDataError(f"{name} contains non-finite values")
        if not np.issubdtype(conv["n_images"].dtype, np.integer) or np.any(conv["n_images"] < 1):
            raise CalibrationDataError("n_images must be positive integers (frames averaged per pose)")
        R = conv["R_robot_cam"]
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise CalibrationDataError(f"R_robot_cam must be a rotation matrix, got {R.tolist()}")
        if np.any(conv["c"][:, 2] <= 0):
            raise CalibrationDataError("every ball position must be in front of the camera (z > 0)")
        if not 0 <= int(self.reference) < max(k, 1) or (k == 0 and self.reference != 0):
            raise CalibrationDataError(f"reference = {self.reference} is not a pose index in [0, {k})")
        for name, value in conv.items():
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "reference", int(self.reference))
        object.__setattr__(self, "skipped", tuple(self.skipped))

    # ----------------------------------------------------------- derived
    @property
    def n_poses(self) -> int:
        return int(self.q.shape[0])

    def increments(self) -> np.ndarray:
        """Pi_k = -R_robot_cam (c_k - c_ref) (m, robot frame), shape (k, 3)."""
        return -(self.c - self.c[self.reference]) @ self.R_robot_cam.T

    def increment_covariances(self) -> np.ndarray:
        """Covariance of each Pi_k from the measured spread (m^2), shape (k, 3, 3).

        ``R (c_cov_k / n_k) R^T``. The reference pose's own error is left out:
        it shifts every increment by the same vector, which P0 absorbs exactly.
        """
        R = self.R_robot_cam
        return np.einsum("ij,kjl,ml->kim", R, self.c_cov / self.n_images[:, None, None], R)

    def subset(self, indices: np.ndarray) -> CalibrationData:
        """The poses at ``indices`` (the reference must be among them; it is re-indexed)."""
        idx = np.asarray(indices, dtype=int)
        where = np.flatnonzero(idx == self.reference)
        if len(where) == 0:
            raise CalibrationDataError("a subset must keep the reference pose")
        return CalibrationData(self.q[idx], self.q_std[idx], self.c[idx], self.c_cov[idx],
                               self.n_images[idx], self.R_robot_cam, int(where[0]),
                               self.skipped, dict(self.meta))

    # ----------------------------------------------------------- file io
    def as_dict(self) -> dict:
        return {
            "format": FORMAT,
            "version": VERSION,
            "units": "SI (rad, m)",
            "R_robot_cam": self.R_robot_cam.tolist(),
            "reference": self.reference,
            "poses": [
                {"q": self.q[k].tolist(), "q_std": self.q_std[k].tolist(), "c": self.c[k].tolist(),
                 "c_cov": self.c_cov[k].tolist(), "n_images": int(self.n_images[k])}
                for k in range(self.n_poses)
            ],
            "skipped": [{"index": s.index, "reason": s.reason, "q_target": list(s.q_target)}
                        for s in self.skipped],
            "meta": self.meta,
        }

    def save(self, path: str | Path) -> None:
        """Write the data file (JSON), atomically."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(self.as_dict(), indent=1, allow_nan=False) + "\n")
        tmp.replace(path)

    @classmethod
    def from_dict(cls, d: object) -> CalibrationData:
        if not isinstance(d, dict):
            raise CalibrationDataError(f"expected a JSON object, got {type(d).__name__}")
        if d.get("format") != FORMAT:
            raise CalibrationDataError(f"not a calibration data file (format = {d.get('format')!r}, "
                                       f"expected {FORMAT!r})")
        if d.get("version") != VERSION:
            raise CalibrationDataError(f"unsupported data file version {d.get('version')!r} "
                                       f"(this program reads version {VERSION})")
        check_keys(d, FILE_KEYS, CalibrationDataError, "a calibration data file")
        try:
            poses = d["poses"]
            if not isinstance(poses, list) or not poses:
                raise CalibrationDataError("'poses' must be a non-empty list")
            for k, p in enumerate(poses):
                if isinstance(p, dict):
                    check_keys(p, POSE_KEYS, CalibrationDataError, f"pose {k}")
            arrays = {key: [p[key] for p in poses] for key in POSE_KEYS}
            n_img = np.asarray(arrays.pop("n_images"))
            if n_img.dtype.kind == "f" and np.all(n_img == np.round(n_img)):
                n_img = n_img.astype(int)
            skipped = tuple(SkippedPose(int(s["index"]), str(s["reason"]),
                                        tuple(float(v) for v in s["q_target"]))
                            for s in d.get("skipped", []))
            return cls(n_images=n_img, R_robot_cam=d["R_robot_cam"], reference=int(d.get("reference", 0)),
                       skipped=skipped, meta=dict(d.get("meta", {})),
                       **{k: np.asarray(v, dtype=float) for k, v in arrays.items()})
        except CalibrationDataError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise CalibrationDataError(f"malformed calibration data: {type(exc).__name__}: {exc}") from exc

    @classmethod
    def load(cls, path: str | Path) -> CalibrationData:
        """Read and validate a data file.

        Raises
        ------
        CalibrationDataError
            If the file cannot be read, is not JSON, is not this format, or
            holds inconsistent or non-finite values.
        """
        return load_json_file(path, cls.from_dict, CalibrationDataError, "calibration data")
