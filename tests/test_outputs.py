"""Result files are atomic, failures leave nothing behind, and the bounds and layout checks
of the loaders (issue 13, parts 3 and 5)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from exostab.atomic_io import AtomicPath, save_figure_atomic, write_text_atomic
from exostab.cli.main import main
from exostab.errors import ConfigError, OutputError


def _files(folder: Path) -> list[str]:
    return sorted(str(path.relative_to(folder)) for path in folder.rglob("*")) if folder.exists() else []


def _fail_replace(monkeypatch) -> None:
    def replace(source, target):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("exostab.atomic_io.os.replace", replace)


# --------------------------------------------------------------------------- atomic writes


def test_atomic_path_commits_on_success_and_keeps_the_suffix(tmp_path):
    target = tmp_path / "sub" / "walk.mp4"
    with AtomicPath(target) as temporary:
        assert temporary.parent == target.parent and temporary.name.endswith(".part.mp4")
        assert not target.exists()
        temporary.write_bytes(b"frames")
    assert target.read_bytes() == b"frames"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
    assert _files(tmp_path) == ["sub", "sub/walk.mp4"]


def test_atomic_path_discards_on_an_exception(tmp_path):
    target = tmp_path / "walk.mp4"
    target.write_bytes(b"previous")
    with pytest.raises(RuntimeError), AtomicPath(target) as temporary:
        temporary.write_bytes(b"half a video")
        raise RuntimeError("encoder died")
    assert target.read_bytes() == b"previous"
    assert _files(tmp_path) == ["walk.mp4"]


def test_a_failed_rename_is_a_one_line_output_error_and_leaves_no_temporary(tmp_path, monkeypatch):
    _fail_replace(monkeypatch)
    with pytest.raises(OutputError, match="summary.json: cannot write .No space left on device."):
        write_text_atomic(tmp_path / "summary.json", "{}")
    assert _files(tmp_path) == []


def test_figures_are_saved_atomically(tmp_path, monkeypatch):
    from exostab.figures import pyplot, save_figure

    plt = pyplot()
    figure, axis = plt.subplots()
    axis.plot([0, 1], [0, 1])
    path = save_figure_atomic(figure, tmp_path / "a.png", dpi=20)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    _fail_replace(monkeypatch)
    with pytest.raises(OutputError):
        save_figure(figure, tmp_path / "b.png", dpi=20)
    assert _files(tmp_path) == ["a.png"]


def test_impact_angle_writes_its_csv_and_png_atomically(tmp_path, monkeypatch, capsys):
    _fail_replace(monkeypatch)
    out = tmp_path / "impact"
    assert main(["figure", "impact-angle", "--out", str(out)]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 1
    assert [name for name in _files(out) if not name.startswith(".")] == []
    assert _files(out) == []  # no temporary either


def test_a_discarded_video_leaves_nothing(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    import mujoco

    from exostab.sim.video import VideoRecorder

    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><freejoint/><geom size='0.1'/></body></worldbody></mujoco>"
    )
    data = mujoco.MjData(model)
    recorder = VideoRecorder(tmp_path / "walk.mp4", width=64, height=64)
    try:
        recorder(model, data)
    except Exception as error:  # no offscreen OpenGL here
        pytest.skip(f"no headless rendering: {error}")
    assert len(_files(tmp_path)) == 1  # the temporary, hidden
    recorder.discard()
    assert _files(tmp_path) == []
    kept = VideoRecorder(tmp_path / "kept.mp4", width=64, height=64)
    for _ in range(3):
        kept(model, data)
        data.time += 0.1
    assert kept.close() == tmp_path / "kept.mp4"
    assert _files(tmp_path) == ["kept.mp4"]


# --------------------------------------------------------------------------- campaigns

SPEC = """name = "t"
seeds = 1
horizon_steps = 1
profile = "ideal"
[[variants]]
name = "on"
components = "on"
"""


@pytest.mark.parametrize("existing", [False, True])
def test_a_campaign_that_fails_before_its_first_row_leaves_nothing(existing, tmp_path, monkeypatch):
    pytest.importorskip("pyarrow")
    from exostab.campaign import runner
    from exostab.campaign.spec import load_campaign_spec

    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(SPEC)
    spec = load_campaign_spec(spec_path)

    def explode(*args, **kwargs):
        raise MemoryError("out of memory building the work list")

    monkeypatch.setattr(runner, "iterate_rows", explode)
    out = tmp_path / "results" / "run"
    if existing:
        out.mkdir(parents=True)
    with pytest.raises(MemoryError):
        runner.run_campaign(spec, out)
    assert _files(out) == []  # no campaign.json, no .lock, no parts/
    assert out.exists() == existing
    assert (tmp_path / "results").exists() == existing


def test_campaign_seed_and_rollout_limits(tmp_path):
    from exostab.campaign.spec import MAX_SEEDS, load_campaign_spec

    path = tmp_path / "spec.toml"
    path.write_text(SPEC.replace("seeds = 1", f"seeds = {MAX_SEEDS}"))
    assert load_campaign_spec(path).rollouts == MAX_SEEDS
    path.write_text(SPEC.replace("seeds = 1", f"seeds = {MAX_SEEDS + 1}"))
    with pytest.raises(ConfigError, match="^seeds: expected an integer in 1..10000000"):
        load_campaign_spec(path)
    two_variants = SPEC + '[[variants]]\nname = "off"\ncomponents = "off"\n'
    path.write_text(two_variants.replace("seeds = 1", f"seeds = {MAX_SEEDS}"))
    with pytest.raises(ConfigError, match="seeds × variants ≤ 10000000"):
        load_campaign_spec(path)


# --------------------------------------------------------------------------- bounds and layout


def test_delay_and_terrain_bounds_are_inclusive(tmp_path):
    from exostab.sim.reality_gap import load_reality_gap

    path = tmp_path / "gap.toml"
    path.write_text("[delay]\ncontrol_delay_ticks_range = [0, 1000]\n[terrain]\nlength = 1000.0\n")
    gap = load_reality_gap(path)
    assert gap.delay.control_delay_ticks_range == (0, 1000) and gap.terrain.length == 1000.0
    for table in ("[delay]\ncontrol_delay_ticks_range = [0, 1001]", "[terrain]\nlength = 1000.5"):
        path.write_text(table + "\n")
        with pytest.raises(ConfigError, match="expected values in"):
            load_reality_gap(path)


def _model_with_torso_inertia(tmp_path: Path, moments: str) -> Path:
    from importlib import resources

    text = resources.files("exostab.model").joinpath("data", "atalante_loaded.toml").read_text()
    path = tmp_path / "model.toml"
    path.write_text(text.replace("inertia_diag = [8.0012, 8.2603, 0.55024]", f"inertia_diag = {moments}", 1))
    return path


def test_principal_inertias_must_form_a_triangle(tmp_path):
    from exostab.model.description import load_description

    # A thin rod meets the inequality with equality: accepted.
    assert load_description(
        _model_with_torso_inertia(tmp_path, "[1.0, 1.0, 2.0]")
    ).root.inertial.inertia_diag == (
        1.0,
        1.0,
        2.0,
    )
    with pytest.raises(ConfigError, match=r"^body\[0\]\.inertia_diag: expected each moment at most"):
        load_description(_model_with_torso_inertia(tmp_path, "[1.0, 1.0, 2.01]"))


def test_the_required_layout_covers_what_the_controller_reads():
    from exostab.control.fault_monitor import USED_IMUS
    from exostab.control.leg_kinematics import IK_JOINTS
    from exostab.model.description import LEG_JOINTS, REQUIRED_IMUS

    assert set(USED_IMUS) <= set(REQUIRED_IMUS)
    assert set(IK_JOINTS) <= set(LEG_JOINTS)


def test_model_info_json_has_joint_ranges_torque_limits_and_gains(capsys):
    assert main(["model", "info", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    limits = payload["joint_limits"]
    assert sorted(limits) == sorted(payload["joints"]) and len(limits) == 12
    # Numbers of data/atalante_loaded.toml (AMBER limits.yaml).
    assert limits["LeftFrontalHipJoint"] == {
        "range": [-0.2, 0.3],
        "torque_limit": 350.0,
        "kp": 41000.0,
        "kd": 500.0,
        "velocity_limit": 6.0,
    }
    assert limits["RightSagittalKneeJoint"]["range"] == [0.0, 1.9]
    assert limits["RightHenkeAnkleJoint"]["kp"] == 2500.0
