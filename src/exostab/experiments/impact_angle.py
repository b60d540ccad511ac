"""Impact-angle analysis (paper Sec. III-A, Fig. 5).

When the swing foot strikes at a pitch angle θ instead of flat, the system pivots about the toe
(or heel) and the COM drops or rises. With the COM at horizontal distance COMx and height COMz
from the point of impact, the paper rotates that lever arm by θ,

    [Δx, Δz] = R(θ) [COMx, COMz] − [COMx, COMz],   R(θ) = [[cos θ, −sin θ], [sin θ, cos θ]],

and turns the potential-energy change into a velocity, V = sqrt(2 g (Δx + Δz)).

Δx + Δz is negative for one sign of θ (the COM must be lifted: kinetic energy is *absorbed*),
where the paper's square root is undefined. We report the signed velocity
``V = sign(s) · sqrt(2 g |s|)``, ``s = Δx + Δz``: positive = excess forward velocity gained,
negative = velocity lost. The literal formula is kept in the CSV (``v_paper``, NaN where
``s < 0``) so nothing is hidden.

Geometry from the model: COMz is the COM height in the double-support standing pose; COMx is
the distance from the toe tip to the centre of the COP area (which the gait keeps centred
under the ankle); the COP area's front and rear edges give a band.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from exostab.atomic_io import write_text_atomic
from exostab.model.description import ExoDescription
from exostab.model.standing import standing_configuration

COP_AREA_LENGTH = 0.096
"""Length in [m] of the COP area along the foot (paper Fig. 4: about 96 × 36 mm)."""


@dataclass(frozen=True)
class ImpactGeometry:
    """Lever arm of the COM about the toe. com_x, com_z and com_x_band (front, rear edge of the
    COP area) in [m]; gravity in [m/s²]."""

    com_x: float
    com_z: float
    com_x_band: tuple[float, float]
    gravity: float


def impact_geometry(description: ExoDescription) -> ImpactGeometry:
    """COMx, COMz of ``description`` (standing pose; toe tip of the sole box; COP area centred
    under the ankle)."""
    pose = standing_configuration(description)
    foot = description.feet[0]
    toe_x_in_foot = foot.sole_pos[0] + foot.sole_half_extent_in_foot[0]
    half = COP_AREA_LENGTH / 2.0
    return ImpactGeometry(
        com_x=float(toe_x_in_foot),
        com_z=float(pose.position_com_in_world[2]),
        com_x_band=(float(toe_x_in_foot - half), float(toe_x_in_foot + half)),
        gravity=description.gravity,
    )


def energy_height(theta: np.ndarray, com_x: float, com_z: float) -> np.ndarray:
    """s = Δx + Δz in [m] for impact angles ``theta`` in [rad] (paper's rotation)."""
    theta = np.asarray(theta, dtype=float)
    delta_x = com_x * (np.cos(theta) - 1.0) - com_z * np.sin(theta)
    delta_z = com_x * np.sin(theta) + com_z * (np.cos(theta) - 1.0)
    return delta_x + delta_z


def impact_velocity(theta: np.ndarray, com_x: float, com_z: float, gravity: float = 9.81) -> np.ndarray:
    """Signed COM velocity change in [m/s], ``sign(s) sqrt(2 g |s|)``, for ``theta`` in [rad]."""
    s = energy_height(theta, com_x, com_z)
    return np.sign(s) * np.sqrt(2.0 * gravity * np.abs(s))


@dataclass(frozen=True)
class ImpactAngleResult:
    """Files written by :func:`write_impact_angle_figure` and headline numbers.

    velocity_at_plus_5deg / minus_5deg: signed V in [m/s] at θ = ±5°.
    """

    png: Path
    csv: Path
    geometry: ImpactGeometry
    velocity_at_plus_5deg: float
    velocity_at_minus_5deg: float


def write_impact_angle_figure(
    description: ExoDescription, out_dir: Path, max_angle_deg: float = 10.0, samples: int = 201
) -> ImpactAngleResult:
    """Write ``impact_angle.png`` and ``impact_angle.csv`` (V over θ ∈ [−max, max] degrees)."""
    from exostab.figures import pyplot, save_figure

    plt = pyplot()

    geometry = impact_geometry(description)
    theta_deg = np.linspace(-max_angle_deg, max_angle_deg, samples)
    theta = np.deg2rad(theta_deg)
    s = energy_height(theta, geometry.com_x, geometry.com_z)
    velocity = impact_velocity(theta, geometry.com_x, geometry.com_z, geometry.gravity)
    band = [impact_velocity(theta, x, geometry.com_z, geometry.gravity) for x in geometry.com_x_band]

    handle = io.StringIO(newline="")
    writer = csv.writer(handle)
    writer.writerow(
        [
            "theta_deg",
            "delta_x_plus_delta_z_m",
            "v_signed_m_per_s",
            "v_paper_m_per_s",
            "v_cop_front_m_per_s",
            "v_cop_rear_m_per_s",
        ]
    )
    for row in zip(theta_deg, s, velocity, band[0], band[1], strict=True):
        paper = np.sqrt(2.0 * geometry.gravity * row[1]) if row[1] >= 0 else float("nan")
        writer.writerow(
            [
                f"{row[0]:.4f}",
                f"{row[1]:.6e}",
                f"{row[2]:.6f}",
                f"{paper:.6f}",
                f"{row[3]:.6f}",
                f"{row[4]:.6f}",
            ]
        )

    csv_path = write_text_atomic(out_dir / "impact_angle.csv", handle.getvalue())

    figure, axis = plt.subplots(figsize=(6.4, 4.0))
    axis.fill_between(
        theta_deg, band[0], band[1], color="tab:blue", alpha=0.2, label="COM over front/rear edge of COP area"
    )
    axis.plot(
        theta_deg,
        velocity,
        color="tab:blue",
        label=f"COMx = {geometry.com_x:.3f} m, COMz = {geometry.com_z:.3f} m",
    )
    axis.axhline(0.0, color="0.5", lw=0.8)
    axis.axvline(0.0, color="0.5", lw=0.8)
    axis.set_xlabel("impact angle θ [deg]")
    axis.set_ylabel("COM velocity change V [m/s]\n(+ gained, − lost)")
    axis.set_title("Effect of impact angle on COM velocity (paper Sec. III-A)")
    axis.legend(loc="upper right", fontsize=8)
    axis.grid(alpha=0.3)
    png_path = save_figure(figure, out_dir / "impact_angle.png", dpi=150)

    five = np.deg2rad(5.0)
    return ImpactAngleResult(
        png=png_path,
        csv=csv_path,
        geometry=geometry,
        velocity_at_plus_5deg=float(impact_velocity(five, geometry.com_x, geometry.com_z, geometry.gravity)),
        velocity_at_minus_5deg=float(
            impact_velocity(-five, geometry.com_x, geometry.com_z, geometry.gravity)
        ),
    )
