"""From a solved decision vector to a :class:`~exostab.gait.gait_file.Gait`."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import numpy as np

from exostab.gait.collocation.initial_guess import fit_rows
from exostab.gait.collocation.problem import GaitProblem
from exostab.gait.gait_file import Gait, GaitDomain
from exostab.gait.settings import GaitConstraints, constraints_record


def gait_from_solution(
    problem: GaitProblem,
    values: dict[str, np.ndarray],
    solver: dict[str, Any],
    provenance: dict[str, Any],
    targets: GaitConstraints,
) -> Gait:
    description, transcription = problem.description, problem.transcription
    domains, node_tau, node_domain, node_x, node_xd, node_u, node_lam = [], [], [], [], [], [], []
    node_xdd = []
    impulses, post_impact = [], []
    for d, domain in enumerate(problem.system.domains):
        X = values[f"{domain.name}/X"]
        domains.append(
            GaitDomain(
                name=domain.name,
                stance=domain.stance,
                step_duration=targets.step_duration,
                joint_coefficients=values[f"{domain.name}/ALPHA"],
                base_coefficients=fit_rows(problem.tau, X[:6, :], transcription.bezier_degree),
            )
        )
        node_tau.append(problem.tau)
        node_domain.append(np.full(problem.tau.size, d))
        node_x.append(X.T)
        node_xd.append(values[f"{domain.name}/XD"].T)
        node_xdd.append(values[f"{domain.name}/XDD"].T)
        node_u.append(values[f"{domain.name}/U"].T)
        node_lam.append(values[f"{domain.name}/LAMBDA"].T)
        impulses.append(values[f"{domain.name}/IMPULSE"].ravel())
        post_impact.append(values[f"{domain.name}/XD_PLUS"].ravel())
    first = problem.system.domains[0].name
    return Gait(
        model_name=description.name,
        model_hash=description.content_hash(),
        joint_names=description.joint_names,
        hybrid_form=transcription.hybrid_form,
        domains=tuple(domains),
        initial_x=values[f"{first}/X"][:, 0].copy(),
        initial_xd=values[f"{first}/XD"][:, 0].copy(),
        step_length=targets.step_length,
        step_width=targets.step_width,
        constraints=constraints_record(targets),
        solver={**solver, "transcription": asdict(transcription)},
        provenance=provenance,
        nodes={
            "tau": np.concatenate(node_tau),
            "domain": np.concatenate(node_domain),
            "x": np.concatenate(node_x),
            "xd": np.concatenate(node_xd),
            "xdd": np.concatenate(node_xdd),
            "torque": np.concatenate(node_u),
            "wrench": np.concatenate(node_lam),
            "impact_impulse": np.array(impulses),
            "xd_post_impact": np.array(post_impact),
        },
    )
