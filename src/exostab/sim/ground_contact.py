"""Fall detection by contact: a body other than a sole touching the ground.

Needs a model built with ``collision_links=True`` (the links then collide with the ground).
"""

from __future__ import annotations

from collections.abc import Iterable

import mujoco
import numpy as np

from exostab.jit import njit
from exostab.model.description import ExoDescription

_OTHER, _GROUND, _SOLE = 0, 1, 2


class GroundContactCheck:
    """Finds a contact between a ground geom (the floor, ``tile_*`` geoms and ``extra_ground``
    names) and a geom that is not a sole."""

    def __init__(self, model: mujoco.MjModel, description: ExoDescription, extra_ground: Iterable[str] = ()):
        ground = {model.geom("floor").id} | {model.geom(name).id for name in extra_ground}
        ground |= {i for i in range(model.ngeom) if model.geom(i).name.startswith("tile_")}
        soles = {model.geom(f"{foot.side}_sole_box").id for foot in description.feet}
        # One kind per geom, looked up per contact (no set membership test per tick).
        self._kind = np.full(model.ngeom, _OTHER, dtype=np.int8)
        self._kind[sorted(ground)] = _GROUND
        self._kind[sorted(soles)] = _SOLE

    @property
    def geom_kinds(self) -> np.ndarray:
        """(ngeom,) int8 kind of each geom (other, ground, sole), for a compiled caller of
        :func:`first_touching`."""
        return self._kind

    def touching_body(self, model: mujoco.MjModel, data: mujoco.MjData) -> str | None:
        """Name of the first non-sole body touching the ground, or None."""
        if not data.ncon:
            return None
        pairs = data.contact.geom[: data.ncon]
        first = first_touching(pairs, self._kind)
        if first < 0:
            return None
        return self.body_touching(model, pairs[first])

    def body_touching(self, model: mujoco.MjModel, pair: np.ndarray) -> str:
        """Name of the body of the non-ground geom of a contact's geom ``pair`` (2,) that
        :func:`first_touching` found."""
        other = pair[1] if self._kind[pair[0]] == _GROUND else pair[0]
        return model.body(model.geom_bodyid[other]).name


@njit
def first_touching(pairs, kind):
    """Index of the first contact (``pairs``: ``data.contact.geom``, (ncon, 2)) between a ground
    geom and a geom that is neither ground nor a sole (a contact with a sole in it does not
    count), or -1; ``kind``: :attr:`GroundContactCheck.geom_kinds`."""
    for k in range(pairs.shape[0]):
        a, b = kind[pairs[k, 0]], kind[pairs[k, 1]]
        if (a == _GROUND) != (b == _GROUND) and a != _SOLE and b != _SOLE:
            return k
    return -1
