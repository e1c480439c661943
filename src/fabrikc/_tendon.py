"""The tendons of a continuum segment (a frozen, validated value type; pure data)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np

from ._errors import RobotError

__all__ = ["Routing", "ROUTINGS", "Tendons"]


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)


#: How a segment's tendons are routed: ``"base"``, from the robot's base through every
#: proximal continuum segment (the usual routing); ``"segment"``, from the segment's own base.
Routing = Literal["base", "segment"]
ROUTINGS: tuple[str, ...] = get_args(Routing)


@dataclass(frozen=True, slots=True)
class Tendons:
    """The tendons (cables) that end at a continuum segment's end.

    Attributes:
        angles_deg: Angle σ of each tendon around the backbone, degrees, from the segment base
            frame's x axis towards its y axis (the same angle in every segment it runs through:
            the frames are carried without twist, eq. 2).
        radius: Distance of the tendons from the backbone, robot units (> 0).
        routing: :data:`Routing`.

    A tendon's length change (positive = shortening) is r Σⱼ θⱼ cos(σ + δⱼ) + Σⱼ (Lⱼ⁰ − Lⱼ) over
    the continuum segments j it runs through (Lⱼ⁰: the straight configuration's length): see
    ``docs/conventions.md``. Build evenly spaced ones with :meth:`evenly`.
    """

    angles_deg: tuple[float, ...]
    radius: float
    routing: Routing = "base"

    def __post_init__(self) -> None:
        angles = tuple(self.angles_deg) if isinstance(self.angles_deg, (list, tuple)) else None
        if not angles:
            raise RobotError("angles_deg must be a non-empty list of angles", field="tendons.angles_deg")
        if not all(_is_number(a) and math.isfinite(a) for a in angles):
            raise RobotError(f"angles_deg must be finite numbers, got {list(angles)!r}", field="tendons.angles_deg")
        object.__setattr__(self, "angles_deg", tuple(float(a) for a in angles))
        if not _is_number(self.radius) or not (math.isfinite(self.radius) and self.radius > 0):
            raise RobotError(f"radius must be a positive number, got {self.radius!r}", field="tendons.radius")
        object.__setattr__(self, "radius", float(self.radius))
        if self.routing not in ROUTINGS:
            raise RobotError(f"unknown routing {self.routing!r} (one of {', '.join(ROUTINGS)})", field="tendons.routing")

    @classmethod
    def evenly(cls, count: int, radius: float, offset_deg: float = 0.0, routing: Routing = "base") -> "Tendons":
        """``count`` tendons evenly spaced around the backbone, the first at ``offset_deg``."""
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise RobotError(f"count must be a positive integer, got {count!r}", field="tendons.count")
        if not _is_number(offset_deg) or not math.isfinite(offset_deg):
            raise RobotError(f"offset_deg must be a finite number, got {offset_deg!r}", field="tendons.offset_deg")
        return cls(tuple(float(offset_deg) + 360.0 * k / count for k in range(count)), radius, routing)

    @property
    def angles(self) -> np.ndarray:
        """σ of each tendon, radians, shape (count,)."""
        angles: np.ndarray = np.radians(np.array(self.angles_deg))
        return angles
