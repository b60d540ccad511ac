"""Body-segment inertia parameters of an adult, from de Leva's adjusted Zatsiorsky-Seluyanov data.

Source: P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
Journal of Biomechanics 29(9):1223-1230, 1996, doi:10.1016/0021-9290(95)00178-6, Table 4.

Per segment and sex the table gives: the mean segment length for the reference sample (stature
1741 mm male, 1735 mm female), the segment mass as a percentage of body mass, the longitudinal
position of the centre of mass as a percentage of the segment length measured from the first
("origin", proximal) endpoint, and the radii of gyration about the sagittal, transverse and
longitudinal axes through the COM as percentages of the segment length. The values below are
Table 4's, stored as fractions; lengths are stored in [m] for the reference stature and scaled
linearly with stature by :func:`segment_properties`.

Segment definitions used (endpoint abbreviations as in the paper):

- ``head_neck``: VERT (vertex) to CERV (C7), the head+neck definition of Table 4's lower part.
  It is used instead of the VERT-MIDG (mid-gonion) head of the upper part because, together
  with the CERV-MIDH ``trunk``, it stacks end to end (the masses are the same for both
  definitions).
- ``trunk``: CERV to MIDH (mid-point of the hip joint centres), including the pelvis.
- ``upper_arm``: SJC to EJC; ``forearm``: EJC to WJC; ``hand``: WJC to MET3 (3rd metacarpale).
- ``thigh``: HJC to KJC; ``shank``: KJC to LMAL (lateral malleolus); ``foot``: HEEL to TTIP.

With one head_neck, one trunk and two of every limb segment, the male mass fractions sum to
1.0000 and the female ones to 0.9999 (rounding in the table).

Axis naming follows the paper: the sagittal radius is about the medio-lateral axis (normal to
the sagittal plane), the transverse radius about the remaining horizontal axis, the
longitudinal radius about the segment axis. The paper does not define these unambiguously;
for every segment but the hand the sagittal and transverse radii differ by less than 10 %.
"""

from __future__ import annotations

from dataclasses import dataclass

from exostab.errors import ConfigError


@dataclass(frozen=True)
class DeLevaSegment:
    """One row of de Leva (1996) Table 4, for one sex.

    proximal, distal: endpoint names (the COM is measured from ``proximal``);
    reference_length: mean segment length in [m] at the reference stature;
    mass_fraction: segment mass / body mass [-]; com_fraction: COM distance from the proximal
    endpoint / segment length [-]; radius_sagittal, radius_transverse, radius_longitudinal:
    radii of gyration about the COM / segment length [-].
    """

    name: str
    proximal: str
    distal: str
    reference_length: float
    mass_fraction: float
    com_fraction: float
    radius_sagittal: float
    radius_transverse: float
    radius_longitudinal: float


@dataclass(frozen=True)
class SegmentProperties:
    """Mass properties of one segment of a given person.

    mass: in [kg]; length: segment length in [m] (stature-scaled); com_fraction: COM distance
    from the proximal endpoint / length [-]; inertia_about_com_principal: principal moments of
    inertia about the COM in [kg·m²], ordered (sagittal, transverse, longitudinal).
    """

    mass: float
    length: float
    com_fraction: float
    inertia_about_com_principal: tuple[float, float, float]


REFERENCE_STATURE: dict[str, float] = {"male": 1.741, "female": 1.735}
"""Mean stature in [m] of de Leva's reference samples; Table 4 lengths are for these."""

SEXES = ("male", "female")

# Columns: name, proximal, distal, length [mm], mass [%], COM [%], r_sag [%], r_trans [%], r_long [%].
_TABLE_4 = {
    "male": (
        ("head_neck", "VERT", "CERV", 242.9, 6.94, 50.02, 30.3, 31.5, 26.1),
        ("trunk", "CERV", "MIDH", 603.3, 43.46, 51.38, 32.8, 30.6, 16.9),
        ("upper_arm", "SJC", "EJC", 281.7, 2.71, 57.72, 28.5, 26.9, 15.8),
        ("forearm", "EJC", "WJC", 268.9, 1.62, 45.74, 27.6, 26.5, 12.1),
        ("hand", "WJC", "MET3", 86.2, 0.61, 79.00, 62.8, 51.3, 40.1),
        ("thigh", "HJC", "KJC", 422.2, 14.16, 40.95, 32.9, 32.9, 14.9),
        ("shank", "KJC", "LMAL", 434.0, 4.33, 44.59, 25.5, 24.9, 10.3),
        ("foot", "HEEL", "TTIP", 258.1, 1.37, 44.15, 25.7, 24.5, 12.4),
    ),
    "female": (
        ("head_neck", "VERT", "CERV", 243.7, 6.68, 48.41, 27.1, 29.5, 26.1),
        ("trunk", "CERV", "MIDH", 614.8, 42.57, 49.64, 30.7, 29.2, 14.7),
        ("upper_arm", "SJC", "EJC", 275.1, 2.55, 57.54, 27.8, 26.0, 14.8),
        ("forearm", "EJC", "WJC", 264.3, 1.38, 45.59, 26.1, 25.7, 9.4),
        ("hand", "WJC", "MET3", 78.0, 0.56, 74.74, 53.1, 45.4, 33.5),
        ("thigh", "HJC", "KJC", 368.5, 14.78, 36.12, 36.9, 36.4, 16.2),
        ("shank", "KJC", "LMAL", 432.3, 4.81, 44.16, 27.1, 26.7, 9.3),
        ("foot", "HEEL", "TTIP", 228.3, 1.29, 40.14, 29.9, 27.9, 13.9),
    ),
}

DE_LEVA_TABLE_4: dict[str, dict[str, DeLevaSegment]] = {
    sex: {
        row[0]: DeLevaSegment(
            name=row[0],
            proximal=row[1],
            distal=row[2],
            reference_length=row[3] / 1000.0,
            mass_fraction=row[4] / 100.0,
            com_fraction=row[5] / 100.0,
            radius_sagittal=row[6] / 100.0,
            radius_transverse=row[7] / 100.0,
            radius_longitudinal=row[8] / 100.0,
        )
        for row in rows
    }
    for sex, rows in _TABLE_4.items()
}
"""de Leva (1996) Table 4 by sex, then segment name."""

SEGMENT_COUNT: dict[str, int] = {
    "head_neck": 1,
    "trunk": 1,
    "upper_arm": 2,
    "forearm": 2,
    "hand": 2,
    "thigh": 2,
    "shank": 2,
    "foot": 2,
}
"""How many of each segment a whole body has: the mass fractions weighted by these sum to ~1."""

MID_SHOULDER_TO_MID_HIP_LENGTH: dict[str, float] = {"male": 0.5155, "female": 0.4979}
"""Distance in [m] from the mid-point of the shoulder joint centres to MIDH at the reference
stature (Table 4, trunk defined by MIDS-MIDH); places the shoulders on the CERV-MIDH trunk."""


def _check_sex(sex: str) -> str:
    if sex not in SEXES:
        raise ConfigError(f"sex: expected 'male' or 'female', got {sex!r}")
    return sex


def segment_parameters(segment: str, sex: str = "male") -> DeLevaSegment:
    """The Table 4 row of ``segment`` for ``sex`` (fractions, reference length in [m])."""
    table = DE_LEVA_TABLE_4[_check_sex(sex)]
    if segment not in table:
        raise ConfigError(f"segment: expected one of {', '.join(table)}, got {segment!r}")
    return table[segment]


def scaled_length(reference_length: float, stature: float, sex: str = "male") -> float:
    """A Table 4 length in [m] scaled linearly from the reference stature to ``stature`` [m]."""
    return reference_length * stature / REFERENCE_STATURE[_check_sex(sex)]


def segment_properties(
    segment: str, body_mass: float, stature: float, sex: str = "male"
) -> SegmentProperties:
    """Mass, length, COM fraction and principal inertia of ``segment`` for one person.

    body_mass in [kg], stature in [m]. The segment length is Table 4's scaled linearly with
    stature; mass is the Table 4 fraction of ``body_mass``; the principal moments about the COM
    are ``mass * (radius_fraction * length)**2`` in [kg·m²], ordered (sagittal, transverse,
    longitudinal).
    """
    if not body_mass > 0:
        raise ConfigError(f"body_mass: expected a positive mass in kg, got {body_mass!r}")
    if not stature > 0:
        raise ConfigError(f"stature: expected a positive height in m, got {stature!r}")
    row = segment_parameters(segment, sex)
    length = scaled_length(row.reference_length, stature, sex)
    mass = row.mass_fraction * body_mass
    radii = (row.radius_sagittal, row.radius_transverse, row.radius_longitudinal)
    inertia = tuple(mass * (radius * length) ** 2 for radius in radii)
    return SegmentProperties(
        mass=mass,
        length=length,
        com_fraction=row.com_fraction,
        inertia_about_com_principal=(inertia[0], inertia[1], inertia[2]),
    )


def total_mass_fraction(sex: str = "male") -> float:
    """Sum of the mass fractions over a whole body (one head_neck, one trunk, limbs in pairs) [-]."""
    table = DE_LEVA_TABLE_4[_check_sex(sex)]
    return sum(count * table[name].mass_fraction for name, count in SEGMENT_COUNT.items())
