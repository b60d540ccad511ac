"""Simulation-only options of the MuJoCo model: what the simulated world has that the
optimisation model does not.

:func:`exostab.model.mjcf.mjcf_string` takes a :class:`SimulationOptions`; ``None`` (or the
default ``SimulationOptions()``) gives exactly the rigid model on a flat floor.

- :class:`FlexJoint`: a passive spring-damper hinge in series with an actuated joint, between the
  parent link and the joint (as Wandercraft's Jiminy simulator models ATALANTE's structural
  deformation). It has no actuator and no sensor: the encoders sit on the motor side, so the
  ``<joint>_pos`` sensor keeps measuring the actuated joint only, and the deflection is only
  seen through the IMUs and the load cells.
- :class:`Terrain`: slightly raised and tilted box tiles on the floor (:func:`random_tiles`).
- :class:`ContactSettings`: stiffness/damping time constant and friction of the ground contact.
- ``collision_links``: link geoms collide with the ground (not with each other nor with the
  soles), so a fall is a MuJoCo contact of a non-sole geom. The foot bodies' own link geoms
  stay non-colliding: their stick reaches down to the sole plane, and the sole box already is
  that body's contact geometry.

Flex joints sit in the kinematic tree, so they are interleaved with the actuated joints in
``qpos``/``qvel``: use :func:`exostab.model.mjcf.actuated_addresses` rather than ``qpos[7:]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

Vec3 = tuple[float, float, float]

FLEX_ARMATURE = 0.01
"""Default inertia in [kg·m²] of a flex joint's frame: keeps the stiff flex mode of a swinging
foot integrable at the 1 ms timestep (enough for weakly damped joints such as the ankle; see
:class:`FlexJoint` for stiff ones)."""


@dataclass(frozen=True)
class FlexJoint:
    """A passive hinge spring-damper in series with actuated joint ``joint``.

    axis: rotation axis in the frame of the actuated joint's (child) body, normalised by the
    MJCF writer; stiffness: in [N·m/rad] (rest angle 0); damping: in [N·m·s/rad]; label: tells
    apart several flex joints of one joint. The MuJoCo joint is named ``<joint>_flex`` (or
    ``<joint>_flex_<label>``); it sits at the body origin, before the actuated joint, so it
    deflects the whole subtree relative to the parent link. armature: inertia in [kg·m²] of the
    frame between the flex and the actuated joint; with an explicit joint PD of damping kd at
    timestep dt it must be ≳ kd·dt/2 (more with command delay), or the pair chatters.
    """

    joint: str
    axis: Vec3
    stiffness: float
    damping: float
    label: str = ""
    armature: float = FLEX_ARMATURE

    def __post_init__(self) -> None:
        if not self.stiffness > 0:
            raise ValueError(f"FlexJoint {self.joint}: stiffness must be positive, got {self.stiffness}")
        if self.damping < 0:
            raise ValueError(f"FlexJoint {self.joint}: damping must be non-negative, got {self.damping}")
        if self.armature < 0:
            raise ValueError(f"FlexJoint {self.joint}: armature must be non-negative, got {self.armature}")
        if np.linalg.norm(self.axis) < 1e-9:
            raise ValueError(f"FlexJoint {self.joint}: axis must be non-zero, got {self.axis}")

    @property
    def name(self) -> str:
        """Name of the MuJoCo hinge."""
        return f"{self.joint}_flex_{self.label}" if self.label else f"{self.joint}_flex"


@dataclass(frozen=True)
class Tile:
    """A rigid box tile on the floor.

    x, y: centre of its top face in the world, in [m]; size_x, size_y: full extents in [m];
    height: top-face centre above z = 0 in [m]; roll, pitch: tilt about world x then y in [rad]
    (``R = Ry(pitch) Rx(roll)``).
    """

    x: float
    y: float
    size_x: float
    size_y: float
    height: float
    roll: float = 0.0
    pitch: float = 0.0


TILE_THICKNESS = 0.04
"""Full thickness of a tile box in [m]: its bottom is below the floor plane (tiles and floor
do not collide with each other), so a sole can never reach the tile's underside."""


@dataclass(frozen=True)
class Terrain:
    """Tiles added to the world (``tile_<i>`` in tuple order); the floor plane stays underneath."""

    tiles: tuple[Tile, ...] = ()

    def extent(self) -> tuple[float, float, float, float] | None:
        """(x_low, x_high, y_low, y_high) [m] of the tiles' bounding box, None without tiles."""
        if not self.tiles:
            return None
        return (
            min(tile.x - tile.size_x / 2 for tile in self.tiles),
            max(tile.x + tile.size_x / 2 for tile in self.tiles),
            min(tile.y - tile.size_y / 2 for tile in self.tiles),
            max(tile.y + tile.size_y / 2 for tile in self.tiles),
        )


@dataclass(frozen=True)
class ContactSettings:
    """Ground contact of the soles, the floor and the tiles.

    solref_timeconst: MuJoCo contact time constant in [s] (larger = softer); solref_damping:
    damping ratio [-]; friction: sliding friction coefficient [-].
    """

    solref_timeconst: float = 0.02
    solref_damping: float = 1.0
    friction: float = 1.0


@dataclass(frozen=True)
class SimulationOptions:
    """Everything the simulator adds to the description (see the module docstring).

    timestep: physics step in [s]; visuals: draw the exoskeleton, the user and the terrain with
    visual-only geometry (:mod:`exostab.model.visuals`; the simulated geometry is the same either
    way, only hidden in group 3).
    """

    flex_joints: tuple[FlexJoint, ...] = ()
    terrain: Terrain | None = None
    contact: ContactSettings = field(default_factory=ContactSettings)
    collision_links: bool = False
    timestep: float = 0.001
    visuals: bool = True


def random_tiles(
    rng: np.random.Generator,
    length: float = 6.0,
    width: float = 1.2,
    tile_size: float = 0.25,
    height_std: float = 0.003,
    height_max: float = 0.006,
    tilt_max_deg: float = 1.0,
    start_x: float = -0.3,
    flat_start: float = 0.6,
    offset_y: float = 0.0,
) -> Terrain:
    """Square tiles of random height and tilt covering the walking strip.

    The strip is x ∈ [start_x, start_x + length], y ∈ [−width/2, width/2] in [m]. Its first
    ``flat_start`` metres carry no tiles, so the robot starts on the flat floor (by default
    x ∈ [−0.3, 0.3], around the standing feet); tiles of ``tile_size`` [m] cover the rest (the
    last row/column may overhang the strip). Heights [m] are normal with mean height_max/2 and
    std ``height_std``, clipped to [0, height_max], so the terrain undulates around a few mm
    above the start zone; roll and pitch are independent and uniform in ±tilt_max_deg [deg].
    A 1° tilt lifts a 0.25 m tile's edge by 2.2 mm above its centre. ``offset_y`` [m] shifts the
    tile grid, and with it the strip, sideways; 0 puts a tile's centre on the walking line y = 0.
    """
    x0 = start_x + flat_start
    span_x, span_y = start_x + length - x0, width
    if span_x <= 0 or span_y <= 0:
        return Terrain()
    count_x = int(np.ceil(span_x / tile_size - 1e-9))
    count_y = int(np.ceil(span_y / tile_size - 1e-9))
    xs = x0 + (np.arange(count_x) + 0.5) * tile_size
    # Centred in y so that y = 0 (the walking line) is symmetric, unless shifted by offset_y.
    ys = (np.arange(count_y) - (count_y - 1) / 2) * tile_size + offset_y
    count = count_x * count_y
    heights = np.clip(rng.normal(height_max / 2, height_std, count), 0.0, height_max)
    tilt_max = np.deg2rad(tilt_max_deg)
    rolls = rng.uniform(-tilt_max, tilt_max, count)
    pitches = rng.uniform(-tilt_max, tilt_max, count)
    tiles = []
    for k, (i, j) in enumerate((i, j) for i in range(count_x) for j in range(count_y)):
        tiles.append(
            Tile(
                x=float(xs[i]),
                y=float(ys[j]),
                size_x=tile_size,
                size_y=tile_size,
                height=float(heights[k]),
                roll=float(rolls[k]),
                pitch=float(pitches[k]),
            )
        )
    return Terrain(tiles=tuple(tiles))
