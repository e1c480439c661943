"""Robot model: segments, robots and configurations (frozen, validated value types).

Pure data: importing this module does not import numba. Conventions (see
``docs/conventions.md``): lengths in robot units (the robot's ``units``, informational),
angles in radians unless a name ends in ``_deg``. A robot is a serial chain from its
base frame; each segment's base frame is the previous segment's end frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
import numpy.typing as npt

from ._errors import InputError, RobotError
from ._keys import check_keys
from ._tendon import Tendons

__all__ = [
    "SegmentType",
    "Segment",
    "Robot",
    "Configuration",
    "DEFAULT_MAX_BEND_DEG",
    "UNITS",
    "MM_PER_UNIT",
]

#: Bending limit used for a continuum segment whose file gives no ``max_bend_deg``.
#: Below 180° because the virtual link l = L/θ·tan(θ/2) (eq. 3) grows without
#: bound as θ → 180°.
DEFAULT_MAX_BEND_DEG = 160.0

# The default solver never bends a segment beyond 179° (the virtual link's cap); a 180° limit
# means "no limit".


#: The length units a robot may be written in, and how many millimetres each is.
MM_PER_UNIT = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}
UNITS = tuple(MM_PER_UNIT)


class SegmentType(str, Enum):
    """The three segment types of a robot file's ``type`` key."""

    CONTINUUM = "continuum"
    RIGID = "rigid"
    PRISMATIC = "prismatic"


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)


@dataclass(frozen=True, slots=True)
class Segment:
    """One segment of a serial continuum robot.

    Attributes:
        type: continuum (constant curvature, bends by θ in the plane δ), rigid
            (straight, fixed length) or prismatic (straight along its base z axis,
            variable length — the paper's feeding joint).
        length_min, length_max: Length range in robot units; equal for a fixed
            length. A continuum segment with ``length_min < length_max`` is extensible.
        max_bend_deg: Bending limit on θ in degrees, in (0, 180]; only for
            continuum segments (``None`` for the others).
        tendons: The tendons ending at this segment's end (continuum segments only), or ``None``.
        radius: The body's radius around the backbone, robot units (>= 0; 0 is a line): what
            the clearance to obstacles is measured from.

    Build them with :meth:`continuum`, :meth:`rigid` or :meth:`prismatic`.
    """

    type: SegmentType
    length_min: float
    length_max: float
    max_bend_deg: float | None = None
    tendons: Tendons | None = None
    radius: float = 0.0

    def __post_init__(self) -> None:
        if not _is_number(self.radius) or not math.isfinite(self.radius) or self.radius < 0:
            raise RobotError(f"radius must be a finite number >= 0, got {self.radius!r}", field="radius")
        object.__setattr__(self, "radius", float(self.radius))
        if self.tendons is not None and (not isinstance(self.tendons, Tendons) or self.type is not SegmentType.CONTINUUM):
            raise RobotError("tendons are only allowed on continuum segments (a Tendons value)", field="tendons")
        if not isinstance(self.type, SegmentType):
            raise RobotError(f"unknown segment type {self.type!r}", field="type")
        for name in ("length_min", "length_max"):
            value = getattr(self, name)
            if not _is_number(value) or not math.isfinite(value):
                raise RobotError(f"length must be a finite number, got {value!r}", field="length")
        object.__setattr__(self, "length_min", float(self.length_min))
        object.__setattr__(self, "length_max", float(self.length_max))
        if self.length_min > self.length_max:
            raise RobotError(
                f"length range min {self.length_min:g} > max {self.length_max:g}", field="length"
            )
        fixed = self.length_min == self.length_max
        if self.type is SegmentType.RIGID and not fixed:
            raise RobotError("a rigid segment has one fixed length", field="length")
        if self.type is SegmentType.PRISMATIC:
            if self.length_min < 0:
                raise RobotError(f"length must be >= 0, got {self.length_min:g}", field="length")
            if fixed:
                raise RobotError("a prismatic segment needs a range [min, max] with min < max", field="length")
        elif self.length_min <= 0:
            raise RobotError(f"length must be > 0, got {self.length_min:g}", field="length")
        if self.type is SegmentType.CONTINUUM:
            bend = DEFAULT_MAX_BEND_DEG if self.max_bend_deg is None else self.max_bend_deg
            if not _is_number(bend) or not (0.0 < bend <= 180.0):
                raise RobotError(f"max_bend_deg must be in (0, 180], got {bend!r}", field="max_bend_deg")
            object.__setattr__(self, "max_bend_deg", float(bend))
        elif self.max_bend_deg is not None:
            raise RobotError("max_bend_deg is only allowed on continuum segments", field="max_bend_deg")

    @classmethod
    def continuum(
        cls, length: float | Sequence[float], max_bend_deg: float | None = None, tendons: Tendons | None = None,
        radius: float = 0.0,
    ) -> "Segment":
        """A constant-curvature segment; ``length`` fixed or ``(min, max)`` (extensible)."""
        lo, hi = _length_range(length)
        return cls(SegmentType.CONTINUUM, lo, hi, max_bend_deg, tendons, radius)

    @classmethod
    def rigid(cls, length: float, radius: float = 0.0) -> "Segment":
        """A straight segment of fixed ``length``."""
        lo, hi = _length_range(length)
        return cls(SegmentType.RIGID, lo, hi, radius=radius)

    @classmethod
    def prismatic(cls, length_min: float, length_max: float, radius: float = 0.0) -> "Segment":
        """A straight segment along its base z axis with length in [min, max]."""
        return cls(SegmentType.PRISMATIC, length_min, length_max, radius=radius)

    @property
    def fixed_length(self) -> bool:
        return self.length_min == self.length_max

    @property
    def max_bend(self) -> float:
        """Bending limit in radians (0 for straight segments)."""
        return math.radians(self.max_bend_deg) if self.max_bend_deg is not None else 0.0


def _length_range(length: float | Sequence[float]) -> tuple[float, float]:
    if isinstance(length, (list, tuple)):
        if len(length) != 2:
            raise RobotError(f"length range must be [min, max], got {list(length)!r}", field="length")
        return length[0], length[1]
    return length, length  # type: ignore[return-value]


def _as_rotation(value: Any) -> np.ndarray:
    rot = np.array(value, dtype=float)
    if rot.shape != (3, 3) or not np.all(np.isfinite(rot)):
        raise RobotError("base_rotation must be a finite 3x3 matrix", field="base_rotation")
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
        raise RobotError("base_rotation must be a proper rotation matrix", field="base_rotation")
    return rot


@dataclass(frozen=True)
class Robot:
    """A serial chain of segments from a base frame.

    Attributes:
        segments: Segments from the base (index 0) to the tip.
        name: Informational name.
        units: The length unit of every length of the robot, its targets and its tolerances:
            one of :data:`UNITS` (mm, cm, m, in).
        base_position: Base frame origin in world coordinates, shape (3,).
        base_rotation: Base frame axes as columns in world coordinates, shape (3, 3).
    """

    segments: tuple[Segment, ...]
    name: str = ""
    units: str = "mm"
    base_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_rotation: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    # Derived data kept with the robot (its compiled tables, its straight start): private.
    _derived: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        segments = tuple(self.segments)
        if not segments:
            raise RobotError("robot has no segments", field="segments")
        for i, seg in enumerate(segments):
            if not isinstance(seg, Segment):
                raise RobotError(f"not a Segment: {seg!r}", field=f"segments[{i}]")
        object.__setattr__(self, "segments", segments)
        pos = np.array(self.base_position, dtype=float)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise RobotError("base_position must be 3 finite numbers", field="base_position")
        rot = _as_rotation(self.base_rotation)
        if self.units not in MM_PER_UNIT:
            raise RobotError(f"unknown units {self.units!r} (one of {', '.join(UNITS)})", field="units")
        object.__setattr__(self, "base_position", tuple(float(v) for v in pos))
        object.__setattr__(self, "base_rotation", tuple(tuple(float(v) for v in row) for row in rot))

    @property
    def n_segments(self) -> int:
        return len(self.segments)

    @property
    def has_tendons(self) -> bool:
        """Whether some segment has tendons (``fabrikc.actuation`` then reports their lengths)."""
        return any(s.tendons is not None for s in self.segments)

    @property
    def mm_per_unit(self) -> float:
        """How many millimetres one of the robot's length units is."""
        return MM_PER_UNIT[self.units]

    @property
    def reach(self) -> float:
        """Sum of the maximal segment lengths (an upper bound on base-to-tip distance)."""
        return float(sum(s.length_max for s in self.segments))

    def straight(self) -> "Configuration":
        """The straight configuration: θ = δ = 0, each length at the middle of its range."""
        rows = self._derived.get("straight")
        if rows is None:
            rows = np.zeros((self.n_segments, 3))
            rows[:, 2] = [0.5 * (s.length_min + s.length_max) for s in self.segments]
            rows.setflags(write=False)
            self._derived["straight"] = rows
        return Configuration._trusted(self, rows)


@dataclass(frozen=True, eq=False)
class Configuration:
    """A configuration of a robot: per segment θ, δ (radians) and length (robot units).

    Attributes:
        robot: The robot this configuration belongs to.
        theta: Bending angles θ, shape (n,), radians, in [0, π]; 0 for straight segments.
        delta: Bending-plane angles δ, shape (n,), radians (paper's eq. 1 convention).
        length: Segment lengths, shape (n,), robot units.

    Arrays are copied and made read-only; the caller's arrays are never touched.
    """

    robot: Robot
    theta: np.ndarray
    delta: np.ndarray
    length: np.ndarray
    # The one read-only (n, 3) array holding the values; theta, delta, length are its columns.
    _rows: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = self.robot.n_segments
        names = ("theta", "delta", "length")
        rows = np.empty((n, 3))
        for col, name in enumerate(names):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (n,):
                raise InputError(
                    f"expected shape ({n},) for the robot's {n} segments, got {arr.shape}",
                    location=f"configuration.{name}",
                )
            rows[:, col] = arr
        finite = np.isfinite(rows).all(axis=0)  # one check for the three columns
        if not finite.all():
            bad = names[int(np.argmin(finite))]
            raise InputError("values must be finite", location=f"configuration.{bad}")
        self._set_rows(rows)

    def _set_rows(self, rows: np.ndarray) -> None:
        # One read-only (n, 3) C array holds the values; theta, delta, length are its
        # columns. The solver takes it as a start without another copy or check.
        rows.setflags(write=False)
        object.__setattr__(self, "_rows", rows)
        object.__setattr__(self, "theta", rows[:, 0])
        object.__setattr__(self, "delta", rows[:, 1])
        object.__setattr__(self, "length", rows[:, 2])

    @classmethod
    def _trusted(cls, robot: Robot, cfg: np.ndarray) -> "Configuration":
        """Wrap a fresh (n, 3) C-contiguous kernel output without re-validating it (internal)."""
        self = object.__new__(cls)
        object.__setattr__(self, "robot", robot)
        self._set_rows(cfg)
        return self

    @classmethod
    def from_array(cls, robot: Robot, cfg: npt.ArrayLike) -> "Configuration":
        """From an (n, 3) array of rows ``[theta, delta, length]``."""
        arr = np.asarray(cfg, dtype=float)
        if arr.shape != (robot.n_segments, 3):
            raise InputError(
                f"expected shape ({robot.n_segments}, 3), got {arr.shape}", location="configuration"
            )
        return cls(robot, arr[:, 0], arr[:, 1], arr[:, 2])

    @classmethod
    def from_list(cls, robot: Robot, items: Any, *, source: str | None = None) -> "Configuration":
        """From the JSON ``configuration`` list: one object per segment, in order."""
        if not isinstance(items, list):
            raise InputError("configuration must be a list of segment objects, a list of [theta, delta, length] rows, "
                             "or an object holding a 'configuration'", source=source)
        if len(items) != robot.n_segments:
            raise InputError(
                f"configuration has {len(items)} entries but the robot has {robot.n_segments} segments",
                source=source,
            )
        theta = np.zeros(robot.n_segments)
        delta = np.zeros(robot.n_segments)
        length = np.zeros(robot.n_segments)
        for i, (item, seg) in enumerate(zip(items, robot.segments)):
            where = f"configuration[{i}]"
            if not isinstance(item, dict):
                raise InputError("must be an object", source=source, location=where)
            kind = item.get("type", seg.type.value)
            if kind != seg.type.value:
                raise InputError(
                    f"type {kind!r} does not match the robot's {seg.type.value!r} segment",
                    source=source,
                    location=f"{where}.type",
                )
            keys = ("length", "theta", "delta") if seg.type is SegmentType.CONTINUUM else ("length",)
            check_keys(item, ("type", "length", "theta", "delta"), where, InputError, source)
            values = {}
            for key in keys:
                if key not in item and key == "length" and seg.fixed_length:
                    values[key] = seg.length_min
                    continue
                if key not in item:
                    raise InputError(f"missing {key!r}", source=source, location=where)
                value = item[key]
                if not _is_number(value) or not math.isfinite(value):
                    raise InputError(
                        f"must be a finite number, got {value!r}", source=source, location=f"{where}.{key}"
                    )
                values[key] = float(value)
            for key in ("theta", "delta"):
                if seg.type is not SegmentType.CONTINUUM and item.get(key, 0.0) not in (0, 0.0):
                    raise InputError(
                        f"a {seg.type.value} segment does not bend", source=source, location=f"{where}.{key}"
                    )
            lo, hi = seg.length_min, seg.length_max
            if seg.fixed_length:  # a fixed length is part of the robot, not of the configuration
                if abs(values["length"] - lo) > 1e-9 * max(1.0, hi):
                    raise InputError(f"length {values['length']:g} outside [{lo:g}, {hi:g}]", source=source, location=f"{where}.length")
                values["length"] = lo
            elif values["length"] < 0.0:  # a variable one may lie outside its range (see violations())
                raise InputError(f"length must be >= 0, got {values['length']:g}", source=source, location=f"{where}.length")
            length[i] = values["length"]
            theta[i] = values.get("theta", 0.0)
            delta[i] = values.get("delta", 0.0)
        return cls(robot, theta, delta, length)

    def as_array(self) -> np.ndarray:
        """An (n, 3) float array of rows ``[theta, delta, length]`` (a new array)."""
        return self._rows.copy()

    def to_list(self) -> list[dict[str, Any]]:
        """The JSON ``configuration`` list: one object per segment, in order."""
        out: list[dict[str, Any]] = []
        for seg, (th, de, ln) in zip(self.robot.segments, self._rows.tolist()):  # tolist: Python floats at once
            if seg.type is SegmentType.CONTINUUM:
                out.append({"type": seg.type.value, "length": ln, "theta": th, "delta": de})
            else:
                out.append({"type": seg.type.value, "length": ln})
        return out

    def within_limits(self, *, atol: float = 1e-9) -> bool:
        """True when every θ is in [0, max_bend] and every length inside its range."""
        return not self.violations(atol=atol)

    def violations(self, *, atol: float = 1e-9) -> list[str]:
        """The limits this configuration is outside of, one line each (empty when within all)."""
        out = []
        for i, (seg, th, ln) in enumerate(zip(self.robot.segments, self._rows[:, 0].tolist(), self._rows[:, 2].tolist())):
            if seg.max_bend_deg is not None and not -atol <= th <= seg.max_bend + atol:
                out.append(f"segment {i}: theta {math.degrees(th):.6g}° outside [0, {seg.max_bend_deg:g}°] (max_bend_deg)")
            if not seg.length_min - atol <= ln <= seg.length_max + atol:
                out.append(f"segment {i}: length {ln:.6g} outside [{seg.length_min:g}, {seg.length_max:g}]")
        return out
