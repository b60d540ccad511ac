"""The gait check itself: resample every domain, check its items, then the resets, the
periodicity and the initial state (:func:`check_gait`); and the nominal COP envelope."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from exostab.errors import ConfigError
from exostab.gait.check.items import (
    domain_items,
    lower_item,
    state_difference,
    upper_item,
    velocity_difference,
)
from exostab.gait.check.machine import Machine, plastic_impact
from exostab.gait.check.report import OTHER_SIDE, CheckItem, CheckTolerances, DomainSamples, GaitCheckReport
from exostab.gait.check.resampling import sample_domain
from exostab.gait.cop_envelope import CopEnvelope, cop_envelope
from exostab.gait.dynamics import qpos_from_coordinates, qvel_from_coordinates
from exostab.gait.gait_file import Gait
from exostab.gait.settings import GaitConstraints, constraints_from_dict, cop_centre_in_sole
from exostab.model.description import ExoDescription
from exostab.model.symmetry import mirror_qpos, mirror_qvel


def nominal_domain_samples(
    gait: Gait, description: ExoDescription, samples: int = 101
) -> list[DomainSamples]:
    """Each domain of ``gait`` on ``description`` sampled at ``samples`` points with its stance
    sole flat at the origin (the gait's own inverse dynamics: torques, COP, ...)."""
    machine = Machine(description)
    step = CheckTolerances().finite_difference_step
    return [sample_domain(machine, domain, np.eye(4), samples, step) for domain in gait.domains]


def nominal_cop_envelope(gait: Gait, description: ExoDescription, samples: int = 101) -> CopEnvelope:
    """The COP envelope of ``gait`` on ``description`` (each domain sampled with its stance
    sole flat at the origin; the COP in the sole frame does not depend on where)."""
    sampled = nominal_domain_samples(gait, description, samples)
    return cop_envelope(sampled, description.foot(gait.domains[0].stance).sole_half_extent_in_foot[:2])


def resolve_constraints(gait: Gait, constraints: GaitConstraints | None) -> GaitConstraints:
    if constraints is not None:
        return constraints
    if gait.constraints:
        return constraints_from_dict(gait.constraints)
    return GaitConstraints()


def optimiser_points(gait: Gait) -> tuple[int, float] | None:
    """(points per step, constraint back-off) of the collocation that made ``gait``, from its
    ``solver.transcription`` record; None when the gait does not say (e.g. a FROST import)."""
    transcription = (gait.solver or {}).get("transcription")
    if not isinstance(transcription, dict):
        return None
    try:
        intervals = int(transcription["intervals"])
        backoff = float(transcription.get("constraint_backoff", 0.0))
        collocation = transcription.get("collocation", "hermite_simpson")
    except (KeyError, TypeError, ValueError):
        return None
    points = 2 * intervals + 1 if collocation == "hermite_simpson" else intervals + 1
    return (points, backoff) if 3 <= points <= 10_000 and 0.0 <= backoff < 0.5 else None


def _mark_active(items: list[CheckItem], at_points: list[CheckItem]) -> list[CheckItem]:
    """Each inequality marked active when, at the optimiser's points, its margin is within
    0.5 % of its scale of the margin the optimiser enforced there."""
    node_margin = {(item.name, item.domain): item.margin for item in at_points}
    marked = []
    for item in items:
        key = (item.name, item.domain)
        if math.isfinite(item.enforced) and item.scale > 0 and key in node_margin:
            active = node_margin[key] <= item.enforced + 0.005 * item.scale
            item = dataclasses.replace(item, active=bool(active))
        marked.append(item)
    return marked


def check_gait(
    gait: Gait,
    description: ExoDescription,
    constraints: GaitConstraints | None = None,
    samples: int = 200,
    *,
    tolerances: CheckTolerances | None = None,
) -> GaitCheckReport:
    """Verify ``gait`` on ``description`` with MuJoCo (method and items: module docstring).

    constraints: the limits to check (default: the gait file's ``constraints`` table, which
    must then be valid :class:`GaitConstraints` fields, else the defaults); samples: τ points
    per step (≥ 3, τ = 0 and 1 included). Raises :class:`ConfigError` for a gait whose joints
    or domains do not fit the model.
    """
    if samples < 3:
        raise ConfigError(f"check: samples: expected at least 3, got {samples}")
    if tuple(gait.joint_names) != tuple(description.joint_names):
        raise ConfigError("check: the gait's joints are not the model's (names or order differ)")
    constraints = resolve_constraints(gait, constraints)
    tolerances = tolerances or CheckTolerances()
    domains = gait.domains
    symmetric = gait.hybrid_form == "symmetric_one_domain"
    for index in range(len(domains) - 1):
        if domains[index + 1].stance != OTHER_SIDE[domains[index].stance]:
            raise ConfigError(
                f"check: domain {domains[index + 1].name!r} must have the other stance foot "
                f"than {domains[index].name!r}"
            )
    if not symmetric and len(domains) > 1 and domains[0].stance == domains[-1].stance:
        raise ConfigError("check: the last domain must hand over to the first one's stance foot")

    machine = Machine(description)
    names = description.joint_names
    qpos_initial = qpos_from_coordinates(gait.initial_x)
    machine.kinematics(qpos_initial)
    transform_initial_stance = machine.transform_site_to_world(domains[0].stance)

    optimiser = optimiser_points(gait)
    backoff = optimiser[1] if optimiser else math.nan
    items: list[CheckItem] = []
    at_points: list[CheckItem] = []
    sampled: list[DomainSamples] = []
    transform_stance = transform_initial_stance
    for domain in domains:
        samples_domain = sample_domain(
            machine, domain, transform_stance, samples, tolerances.finite_difference_step
        )
        sampled.append(samples_domain)
        domain_checks = domain_items(machine, gait, domain, samples_domain, constraints, tolerances, backoff)
        if optimiser:
            # The same items at the optimiser's own points: which limits the optimum presses.
            points = sample_domain(
                machine, domain, transform_stance, optimiser[0], tolerances.finite_difference_step
            )
            at_points += domain_items(machine, gait, domain, points, constraints, tolerances, backoff)
        items += _mark_active(domain_checks, at_points)
        machine.kinematics(samples_domain.qpos[-1])
        transform_stance = machine.transform_site_to_world(OTHER_SIDE[domain.stance])

    difference, detail = state_difference(qpos_initial, sampled[0].qpos[0])
    items.append(upper_item("initial_state_qpos", difference, tolerances.state_position, "m|rad", "", detail))
    difference, detail = velocity_difference(
        qvel_from_coordinates(gait.initial_x, gait.initial_xd), sampled[0].qvel[0], names
    )
    items.append(
        upper_item("initial_state_qvel", difference, tolerances.state_velocity, "m/s|rad/s", "", detail)
    )

    step_shift = np.zeros(2)
    for index, (domain, samples_domain) in enumerate(zip(domains, sampled, strict=True)):
        closing = index == len(domains) - 1
        swing = OTHER_SIDE[domain.stance]
        impact = plastic_impact(
            machine.model, machine.data, samples_domain.qpos[-1], samples_domain.qvel[-1], machine.site[swing]
        )
        items.append(
            lower_item(
                "impact_impulse",
                impact.impulse_in_sole[2],
                tolerances.impact_impulse,
                "N·s",
                domain.name,
                "vertical impulse of the ground on the landing sole (sole frame)",
                strict=True,
            )
        )
        qpos_after, qvel_after = samples_domain.qpos[-1].copy(), impact.qvel
        label = "reset"
        if closing:
            label = "periodicity"
            if symmetric:
                qpos_after = mirror_qpos(qpos_after, description)
                qvel_after = mirror_qvel(qvel_after, description)
            machine.kinematics(qpos_after)
            new_stance = machine.transform_site_to_world(domains[0].stance)
            step_shift = transform_initial_stance[:2, 3] - new_stance[:2, 3]
            qpos_after[:2] += step_shift
        target = sampled[(index + 1) % len(domains)]
        difference, detail = state_difference(qpos_after, target.qpos[0])
        if closing:
            detail += f"; base shifted by ({step_shift[0]:.4f}, {step_shift[1]:.4f}) m"
        items.append(
            upper_item(f"{label}_qpos", difference, tolerances.state_position, "m|rad", domain.name, detail)
        )
        difference, detail = velocity_difference(qvel_after, target.qvel[0], names)
        items.append(
            upper_item(
                f"{label}_qvel", difference, tolerances.state_velocity, "m/s|rad/s", domain.name, detail
            )
        )

    foot = description.foot(domains[0].stance)
    envelope = cop_envelope(sampled, foot.sole_half_extent_in_foot[:2])
    items.append(
        upper_item(
            "cop_envelope",
            envelope.max_fraction,
            1.0,
            "-",
            "",
            "nominal COP as a fraction of the sole's half extents about its centre: "
            f"x {envelope.fraction[0]:.3f} (x in [{envelope.x_range[0] * 1e3:.1f}, "
            f"{envelope.x_range[1] * 1e3:.1f}] mm), y {envelope.fraction[1]:.3f}; "
            "the COP filter's window must contain it",
            scale=1.0,
        )
    )
    return GaitCheckReport(
        items=tuple(items),
        domains=tuple(sampled),
        constraints=constraints,
        tolerances=tolerances,
        joint_names=tuple(names),
        joint_ranges=np.array([joint.range for joint in description.joints]),
        torque_limits=np.array([joint.torque_limit for joint in description.joints]),
        velocity_limits=np.array([joint.velocity_limit for joint in description.joints]),
        cop_centre=cop_centre_in_sole(constraints, foot),
        sole_half_extent=foot.sole_half_extent_in_foot[:2].copy(),
        step_shift=step_shift,
        hybrid_form=gait.hybrid_form,
        model_matches=gait.model_hash == description.content_hash(),
    )
