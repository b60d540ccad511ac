"""The command line: model info and export."""

from __future__ import annotations

import json

import mujoco
import pytest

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


def test_experiment_hips_selection_is_checked_and_reaches_the_context(tmp_path, capsys):
    assert main(["experiment", "walking", "--hips", "knees", "--out", str(tmp_path / "w")]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("exostab: error: hips: unknown component 'knees'") and "\n" not in error
    assert not (tmp_path / "w").exists()

    from exostab.experiments.catalog import ExperimentContext

    context = ExperimentContext(description=None, out_dir=tmp_path)
    assert context.compensated == "on"
    assert ExperimentContext(description=None, out_dir=tmp_path, hips="off").compensated == "on"
    hips = ExperimentContext(description=None, out_dir=tmp_path, hips="hip_roll")
    assert hips.compensated == ("on", "hip_roll")


def test_experiment_controller_file_reaches_the_context(tmp_path, monkeypatch):
    import argparse

    from exostab.cli import experiment
    from exostab.experiments.catalog import ExperimentContext

    path = tmp_path / "c.toml"
    path.write_text('hips = "swing_reach"\nhip_roll_gain = 0.3\n')
    monkeypatch.setattr(experiment, "model_description", lambda args: None)

    def context(hips, controller=str(path)):
        args = argparse.Namespace(seed=0, quick=True, workers=1, hips=hips, controller=controller)
        return experiment._experiment_context(args, tmp_path)

    loaded = context(None)
    assert (loaded.hips, loaded.overrides) == ("swing_reach", (("hip_roll_gain", 0.3),))
    assert loaded.compensated == ("on", "swing_reach")
    assert context("off").compensated == ("on", "off")  # --hips wins; the gains still reach it
    assert context(None, controller=None).compensated == "on"
    assert ExperimentContext(
        description=None, out_dir=tmp_path, overrides=(("kp_scale", 1.0),)
    ).compensated == (
        "on",
        "off",
    )
    path.write_text('ankle = "off"\n')
    with pytest.raises(Exception, match='ankle: expected "on"'):
        context(None)
