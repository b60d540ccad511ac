"""Fall detection by contact: a body other than a sole touching the ground.

Needs a model built with ``collision_links=True`` (the links then collide with the ground).
"""

from __future__ import annotations

from collections.abc import Iterable

import mujoco
import numpy as np

from exostab.model.description import ExoDescription


class GroundContactCheck:
    """Finds a contact between a ground geom (the floor, ``tile_*`` geoms and ``extra_ground``
    names) and a geom that is not a sole."""

    def __init__(self, model: mujoco.MjModel, description: ExoDescription, extra_ground: Iterable[str] = ()):
        ground = {model.geom("floor").id} | {model.geom(name).id for name in extra_ground}
        ground |= {i for i in range(model.ngeom) if model.geom(i).name.startswith("tile_")}
        soles = {model.geom(f"{foot.side}_sole_box").id for foot in description.feet}
        self._ground = np.array(sorted(ground))
        self._soles = np.array(sorted(soles))

    def touching_body(self, model: mujoco.MjModel, data: mujoco.MjData) -> str | None:
        """Name of the first non-sole body touching the ground, or None."""
        if not data.ncon:
            return None
        # Vectorised over the contacts: this runs at every control tick.
        pairs = data.contact.geom[: data.ncon]
        on_ground = np.isin(pairs, self._ground)
        with_sole = np.isin(pairs, self._soles).any(axis=1)
        touching = np.flatnonzero(on_ground.any(axis=1) & ~with_sole & ~on_ground.all(axis=1))
        if not touching.size:
            return None
        first = touching[0]
        other = pairs[first, 1] if on_ground[first, 0] else pairs[first, 0]
        return model.body(model.geom_bodyid[other]).name
