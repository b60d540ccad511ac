"""The command line: model info and export."""

from __future__ import annotations

import json

import mujoco

from exostab.cli.main import main


def test_model_info_json(capsys):
    assert main(["model", "info", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert payload["nv"] == 18 and payload["nu"] == 12
    assert abs(payload["total_mass"] - 133.4942) < 1e-9
    assert len(payload["load_cells"]) == 8


def test_export_mjcf_opens_in_mujoco(tmp_path):
    path = tmp_path / "exo.xml"
    assert main(["model", "export", "--format", "mjcf", str(path)]) == 0
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.nu == 12


def test_export_urdf(tmp_path):
    path = tmp_path / "exo.urdf"
    assert main(["model", "export", "--format", "urdf", str(path)]) == 0
    assert "<robot" in path.read_text() and not (tmp_path / "exo.urdf.part").exists()


def test_unknown_model_is_a_one_line_error(tmp_path, capsys):
    path = tmp_path / "exo.xml"
    assert main(["model", "export", "--format", "mjcf", "--model", "nope", str(path)]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("exostab: error: model:") and "\n" not in error
    assert not path.exists()


def test_crosscheck_json(capsys):
    assert main(["model", "crosscheck", "--seeds", "2", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert payload["passed"] and payload["worst"] < 1e-9
