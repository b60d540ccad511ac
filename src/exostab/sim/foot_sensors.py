"""Foot force sensing in simulation: the ground reaction on each sole, summed from MuJoCo's
contacts of the sole box and taken to the sole-frame site → the four 3-axis load cells of each
foot (rigid-plate model of :mod:`exostab.model.load_cells`).

The sole box belongs to the foot (Henke ankle) link, as in the reference model, so a MuJoCo
force/torque sensor on that link would measure the ankle joint's reaction (foot inertia and
weight included), not the ground's. The load cells sit between the sole plate and the ground,
so what they carry is the sum of the sole's contact forces: that is what is computed here.
"""

from __future__ import annotations

import ctypes

import mujoco
import numpy as np

from exostab.control.fixed_order import row_times3, row_times3_into
from exostab.errors import ExostabError
from exostab.jit import c_view, njit_unmanaged
from exostab.model.description import ExoDescription
from exostab.model.load_cells import LoadCellArray


class FootForceReader:
    """Reads the ground reaction on each sole from a MuJoCo model built by
    :func:`exostab.model.mjcf.build_mujoco_model` (after ``mj_forward`` or ``mj_step``)."""

    def __init__(self, model: mujoco.MjModel, description: ExoDescription) -> None:
        self.sides = tuple(foot.side for foot in description.feet)
        self.arrays = {foot.side: LoadCellArray.from_foot(foot) for foot in description.feet}
        self._geom = {foot.side: int(model.geom(f"{foot.side}_sole_box").id) for foot in description.feet}
        self._site = {foot.side: int(model.site(foot.sole_frame_name).id) for foot in description.feet}
        self._model = model
        self._wrench_in_contact = np.zeros(6)
        self._captured = np.zeros((len(self.sides), 6))
        self._elliptic = model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        # Per foot: its sole geom (row 0) and sole-frame site (row 1), as the kernel takes them.
        self._geoms_and_sites = np.array(
            [[self._geom[side] for side in self.sides], [self._site[side] for side in self.sides]],
            dtype=np.int64,
        )
        self._scratch = np.zeros((3, 3))
        # Views of the fixed-size site arrays of the last data read (MuJoCo builds a new array
        # at every attribute access: ≈ 0.1–0.3 µs each, per tick), and of its contact array
        # (:class:`ArenaContacts`; None until a state with contacts). efc_force lives in the
        # arena after the contacts, at an address that moves with their number: read each time.
        self._data: mujoco.MjData | None = None
        self._site_xpos = np.zeros((0, 3))
        self._site_xmat = np.zeros((0, 9))
        self._arena: ArenaContacts | None = None
        self._ncon = 0
        self._contact_pairs = np.zeros((0, 2), dtype=np.int32)

    def capture(self, data: mujoco.MjData) -> None:
        """Keep the current sole wrenches for :attr:`captured`. Call it after a completed
        ``mj_forward``, ``mj_step`` or ``mj_step2``: only then do ``data.contact`` and
        ``data.efc_force`` belong to the same state. After ``mj_step1`` the contacts are new and
        the forces are not solved yet, which is why a loop that reads its sensors between
        ``mj_step1`` and ``mj_step2`` reads the wrenches captured at the end of the previous
        step (one physics step old, like MuJoCo's acceleration-stage sensors)."""
        self.sole_wrenches(data, out=self._captured)

    @property
    def captured(self) -> np.ndarray:
        """(n_feet, 6) wrenches of the last :meth:`capture` (zeros before the first)."""
        return self._captured

    @property
    def contact_pairs(self) -> np.ndarray:
        """(ncon, 2) ``data.contact.geom`` of the last :meth:`capture` or :meth:`sole_wrenches`,
        for a check of the same state that would otherwise fetch it again (e.g.
        :class:`~exostab.sim.walker.FallRule`); a view into MuJoCo's arena, so valid only until
        the next physics step."""
        if self._arena is not None:
            return self._arena.pairs[: self._ncon]
        return self._contact_pairs

    def sole_wrenches(self, data: mujoco.MjData, out: np.ndarray | None = None) -> np.ndarray:
        """(n_feet, 6) ground-on-sole force [N] and torque about the sole origin [N·m], each in
        its sole frame, in :attr:`sides` order; one pass over the contacts for all feet. Written
        into ``out`` when given (no allocation; compiled for the elliptic cone, bit-equal to
        :meth:`sole_wrenches_numpy`)."""
        if not self._elliptic:
            self._contact_pairs = data.contact.geom
            wrenches = self.sole_wrenches_numpy(data)
            if out is None:
                return wrenches
            out[:] = wrenches
            return out
        if out is None:
            out = np.zeros((len(self.sides), 6))
        if data is not self._data:
            self._data, self._site_xpos, self._site_xmat = data, data.site_xpos, data.site_xmat
            self._arena = None
        ncon = self._ncon = data.ncon
        arena = self._arena
        if arena is None and ncon:
            arena = self._arena = ArenaContacts(self._model, data)
        if arena is None:
            self._contact_pairs = data.contact.geom  # no contact yet: (0, 2)
            out[:] = 0.0
            return out
        if ncon:
            arena.verify(data)
        _elliptic_wrenches(
            ncon,
            arena.pairs,
            arena.efc_address,
            arena.frame,
            arena.pos,
            data.efc_force,
            self._site_xpos,
            self._site_xmat,
            self._geoms_and_sites,
            self._scratch,
            out,
        )
        return out

    def sole_wrenches_numpy(self, data: mujoco.MjData) -> np.ndarray:
        """:meth:`sole_wrenches` in numpy, for any friction cone (the reference of the compiled
        version)."""
        wrenches = np.zeros((len(self.sides), 6))
        ncon = data.ncon
        if not ncon:
            return wrenches
        contacts = data.contact
        pairs = contacts.geom[:ncon]
        if self._model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC:
            # Elliptic cone, condim 3: efc_force holds (normal, tangent 1, tangent 2) in the
            # contact frame, which is what mj_contactForce returns.
            force_in_contact = data.efc_force[contacts.efc_address[:ncon, None] + np.arange(3)]
        else:
            force_in_contact = np.empty((ncon, 3))
            for index in range(ncon):
                mujoco.mj_contactForce(self._model, data, index, self._wrench_in_contact)
                force_in_contact[index] = self._wrench_in_contact[:3]
        # Frame rows are the contact axes in the world (x = normal, from geom1 to geom2); the
        # force is the one on geom2.
        force_on_geom2 = np.einsum("nij,ni->nj", contacts.frame[:ncon].reshape(-1, 3, 3), force_in_contact)
        positions = contacts.pos[:ncon]
        for k, side in enumerate(self.sides):
            geom = self._geom[side]
            sign = (pairs[:, 1] == geom).astype(float) - (pairs[:, 0] == geom)
            if not sign.any():
                continue
            force_in_world = force_on_geom2 * sign[:, None]
            lever = positions - data.site_xpos[self._site[side]]
            rotation_sole_in_world = data.site_xmat[self._site[side]].reshape(3, 3)
            wrenches[k, :3] = row_times3(force_in_world.sum(axis=0), rotation_sole_in_world)
            wrenches[k, 3:] = row_times3(np.cross(lever, force_in_world).sum(axis=0), rotation_sole_in_world)
        return wrenches

    def sole_wrench(self, data: mujoco.MjData, side: str) -> tuple[np.ndarray, np.ndarray]:
        """Ground-on-sole force [N] and torque about the sole origin [N·m], in the sole frame."""
        wrench = self.sole_wrenches(data)[self.sides.index(side)]
        return wrench[:3], wrench[3:]

    def corner_forces(self, data: mujoco.MjData, side: str) -> np.ndarray:
        """(4, 3) load-cell forces in [N] in the sole frame, in the description's cell order."""
        return self.arrays[side].corner_forces(*self.sole_wrench(data, side))


@njit_unmanaged
def _elliptic_wrenches(
    ncon, pairs, efc_address, frame, pos, efc_force, site_xpos, site_xmat, geoms_and_sites, scratch, out
):
    """FootForceReader.sole_wrenches for the elliptic cone, into ``out`` (n_feet, 6), from the
    first ``ncon`` rows of the contact fields (:class:`ArenaContacts`) and each foot's (sole
    geom, site) column of ``geoms_and_sites``: the same operations in the same order as the
    numpy version (so bit-equal)."""
    out[:] = 0.0
    force, torque = scratch[0], scratch[1]
    for k in range(geoms_and_sites.shape[1]):
        geom, site = geoms_and_sites[0, k], geoms_and_sites[1, k]
        any_contact = False
        for n in range(ncon):
            sign = (1.0 if pairs[n, 1] == geom else 0.0) - (1.0 if pairs[n, 0] == geom else 0.0)
            if sign != 0.0:
                any_contact = True
            # Force on geom2 in the world: the contact frame's rows times (normal, t1, t2).
            address = efc_address[n]
            f0, f1, f2 = efc_force[address], efc_force[address + 1], efc_force[address + 2]
            w0 = (frame[n, 0] * f0 + frame[n, 3] * f1 + frame[n, 6] * f2) * sign
            w1 = (frame[n, 1] * f0 + frame[n, 4] * f1 + frame[n, 7] * f2) * sign
            w2 = (frame[n, 2] * f0 + frame[n, 5] * f1 + frame[n, 8] * f2) * sign
            l0 = pos[n, 0] - site_xpos[site, 0]
            l1 = pos[n, 1] - site_xpos[site, 1]
            l2 = pos[n, 2] - site_xpos[site, 2]
            if n == 0:
                force[0], force[1], force[2] = w0, w1, w2
                torque[0], torque[1], torque[2] = l1 * w2 - l2 * w1, l2 * w0 - l0 * w2, l0 * w1 - l1 * w0
            else:
                force[0] += w0
                force[1] += w1
                force[2] += w2
                torque[0] += l1 * w2 - l2 * w1
                torque[1] += l2 * w0 - l0 * w2
                torque[2] += l0 * w1 - l1 * w0
        if not any_contact:
            continue
        # R_sole_in_worldᵀ · f, as the numpy version's row_times3.
        rotation = c_view(site_xmat[site], 0, (3, 3))
        row_times3_into(force, rotation, out[k, 0:3])
        row_times3_into(torque, rotation, out[k, 3:6])


class ArenaContacts:
    """Persistent views of ``data``'s contact array, valid for every step of that data.

    ``data.contact`` builds a new list and each of its fields a new array at every access
    (≈ 1.5 µs a tick for the four the wrenches need). MuJoCo writes the contacts of every step
    from the start of ``data``'s arena, so one set of strided views (``capacity`` rows; only the
    first ``data.ncon`` are the step's) serves the whole walk. The layout (stride, field offsets)
    is read from the bindings' own arrays, not assumed; :meth:`verify` checks, at the first call
    and every :data:`VERIFY_EVERY` calls, that the array has not moved, and raises if it has (a
    MuJoCo that allocates contacts elsewhere: the views would read stale memory)."""

    VERIFY_EVERY = 64

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        contacts = data.contact
        if not len(contacts):
            raise ExostabError("data: expected a state with contacts to read the contact layout from")
        fields = {name: getattr(contacts, name) for name in ("geom", "efc_address", "frame", "pos")}
        stride = fields["geom"].strides[0]
        addresses = {name: array.__array_interface__["data"][0] for name, array in fields.items()}
        self.address = addresses["geom"]
        base = min(addresses.values())
        # Rows that fit in the arena: an upper bound on ncon (only the first ncon rows are read).
        self.capacity = max(1, int(model.narena) // stride)
        raw = (ctypes.c_char * (self.capacity * stride)).from_address(base)

        def view(name: str) -> np.ndarray:
            array = fields[name]
            shape = (self.capacity, *array.shape[1:])
            return np.ndarray(shape, array.dtype, raw, addresses[name] - base, (stride, *array.strides[1:]))

        self.pairs, self.efc_address, self.frame, self.pos = (view(name) for name in fields)
        # The views point into data's memory: hold data, so that it outlives them.
        self._raw, self._data = raw, data
        self._until_check = 1  # the first call checks

    def verify(self, data: mujoco.MjData) -> None:
        """At the first call and every :data:`VERIFY_EVERY` calls after (each with contacts),
        check that ``data``'s contact array still starts where the views point."""
        self._until_check -= 1
        if self._until_check > 0:
            return
        self._until_check = self.VERIFY_EVERY
        address = data.contact.geom.__array_interface__["data"][0]
        if address != self.address:
            raise ExostabError(
                f"MuJoCo moved the contact array ({self.address:#x} -> {address:#x}): this MuJoCo "
                f"{mujoco.__version__} does not write contacts from the arena's start, which the "
                "foot-force reader's views assume"
            )
