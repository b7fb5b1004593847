"""Fault injection: what a real in-hand camera system meets, applied inside the simulator only.

The controller sees only the effects — frames missing or late, images
altered, resolver readings wrong, a motor weak — never the faults themselves.

Grammar
-------
``SPEC`` is one or more faults separated by ``;``, each ``kind:key=value,...``
(``@`` separates items like ``,``; a bare first item is the kind's positional
key). Times are simulated seconds from the start of the trial (``t=3``,
``t=3s`` or ``t=3000ms``); legs are numbered 1..3.

=========== ================================== ===================================================
kind        keys (default)                     effect
=========== ================================== ===================================================
drop        p, t (0), dur (inf)                each frame lost with probability p (seeded)
burst       t, n                               n consecutive frames lost from the first at >= t
occlude     t, dur, frac, at (0.5)             a plate between camera and ball covers ``frac``
                                               of the ball's image (at ``at`` x the distance)
jitter      std, honest (true), t (0),         exposure (and resolver latch) at t_k + N(0, std)
                                               truncated to +-0.45 T;
            dur (inf)                          honest=false: exposure only, nominal stamp t_k
latency     periods (1, positional), t         the first frame at >= t arrives ``periods`` late
distractor  t, dur, sep (0.05 m), dz (0 m)     a second ball crosses the view, passing ``sep``
                                               beside the ball (``dz`` deeper)
light       step (grey levels), t, dur (inf)   every grey level shifted by ``step``
glitch      leg, t, rad                        one frame's latched resolver reading of ``leg``
                                               off by ``rad``
saturate    leg, torque, t, dur                the motor torque limit of ``leg`` scaled by
                                               ``torque`` (0..1]
=========== ================================== ===================================================

Example: ``burst:t=3.0,n=12;occlude:t=4,dur=0.3,frac=0.6;latency:+1@t=5``.

Occluder: a real body in the render client (a thin plate, flat grey at
coverage :data:`OCCLUDER_COVERAGE`: dimmer than the ball, a little brighter
than the backdrop), placed each frame on the line of sight at ``at`` times the
ball's distance so that the half-plane edge covers ``frac`` of the ball's
(undistorted) disc. The ball's impostor fill leaves pixels that something in
front of it drew (:meth:`sim.ball_conic.BallConics.fill_hole`), so the plate
truly hides the ball. While it exists the render takes its general path (the
whole window region through the tiny renderer, ~0.5 ms more per frame); it is
created at the occlusion's start and removed at its end.

Distractor: a second impostor ball (:meth:`sim.render.InHandCamera.add_ball`),
kept behind the camera (invisible) except during its passage, when it moves
in the camera frame relative to the true ball from ``x = -0.2 m`` to
``+0.2 m`` at lateral offset ``sep`` (and depth offset ``dz``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from delta.camera import CAMERA_PERIOD
from delta.interfaces import Frame, Window
from sim._pybullet import pb
from sim.errors import SimError

#: Coverage of the occluding plate (0 backdrop .. 1 ball): red 242 of the
#: renderer's white-to-black scale; not 0, so the ball's fill does not paint over it.
OCCLUDER_COVERAGE = 1.0 - 242 / 255
#: The distractor's path in the camera frame, relative to the ball (m): x from -X to +X.
DISTRACTOR_SWEEP = 0.2

_INF = math.inf


class FaultSpecError(SimError, ValueError):
    """A ``--faults`` SPEC that does not parse: unknown kind or key, or a bad value."""


@dataclass(frozen=True)
class _Key:
    kind: str  # "time" (s), "float", "int", "bool", "leg"
    default: object = None  # None: required
    lo: float = -_INF
    hi: float = _INF


_T = _Key("time", 0.0, 0.0)
SCHEMA: dict[str, dict[str, _Key]] = {
    "drop": {"p": _Key("float", None, 0.0, 1.0), "t": _T, "dur": _Key("time", _INF, 0.0)},
    "burst": {"t": _Key("time", None, 0.0), "n": _Key("int", None, 1, 100_000)},
    "occlude": {"t": _Key("time", None, 0.0), "dur": _Key("time", None, 0.0),
                "frac": _Key("float", None, 0.0, 1.0), "at": _Key("float", 0.5, 0.05, 0.95)},
    "jitter": {"std": _Key("time", None, 0.0, CAMERA_PERIOD / 4), "honest": _Key("bool", True),
               "t": _T, "dur": _Key("time", _INF, 0.0)},
    "latency": {"periods": _Key("int", 1, 1, 120), "t": _Key("time", None, 0.0)},
    "distractor": {"t": _Key("time", None, 0.0), "dur": _Key("time", 0.4, CAMERA_PERIOD),
                   "sep": _Key("float", 0.05, -1.0, 1.0), "dz": _Key("float", 0.0, -0.3, 1.0)},
    "light": {"step": _Key("float", None, -255.0, 255.0), "t": _Key("time", None, 0.0),
              "dur": _Key("time", _INF, 0.0)},
    "glitch": {"leg": _Key("leg"), "t": _Key("time", None, 0.0), "rad": _Key("float", None, -1.0, 1.0)},
    "saturate": {"leg": _Key("leg"), "torque": _Key("float", None, 0.0, 1.0),
                 "t": _Key("time", None, 0.0), "dur": _Key("time", None, 0.0)},
}
#: The positional (bare) key of each kind that has one.
POSITIONAL = {"latency": "periods", "drop": "p", "jitter": "std", "light": "step"}
KINDS = tuple(SCHEMA)


@dataclass(frozen=True)
class Fault:
    """One parsed fault: its ``kind`` and every key's value (SI: s, m, rad; ``leg`` 0-based)."""

    kind: str
    values: tuple[tuple[str, object], ...]

    def __getitem__(self, key: str):
        return dict(self.values)[key]

    @property
    def start(self) -> float:
        """When the fault begins (s)."""
        return float(self["t"])

    def end(self, period: float = CAMERA_PERIOD) -> float:
        """When it is over (s): instantaneous faults last one frame, a burst n frames."""
        v = dict(self.values)
        if "dur" in v:
            return self.start + float(v["dur"])
        if self.kind == "burst":
            return self.start + int(v["n"]) * period
        if self.kind == "latency":
            return self.start + (int(v["periods"]) + 1) * period
        return self.start + period

    def text(self) -> str:
        """The fault in the SPEC grammar (legs 1-based, times in s)."""
        parts = []
        for k, val in self.values:
            if k == "leg":
                val = int(val) + 1
            elif isinstance(val, bool):
                val = str(val).lower()
            elif isinstance(val, float):
                val = format(val, "g")
            parts.append(f"{k}={val}")
        return f"{self.kind}:{','.join(parts)}"


def _valid() -> str:
    return "; ".join(f"{k}: {', '.join(SCHEMA[k])}" for k in KINDS)


_NUMBER = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)(ms|s|m|rad)?$")


def _value(kind: str, key: str, spec: _Key, text: str):
    where = f"fault {kind!r}, key {key!r}"
    if spec.kind == "bool":
        low = text.lower()
        if low in ("true", "1", "yes"):
            return True
        if low in ("false", "0", "no"):
            return False
        raise FaultSpecError(f"{where}: {text!r} is not true or false")
    m = _NUMBER.match(text)
    if not m:
        raise FaultSpecError(f"{where}: {text!r} is not a number")
    x, unit = float(m.group(1)), m.group(2)
    if unit == "ms" and spec.kind == "time":
        x *= 1e-3
    elif unit is not None and not ((unit == "s" and spec.kind == "time")
                                   or (unit == "m" and key in ("sep", "dz"))
                                   or (unit == "rad" and key == "rad")):
        raise FaultSpecError(f"{where}: unit {unit!r} does not apply (times take s or ms)")
    if spec.kind in ("int", "leg"):
        if x != int(x):
            raise FaultSpecError(f"{where}: {text!r} must be an integer")
        x = int(x)
        if spec.kind == "leg":
            if not 1 <= x <= 3:
                raise FaultSpecError(f"{where}: leg {x} does not exist; legs are 1, 2, 3")
            return x - 1
    if not (math.isfinite(x) and spec.lo <= x <= spec.hi):
        raise FaultSpecError(f"{where}: {text!r} is outside [{spec.lo:g}, {spec.hi:g}]")
    if key in ("frac", "torque", "p") and x == 0 and kind != "drop":
        raise FaultSpecError(f"{where}: must be > 0")
    return x


def parse_faults(spec: str) -> tuple[Fault, ...]:
    """Parse a SPEC (see the module docstring) into faults, in the order given.

    Raises
    ------
    FaultSpecError
        Empty SPEC, unknown kind or key, repeated or missing key, bad value;
        the message names the fault and lists the valid kinds and keys.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise FaultSpecError(f"empty fault SPEC; give kind:key=value,... separated by ';' ({_valid()})")
    faults = []
    for part in (p.strip() for p in spec.split(";")):
        if not part:
            continue
        kind, sep, rest = part.partition(":")
        kind = kind.strip().lower()
        if kind not in SCHEMA:
            raise FaultSpecError(f"unknown fault kind {kind!r}; valid kinds and keys: {_valid()}")
        keys = SCHEMA[kind]
        given: dict[str, object] = {}
        items = [i.strip() for i in re.split(r"[,@]", rest)] if sep else []
        for n, item in enumerate(i for i in items if i):
            key, eq, text = item.partition("=")
            if not eq:
                if n == 0 and kind in POSITIONAL:
                    key, text = POSITIONAL[kind], item
                else:
                    raise FaultSpecError(f"fault {kind!r}: {item!r} is not key=value "
                                         f"(keys of {kind}: {', '.join(keys)})")
            key = key.strip().lower()
            if key not in keys:
                raise FaultSpecError(f"fault {kind!r} has no key {key!r}; keys of {kind}: "
                                     f"{', '.join(keys)} (all kinds: {_valid()})")
            if key in given:
                raise FaultSpecError(f"fault {kind!r}: key {key!r} given twice")
            given[key] = _value(kind, key, keys[key], text.strip())
        values = []
        for key, ks in keys.items():
            if key not in given and ks.default is None:
                raise FaultSpecError(f"fault {kind!r} needs {key}=...; keys of {kind}: {', '.join(keys)}")
            values.append((key, given.get(key, ks.default)))
        faults.append(Fault(kind, tuple(values)))
    if not faults:
        raise FaultSpecError(f"empty fault SPEC; give kind:key=value,... separated by ';' ({_valid()})")
    return tuple(faults)


def _frame_at(t: float, period: float) -> int:
    """Index of the first frame exposed at or after ``t`` (frame k at k * period, k >= 1)."""
    return max(1, math.ceil(t / period - 1e-9))


@dataclass
class FaultInjector:
    """Applies faults to one :class:`sim.world.World` through its hooks.

    Parameters
    ----------
    faults : sequence of Fault
    rng : numpy.random.Generator
        Random frame loss and exposure jitter (seeded from the trial's seed).

    Attributes
    ----------
    log : list of dict
        What was injected: ``{"t", "kind", "what"}`` (s), in time order.
    """

    faults: tuple[Fault, ...]
    rng: np.random.Generator
    log: list[dict] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.faults = tuple(self.faults)
        self._world = None
        self._distractor = None
        self._occluder: int | None = None
        self._pending = False  # a late frame was delivered: the next exposure is due now
        self._done: set[int] = set()  # one-off faults already applied (by position)
        self._logged: set[tuple[int, str]] = set()
        # Looked up per physics step and per frame: grouped once here, not filtered each time.
        self._by_kind: dict[str, list[tuple[int, Fault]]] = {}
        for i, f in enumerate(self.faults):
            self._by_kind.setdefault(f.kind, []).append((i, f))

    def of(self, kind: str) -> list[tuple[int, Fault]]:
        """The faults of one kind with their positions in ``faults`` (do not modify the list)."""
        return self._by_kind.get(kind, [])

    def _note(self, i: int, t: float, what: str, once: str = "") -> None:
        if once:
            if (i, once) in self._logged:
                return
            self._logged.add((i, once))
        self.log.append({"t": float(t), "kind": self.faults[i].kind, "what": what})

    # ------------------------------------------------------------ set-up
    def attach(self, world) -> None:
        """Called once by the world after its renderer exists: add the distractor ball."""
        self._world = world
        if self.of("distractor") and world._renderer is not None:
            self._distractor = world._renderer.add_ball(world.config.ball_radius, (0.0, 0.0, -10.0))

    def close(self) -> None:
        """Remove the occluder if one is in the scene."""
        if self._occluder is not None and self._world is not None:
            pb.removeBody(self._occluder, physicsClientId=self._world.client)
            self._occluder = None

    # ------------------------------------------------------------ motors
    def motor_forces(self, t: float, forces: list[float]) -> list[float]:
        """The motor torque limits (N m) in force at time ``t`` (s)."""
        out = forces
        for i, f in self.of("saturate"):
            if f.start <= t < f.end():
                if out is forces:
                    out = list(forces)
                out[f["leg"]] *= f["torque"]
                self._note(i, t, f"leg {f['leg'] + 1} torque limit x {f['torque']:g}", "on")
        return out

    # ------------------------------------------------------------ frames
    def _lost(self, k: int, t: float) -> bool:
        for i, f in self.of("burst"):
            k0 = _frame_at(f.start, CAMERA_PERIOD)
            if k0 <= k < k0 + f["n"]:
                self._note(i, t, f"{f['n']} frames lost from frame {k0}", "on")
                return True
        for i, f in self.of("drop"):
            if f.start <= t < f.end() and self.rng.random() < f["p"]:
                self._note(i, t, f"frame {k} lost")
                return True
        return False

    def next_frame(self, world, window: Window | None) -> Frame:
        """:meth:`sim.world.World.next_frame` with the faults applied."""
        cfg = world.config
        spf, T = cfg.steps_per_frame, CAMERA_PERIOD
        while True:
            if self._pending and world._steps % spf == 0:
                self._pending = False  # the exposure after a late frame is due now
            else:
                world.advance(spf - world._steps % spf)
            k = world._steps // spf
            t = k * T
            if not self._lost(k, t):
                break
        world._frame_index = k
        reading = world.read_resolvers()
        q = reading.q
        delay, stamp = 0.0, t
        for i, f in self.of("jitter"):
            if f.start <= t < f.end():
                # Truncated at 0.45 T: a real exposure never swaps two frames, and the
                # stamps must stay increasing (std is at most T/4, so ~7 % of draws clip).
                d = float(np.clip(self.rng.normal(0.0, f["std"]), -0.45 * T, 0.45 * T))
                delay += d
                if f["honest"]:
                    stamp += d
                self._note(i, t, f"exposure jitter std {f['std'] * 1e3:g} ms, "
                                 f"{'honest' if f['honest'] else 'nominal'} stamps", "on")
        if stamp != t:
            # Honest stamp: the resolvers are latched at the true exposure too
            # (the whole frame happened at t + delay; to first order in delay).
            theta = (world.mechanism.theta() + world.mechanism.theta_dot() * delay).tolist()
            q = world.config.resolver.read(theta, world._th0, world._resolver_rng)
            q.setflags(write=False)
        for i, f in self.of("glitch"):
            if i not in self._done and t >= f.start - 1e-9:
                self._done.add(i)
                q = q.copy()
                q[f["leg"]] += f["rad"]
                q.setflags(write=False)
                self._note(i, t, f"leg {f['leg'] + 1} read {f['rad']:+g} rad off")
        image = self._image(world, window, t, delay)
        frame = Frame(stamp, image, window, q, k)
        for i, f in self.of("latency"):
            if i not in self._done and t >= f.start - 1e-9:
                self._done.add(i)
                world.advance(spf * f["periods"])
                self._pending = True
                self._note(i, t, f"frame {k} delivered {f['periods']} period(s) late")
        return frame

    def _image(self, world, window: Window, t: float, delay: float) -> np.ndarray:
        if world._renderer is None:
            return np.zeros((0, 0), dtype=np.uint8)
        R_wc, t_wc = world.camera_pose()
        ball = None
        if delay:
            # Exposure at t + delay: the ball there, the camera moved by its velocity.
            ball = world.ball_position(world.t + delay)
            t_wc = t_wc + world.mechanism.platform_velocity() * delay
        ball_now = world.ball_position() if ball is None else ball
        self._place_distractor(R_wc, t_wc, ball_now, t)
        self._place_occluder(world, R_wc, t_wc, ball_now, t)
        image = world.render(window, ball_position=ball, camera_pose=(R_wc, t_wc))
        for i, f in self.of("light"):
            if f.start <= t < f.end():
                image = np.clip(image.astype(np.int16) + round(f["step"]), 0, 255).astype(np.uint8)
                self._note(i, t, f"brightness {f['step']:+g} grey levels", "on")
        return image

    def _place_distractor(self, R_wc, t_wc, ball, t: float) -> None:
        if self._distractor is None:
            return
        for i, f in self.of("distractor"):
            if f.start <= t < f.end():
                tau = (t - f.start) / max(f["dur"], 1e-9)
                x = DISTRACTOR_SWEEP * (2 * tau - 1)
                self._distractor.move(ball + R_wc @ np.array([x, f["sep"], f["dz"]]))
                self._note(i, t, f"second ball crossing the view {f['sep'] * 1e3:g} mm beside", "on")
                return
        # Elsewhere: 1 m behind the camera, where nothing is drawn.
        self._distractor.move(t_wc - R_wc[:, 2])

    def _place_occluder(self, world, R_wc, t_wc, ball, t: float) -> None:
        active = [(i, f) for i, f in self.of("occlude") if f.start <= t < f.end()]
        if not active:
            self.close()
            return
        i, f = active[0]
        pose = occluder_pose(t_wc, R_wc, ball, world.config.ball_radius, f["frac"], f["at"])
        centre, quat, half = pose
        client = world.client
        if self._occluder is None:
            grey = 1.0 - OCCLUDER_COVERAGE
            vs = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[grey, grey, grey, 1],
                                      physicsClientId=client)
            self._occluder = pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=-1,
                                                baseVisualShapeIndex=vs, basePosition=centre,
                                                baseOrientation=quat, physicsClientId=client)
            self._note(i, t, f"occluder over {f['frac'] * 100:g} % of the ball for {f['dur']:g} s")
        else:
            pb.resetBasePositionAndOrientation(self._occluder, centre, quat, physicsClientId=client)


def covered_fraction(u: float) -> float:
    """Fraction of a unit disc beyond the line x = u (u in [-1, 1])."""
    u = min(max(u, -1.0), 1.0)
    return (math.acos(u) - u * math.sqrt(1 - u * u)) / math.pi


def occluder_pose(eye, R_wc, ball, radius: float, frac: float, at: float):
    """Centre (m), quaternion and half-extents (m) of a plate hiding ``frac`` of the ball's disc.

    The plate is normal to the line of sight, ``at`` x the ball's distance
    from the eye; its edge is a straight line across the ball's cone, placed
    (a root of :func:`covered_fraction` by Brent's method) so that the part of the disc
    beyond it has area fraction ``frac``; it extends from there across the
    camera's +x side.
    """
    eye, ball = np.asarray(eye, float), np.asarray(ball, float)
    los = ball - eye
    d = float(np.linalg.norm(los))
    ez = los / d
    ex = R_wc[:, 0] - ez * float(R_wc[:, 0] @ ez)
    ex /= np.linalg.norm(ex)
    ey = np.cross(ez, ex)
    s = at * d
    rho = s * math.tan(math.asin(min(radius / d, 0.999)))
    # covered_fraction falls from 1 to 0 over u in [-1, 1]; frac at the ends is the end itself.
    if frac >= 1.0:
        u = -1.0
    elif frac <= 0.0:
        u = 1.0
    else:
        u = brentq(lambda x: covered_fraction(x) - frac, -1.0, 1.0, xtol=1e-15)
    edge = -u * rho  # the plate covers x < edge (its side towards -x)
    half = 3.0 * rho
    centre = eye + ez * s + ex * (edge - half)
    R = np.column_stack([ex, ey, ez])
    quat = _quaternion(R)
    return centre.tolist(), quat, [half, half, 1e-4]


def _quaternion(R: np.ndarray) -> list[float]:
    """(x, y, z, w) of a rotation matrix (PyBullet's order)."""
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
    return [x, y, z, w]
