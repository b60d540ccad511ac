"""Impact-angle relation (paper Sec. III-A)."""

from __future__ import annotations

import csv
import json

import numpy as np

from exostab.cli.main import main
from exostab.experiments.impact_angle import energy_height, impact_velocity


def test_zero_angle_gives_zero_velocity():
    assert impact_velocity(0.0, 0.2, 0.8) == 0.0


def test_matches_the_paper_formula_where_it_is_defined():
    theta = np.deg2rad(np.linspace(-10, 10, 41))
    s = energy_height(theta, 0.2, 0.8)
    defined = s >= 0
    np.testing.assert_allclose(impact_velocity(theta, 0.2, 0.8)[defined], np.sqrt(2 * 9.81 * s[defined]))
    assert np.all(impact_velocity(theta, 0.2, 0.8)[~defined] < 0)


def test_small_angle_slope():
    # s ≈ (COMx − COMz) θ for small θ: a first-order check of the rotation written out.
    theta = 1e-6
    assert abs(energy_height(theta, 0.2, 0.8) - (0.2 - 0.8) * theta) < 1e-12


def test_cli_writes_png_and_csv(tmp_path, capsys):
    assert main(["figure", "impact-angle", "--out", str(tmp_path), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (tmp_path / "impact_angle.png").stat().st_size > 10_000
    rows = list(csv.DictReader((tmp_path / "impact_angle.csv").open()))
    assert len(rows) == 201 and float(rows[0]["theta_deg"]) == -10.0
    assert 0.7 < payload["com_z"] < 0.9
    assert payload["v_plus_5deg"] < 0 < payload["v_minus_5deg"]
