"""A corpus of bad user files against every command that reads one (issue 13, parts 3 and 4).

Every file is generated here, in tmp_path: empty, binary, NUL bytes, larger than the read limit
(sparse), nested beyond the limit (shallow enough for the parser and deep enough to crash it),
wrong types, missing fields, NaN, negative and out-of-bounds values, YAML tags and alias bombs.
Each (file, command) pair must exit with code 2, print exactly one line on stderr and no
traceback, and leave nothing in the output directory. The commands run in process
(``exostab.cli.main.main``); they fail while loading, before any simulation or solve.
"""

from __future__ import annotations

import functools
import json
import os
import tempfile
from pathlib import Path

import pytest
import yaml

from exostab.cli.main import build_parser, main
from exostab.experiments.catalog import EXPERIMENTS
from exostab.gait.library import default_gait_path
from exostab.user_files import MAX_DEPTH, MAX_FILE_BYTES

MODEL_TOML = (
    Path(__file__).resolve().parents[1] / "src" / "exostab" / "model" / "data" / "atalante_loaded.toml"
).read_text()
GAIT = json.loads(default_gait_path().read_text())

# --------------------------------------------------------------------------- the corpus

BINARY = bytes(range(256)) * 16
HUGE = object()  # a sparse file one byte over the read limit


def _json_nested(depth: int) -> str:
    return "[" * depth + "]" * depth


def _gait(**changes) -> str:
    document = json.loads(json.dumps(GAIT))
    for dotted, value in changes.items():
        *path, key = dotted.split("__")
        table = document
        for part in path:
            table = table[int(part)] if isinstance(table, list) else table[part]
        if value is KeyError:
            del table[key]
        else:
            table[key] = value
    return json.dumps(document)


def _model(old: str, new: str) -> str:
    assert old in MODEL_TOML, old
    return MODEL_TOML.replace(old, new, 1)


TORSO_INERTIA = "inertia_diag = [8.0012, 8.2603, 0.55024]"

GENERIC = {
    "empty": "",
    "binary": BINARY,
    "nul_bytes": "name = \x00\x00\n",
    "huge": HUGE,
}

JSON_FILES = {
    **GENERIC,
    "not_json": "{format: exostab-gait",
    "deep_parseable": _json_nested(MAX_DEPTH + 5),
    "deep_recursion": _json_nested(2_000),
    "a_list": "[1, 2, 3]",
}

TOML_FILES = {
    **GENERIC,
    "not_toml": "[model\nname =",
    "deep_parseable": "a = " + _json_nested(MAX_DEPTH + 5),
    "deep_recursion": "a = " + _json_nested(2_000),
}

YAML_FILES = {
    **GENERIC,
    "not_yaml": "coeff_jt: [1, 2\nstep_dur: :",
    "deep_parseable": _json_nested(MAX_DEPTH + 5),
    "deep_recursion": _json_nested(1_100),  # PyYAML's composer recursed past Python's limit
    "python_tag": "!!python/object/apply:os.system ['touch pwned']\n",
    "python_name_tag": "coeff_jt: !!python/name:os.system\n",
    "alias_bomb": "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
    + "".join(f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 10)}]\n" for i in range(8)),
    "a_scalar": "42\n",
    "recursive_alias": "coeff_jt: &a [1.0, *a]\n",
}

GAIT_FILES = {
    **JSON_FILES,
    "nodes_not_numeric": _gait(nodes__tau=["a", "b"]),
    "nodes_wrong_shape": _gait(nodes__x=[[0.0] * 3]),
    "nodes_unknown": _gait(nodes__secret=[1.0]),
    "constraints_a_list": _gait(constraints=[1, 2]),
    "constraints_bad_value": _gait(constraints__step_duration=-1.0),
    "solver_a_string": _gait(solver="fast"),
    "step_duration_zero": _gait(domains__0__step_duration=0),
    "step_duration_nan": _gait(domains__0__step_duration=float("nan")),
    "step_duration_huge": _gait(domains__0__step_duration=1e12),
    "step_duration_string": _gait(domains__0__step_duration="1.0"),
    "degree_a_float": _gait(domains__0__bezier_degree=7.0),
    "joint_row_missing": _gait(domains__0__joints__LeftFrontalHipJoint=KeyError),
    "initial_state_missing": _gait(initial_state=KeyError),
    "initial_x_infinite_int": _gait(initial_state__x=[10**400] + [0.0] * 17),
    "domains_an_object": _gait(domains={"0": 1}),
    "format_version_string": _gait(format_version="1"),
    "model_name_a_list": _gait(model__name=[1]),
    "step_width_negative": _gait(step_width=-0.2),
    "two_domains_one_stance": _gait(hybrid__form="two_domain", domains=GAIT["domains"] * 2),
}

MODEL_FILES = {
    **TOML_FILES,
    "body_a_number": "body = 5\n[model]\nname = 'x'\n",
    "model_a_string": 'model = "x"\nbody = []\nfoot = []\n',
    "zero_inertia": _model(TORSO_INERTIA, "inertia_diag = [0.0, 0.0, 0.0]"),
    "triangle_inequality": _model(TORSO_INERTIA, "inertia_diag = [1.0, 1.0, 3.0]"),
    "negative_mass": _model("mass = 51.1774", "mass = -51.1774"),
    "nan_mass": _model("mass = 51.1774", "mass = nan"),
    "huge_mass": _model("mass = 51.1774", "mass = 1e30"),
    "tiny_mass": _model("mass = 51.1774", "mass = 1e-12"),
    "tiny_sole": _model("sole_half_size = [0.0049535,", "sole_half_size = [1e-300,"),
    "mass_a_string": _model("mass = 51.1774", 'mass = "heavy"'),
    "no_pelvis_imu": _model('name = "pelvis_imu"', 'name = "chest_imu"'),
    "tibia_imu_elsewhere": _model('body = "LeftSagittalKneeLink"', 'body = "torso"'),
    "joint_renamed": _model('name = "LeftHenkeAnkleJoint"', 'name = "LeftWristJoint"'),
    "kp_infinite": _model("kp = 41000.0", "kp = inf"),
    "foot_missing": MODEL_TOML[: MODEL_TOML.index("[[foot]]")],
    "joint_a_number": _model('joint = { name = "LeftFrontalHipJoint"', 'joint = 3\nx = { name = "a"'),
}

# An empty profile or optimiser config is valid (no overrides), so they are not in these corpora.
PROFILE_FILES = {
    **{name: content for name, content in TOML_FILES.items() if name != "empty"},
    "delay_1e12_ticks": "[delay]\nenabled = true\ncontrol_delay_ticks_range = [1_000_000_000_000, 1e12]\n",
    "delay_a_string": '[delay]\ncontrol_delay_ticks_range = "one"\n',
    "terrain_1e6_m": "[terrain]\nenabled = true\nlength = 1e6\n",
    "terrain_tiny_tiles": "[terrain]\nenabled = true\nlength = 1000.0\ntile_size = 0.01\n",
    "terrain_width_zero": "[terrain]\nenabled = true\nwidth = 0.0\n",
    "terrain_wide_tiny_tiles": "[terrain]\nenabled = true\nwidth = 500.0\ntile_size = 0.05\n",
    "noise_nan": "[sensors]\nencoder_noise = nan\n",
    "friction_negative": "[contact]\nfriction_range = [-1.0, 1.0]\n",
    "effect_a_number": "delay = 5\n",
    "unknown_table": "[gravity]\nvalue = 1\n",
    "base_unknown": 'base = "moon"\n',
}

CONFIG_FILES = {
    **{name: content for name, content in TOML_FILES.items() if name != "empty"},
    "step_duration_zero": "[constraints]\nstep_duration = 0.0\n",
    "step_duration_negative": "[constraints]\nstep_duration = -1.0\n",
    "step_duration_nan": "[constraints]\nstep_duration = nan\n",
    "step_width_a_string": '[constraints]\nstep_width = "wide"\n',
    "constraints_a_list": "constraints = [1, 2]\n",
    "max_iterations_huge": "[transcription]\nmax_iterations = 1000000000000\n",
    "clearance_inverted": "[constraints]\nclearance_min = 0.2\nclearance_max = 0.1\n",
    "unknown_table": "[solver]\nx = 1\n",
}

CONTROLLER_FILES = {
    **{name: content for name, content in TOML_FILES.items() if name != "empty"},
    "unknown_field": "placement_gian = 0.1\n",
    "a_component_as_a_switch": "foot_placement = true\n",
    "gain_a_string": 'placement_gain = "small"\n',
    "gain_negative": "placement_gain = -0.1\n",
    "gain_nan": "hip_roll_gain = nan\n",
    "pair_of_three": "placement_max_offset = [0.0, 0.08, 1.0]\n",
    "velocity_unknown": 'com_velocity = "gps"\n',
    "hips_unknown": 'hips = "jetpack"\n',
    "hips_without_its_calibration": 'hips = "forward_lean"\n',
    "iterations_a_float": "ik_max_iterations = 2.5\n",
}

SPEC_HEAD = 'name = "t"\nhorizon_steps = 2\n[[variants]]\nname = "on"\ncomponents = "on"\n'
SPEC_FILES = {
    **TOML_FILES,
    "seeds_2_63": "seeds = 9223372036854775807\n" + SPEC_HEAD,
    "seeds_zero": "seeds = 0\n" + SPEC_HEAD,
    "seeds_a_float": "seeds = 2.0\n" + SPEC_HEAD,
    "variants_missing": 'name = "t"\nseeds = 1\nhorizon_steps = 2\n',
    "variants_a_number": 'name = "t"\nseeds = 1\nhorizon_steps = 2\nvariants = 5\n',
    "sample_nan": "seeds = 1\n" + SPEC_HEAD + "[sample]\npush_peak_force = nan\n",
    "sample_huge": "seeds = 1\n" + SPEC_HEAD + "[sample]\npush_peak_force = [0.0, 1e9]\n",
    "model_binary_file": 'seeds = 1\nmodel = "binary.toml"\n' + SPEC_HEAD,
    "gait_binary_file": 'seeds = 1\ngait = "binary.json"\n' + SPEC_HEAD,
    "profile_binary_file": 'seeds = 1\nprofile = "binary.toml"\n' + SPEC_HEAD,
}


@functools.cache
def _frost_document() -> str:
    from exostab.gait.frost import frost_document
    from exostab.gait.gait_file import parse_gait
    from exostab.model.description import load_description

    description = load_description("atalante_loaded")
    return json.dumps(frost_document(parse_gait(GAIT, description.joint_names), description))


def _frost(**changes) -> str:
    """The shipped gait as FROST YAML, with ``changes`` (KeyError: remove the key)."""
    document = json.loads(_frost_document())
    for key, value in changes.items():
        if value is KeyError:
            del document[key]
        else:
            document[key] = value
    return yaml.safe_dump(document)


GOOD_FROST = _frost()

FROST_FILES = {
    **YAML_FILES,
    "binary_tag": "step_dur: !!binary aGVsbG8=\n",
    "coefficients_strings": _frost(coeff_jt=["a"] * 96),
    "step_dur_zero": _frost(step_dur=0.0),
    "step_dur_nan": _frost(step_dur=float("nan")),
    "ffPos_missing": _frost(ffPos=KeyError),
    "ffPos_not_a_quaternion": _frost(ffPos=[0.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0]),
    "step_dur_a_day": _frost(step_dur=86400.0),
    "coefficients_huge": _frost(coeff_jt=[1e200] * 96),
    "joint_speed_huge": _frost(startingVel=[1e9] * 12),
}


def _manifest(**changes) -> str:
    from exostab.campaign.rollout import BASE_COLUMNS

    document = {
        "name": "t",
        "spec_hash": "0" * 64,
        "rollouts": 1,
        "horizon_steps": 1,
        "variants": ["on"],
        "parameters": [],
        "columns": dict(BASE_COLUMNS),
        "spec": {"variants": [{"name": "on", "components": "on"}]},
    }
    for key, value in changes.items():
        if value is KeyError:
            del document[key]
        else:
            document[key] = value
    return json.dumps(document)


MANIFEST_FILES = {
    **JSON_FILES,
    "columns_bad_type": _manifest(columns={"index": "complex128"}),
    "columns_missing": _manifest(columns=KeyError),
    "variants_missing": _manifest(variants=KeyError),
    "variants_a_string": _manifest(variants="on"),
    "rollouts_negative": _manifest(rollouts=-1),
    "spec_without_variants": _manifest(spec={}),
    "corrupt_part": _manifest(),  # with a part file that is not Parquet (see the test)
}


def _npz(**arrays) -> bytes:
    """An .npz archive of ``arrays`` (a walk log has time (T,) and qpos (T, nq) and meta_*)."""
    import io

    import numpy as np

    stream = io.BytesIO()
    np.savez(stream, **{key: np.asarray(value) for key, value in arrays.items()})
    return stream.getvalue()


def _log(**changes) -> bytes:
    import numpy as np

    arrays = {"time": np.arange(3) * 0.001, "qpos": np.zeros((3, 19)), "meta_seed": np.array(0)}
    arrays.update(changes)
    return _npz(**{key: value for key, value in arrays.items() if value is not KeyError})


LOG_FILES = {
    **GENERIC,
    "a_zip_of_text": b"PK\x03\x04" + BINARY,
    "no_qpos": _log(qpos=KeyError),
    "time_nan": _log(time=[0.0, float("nan"), 0.002]),
    "time_backwards": _log(time=[0.002, 0.001, 0.0]),
    "qpos_inf": _log(qpos=[[float("inf")] * 19] * 3),
    "qpos_wrong_width": _log(qpos=[[0.0] * 5] * 3),
    "qpos_one_dimensional": _log(qpos=[0.0] * 3),
    "meta_seed_text": _log(meta_seed="zero"),
    "meta_seed_huge": _log(meta_seed=2**62),
    "meta_mass_negative": _log(meta_user_mass=-65.8),
    "meta_model_a_number": _log(meta_model=3),
    "object_array": b"",  # written by the test: an object array (a pickle inside)
}


# --------------------------------------------------------------------------- the commands

# Each command reads the bad file as {file}; {out} is an output directory (or a file in it) that
# must not exist afterwards.
COMMANDS = {
    "gait": [
        ["gait", "check", "{file}", "--plot", "{out}"],
        ["gait", "export-frost", "{file}", "--out", "{out}/gait.yaml"],
        ["gait", "optimize", "--warm-start", "{file}", "--out", "{out}/gait.json"],
        ["gait", "library", "--warm-start", "{file}", "--out", "{out}"],
        ["walk", "--gait", "{file}", "--log", "{out}/log.npz", "--video", "{out}/walk.mp4"],
        ["compare", "--gait", "{file}", "--out", "{out}"],
    ],
    "model": [
        ["model", "info", "--model", "{file}"],
        ["model", "export", "--format", "mjcf", "--model", "{file}", "{out}/model.xml"],
        ["model", "crosscheck", "--model", "{file}"],
        ["gait", "check", "default", "--model", "{file}", "--plot", "{out}"],
        ["gait", "optimize", "--model", "{file}", "--out", "{out}/gait.json"],
        ["gait", "import-frost", "{frost}", "--model", "{file}", "--out", "{out}/gait.json"],
        ["gait", "export-frost", "default", "--model", "{file}", "--out", "{out}/gait.yaml"],
        ["walk", "--model", "{file}", "--log", "{out}/log.npz"],
        ["compare", "--model", "{file}", "--out", "{out}"],
        *(["experiment", name, "--model", "{file}", "--out", "{out}"] for name in EXPERIMENTS),
        ["reproduce", "--model", "{file}", "--out", "{out}"],
        ["figure", "impact-angle", "--model", "{file}", "--out", "{out}"],
    ],
    "profile": [
        ["walk", "--profile", "{file}", "--log", "{out}/log.npz"],
        ["compare", "--profile", "{file}", "--out", "{out}"],
    ],
    "config": [
        ["gait", "optimize", "--config", "{file}", "--out", "{out}/gait.json"],
        ["gait", "library", "--config", "{file}", "--out", "{out}"],
    ],
    "controller": [
        ["walk", "--controller", "{file}", "--log", "{out}/log.npz", "--video", "{out}/walk.mp4"],
        ["compare", "--controller", "{file}", "--out", "{out}"],
        ["experiment", "walking", "--controller", "{file}", "--out", "{out}"],
    ],
    "spec": [["campaign", "run", "{file}", "--out", "{out}"]],
    "frost": [["gait", "import-frost", "{file}", "--out", "{out}/gait.json"]],
    "manifest": [["campaign", "report", "{dir}", "--out", "{out}"]],
    "log": [["replay", "{file}", "--video", "{out}/replay.mp4"]],
}

CORPUS = {
    "gait": (GAIT_FILES, ".json"),
    "model": (MODEL_FILES, ".toml"),
    "profile": (PROFILE_FILES, ".toml"),
    "config": (CONFIG_FILES, ".toml"),
    "controller": (CONTROLLER_FILES, ".toml"),
    "spec": (SPEC_FILES, ".toml"),
    "frost": (FROST_FILES, ".yaml"),
    "manifest": (MANIFEST_FILES, ".json"),
    "log": (LOG_FILES, ".npz"),
}

EVERY_COMMAND = {"binary", "no_pelvis_imu", "step_duration_zero"}
"""The files run against every command of their kind in the default run; the other files run
against the first command of their kind (the commands of a kind share its loader), and against
every command in the slow run."""


def _cases():
    for kind, (files, _) in CORPUS.items():
        for index, argv in enumerate(COMMANDS[kind]):
            for name in files:
                label = f"{kind}-{name}-{'_'.join(a for a in argv if not a.startswith(('{', '-')))}"
                marks = () if index == 0 or name in EVERY_COMMAND else (pytest.mark.slow,)
                yield pytest.param(kind, name, argv, id=label, marks=marks)


def _write(path: Path, content) -> Path:
    if content is HUGE:
        with path.open("wb") as stream:
            stream.truncate(MAX_FILE_BYTES + 1)
    elif isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return path


@functools.cache
def _parser():
    return build_parser()


@pytest.fixture
def run_cli(capsys, monkeypatch):
    """main(argv) → (exit code, stderr lines); a traceback fails the test by propagating. The
    parser is built once for the module (≈ 20 ms a build; parse_args does not change it)."""
    import exostab.cli.main

    monkeypatch.setattr(exostab.cli.main, "build_parser", _parser)

    def run(argv: list[str]) -> tuple[int, list[str]]:
        capsys.readouterr()
        code = main(argv)
        return code, capsys.readouterr().err.splitlines()

    return run


def _assert_one_line_error(code: int, lines: list[str]) -> None:
    assert code == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith("exostab: error: ")
    assert "Traceback" not in lines[0]


@pytest.mark.parametrize(("kind", "name", "argv"), list(_cases()))
def test_a_bad_file_is_one_line_exit_2_and_writes_nothing(kind, name, argv, tmp_path, run_cli):
    files, suffix = CORPUS[kind]
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    if kind == "spec":  # files the specs refer to (relative to the spec)
        _write(inputs / "binary.toml", BINARY)
        _write(inputs / "binary.json", BINARY)
    frost = inputs / "good_frost.yaml"
    if "{frost}" in argv:
        _write(frost, GOOD_FROST)
    if kind == "manifest":
        folder = inputs / "results"
        folder.mkdir()
        path = _write(folder / "campaign.json", files[name])
        if name == "corrupt_part":
            (folder / "parts").mkdir()
            _write(folder / "parts" / "part-000000.parquet", b"PAR1" + BINARY + b"PAR1")
    elif kind == "log" and name == "object_array":
        import numpy as np

        path = inputs / "object_array.npz"
        np.savez(path, time=np.arange(3) * 0.001, qpos=np.array([{"x": 1}, None, 3], dtype=object))
    else:
        path = _write(inputs / f"{name}{suffix}", files[name])
    out = tmp_path / "out"
    fields = {"file": str(path), "out": str(out), "dir": str(path.parent), "frost": str(frost)}
    code, lines = run_cli([part.format(**fields) for part in argv])
    _assert_one_line_error(code, lines)
    assert not out.exists(), sorted(out.rglob("*"))
    assert not (inputs / "pwned").exists() and not Path("pwned").exists()


def test_the_error_names_the_field_and_what_was_expected(tmp_path, run_cli):
    cases = {
        (MODEL_FILES["zero_inertia"], "model"): "body[0].inertia_diag: expected positive numbers",
        (MODEL_FILES["triangle_inequality"], "model"): "body[0].inertia_diag: expected each moment at most",
        (MODEL_FILES["no_pelvis_imu"], "model"): "imu: missing 'pelvis_imu'",
        (
            PROFILE_FILES["delay_1e12_ticks"],
            "profile",
        ): "delay.control_delay_ticks_range: expected values in [0, 1000]",
        (PROFILE_FILES["terrain_1e6_m"], "profile"): "terrain.length: expected values in [0, 1000]",
        (
            CONFIG_FILES["step_duration_zero"],
            "config",
        ): "constraints.step_duration: expected a positive number",
        (SPEC_FILES["seeds_2_63"], "spec"): "seeds: expected an integer in 1..10000000",
        (GAIT_FILES["nodes_not_numeric"], "gait"): "nodes.tau[0]: expected a finite number",
        (GAIT_FILES["constraints_a_list"], "gait"): "constraints: expected an object",
        (BINARY, "gait"): "not a UTF-8 text file (byte 0x80 at offset 128)",
    }
    for index, ((content, kind), expected) in enumerate(cases.items()):
        path = _write(tmp_path / f"{index}{CORPUS[kind][1]}", content)
        argv = [part.format(file=path, out=tmp_path / "out", frost="-") for part in COMMANDS[kind][0]]
        code, lines = run_cli(argv)
        _assert_one_line_error(code, lines)
        assert expected in lines[0], (kind, lines[0])


def test_a_user_string_with_line_breaks_stays_on_one_line(tmp_path, run_cli):
    path = _write(tmp_path / "profile.toml", '"two\\nlines" = 1\n')
    code, lines = run_cli(["walk", "--profile", str(path)])
    _assert_one_line_error(code, lines)
    assert "two\\nlines" in lines[0]


# --------------------------------------------------------------------------- output paths


def _writer_commands(out: str) -> list[list[str]]:
    """Every command that writes, with ``out`` as its output directory or file."""
    return [
        ["model", "export", "--format", "urdf", out],
        ["gait", "check", "default", "--plot", out],
        ["gait", "optimize", "--out", out],
        ["gait", "library", "--out", out],
        ["gait", "import-frost", "{frost}", "--out", out],
        ["gait", "export-frost", "default", "--out", out],
        ["walk", "--log", out],
        ["walk", "--video", out],
        ["compare", "--out", out],
        ["experiment", "hanging-leg", "--out", out],
        ["reproduce", "--out", out],
        ["campaign", "run", "{spec}", "--out", out],
        ["campaign", "report", "{results}", "--out", out],
        ["figure", "impact-angle", "--out", out],
    ]


@pytest.fixture
def no_long_work(monkeypatch):
    """Make every long computation fail the test: output checks must come before them."""

    def forbidden(*args, **kwargs):
        raise AssertionError("long work started before the output path was checked")

    import exostab.experiments.catalog as catalog
    import exostab.experiments.walking as walking
    import exostab.gait.check as check
    import exostab.gait.collocation as collocation
    import exostab.gait.frost as frost
    import exostab.gait.tailoring as tailoring
    import exostab.sim.walker as walker

    monkeypatch.setattr(collocation, "optimize_gait", forbidden)
    monkeypatch.setattr(check, "check_gait", forbidden)
    monkeypatch.setattr(walker, "simulate_walk", forbidden)
    # walking.py binds simulate_walk by name: patched there too, and restored after the test (a
    # first import under the patch alone kept the forbidden function for the worker's later tests).
    monkeypatch.setattr(walking, "simulate_walk", forbidden)
    monkeypatch.setattr(catalog, "run_experiment", forbidden)
    monkeypatch.setattr(frost, "load_frost_yaml", forbidden)
    monkeypatch.setattr(tailoring, "solve_library", forbidden)


def _results_dir(tmp_path: Path) -> Path:
    results = tmp_path / "results"
    results.mkdir()
    (results / "campaign.json").write_text(_manifest())
    return results


def test_a_valid_manifest_without_rows_reports(tmp_path, run_cli):
    """The corpus' manifest baseline is valid: each bad manifest fails for its own defect."""
    code, lines = run_cli(["campaign", "report", str(_results_dir(tmp_path)), "--out", str(tmp_path / "r")])
    assert (code, lines) == (0, [])
    assert sorted(path.name for path in (tmp_path / "r").iterdir()) == ["summary.json", "summary.md"]


def _unwritable_dir(tmp_path: Path) -> Path:
    if os.geteuid() != 0:
        folder = tmp_path / "read_only"
        folder.mkdir()
        folder.chmod(0o500)
        return folder
    # Root ignores permission bits; /sys refuses new files to everyone.
    try:
        with tempfile.TemporaryFile(dir="/sys"):
            pass
    except PermissionError:
        return Path("/sys")
    pytest.skip("no unwritable directory for root here")


@pytest.mark.parametrize("where", ["an_existing_file", "under_a_file", "unwritable"])
def test_a_bad_output_path_is_refused_before_any_work(where, tmp_path, run_cli, no_long_work):
    blocker = tmp_path / "blocker.txt"
    blocker.write_text("keep me\n")
    target = {
        "an_existing_file": blocker,
        "under_a_file": blocker / "sub" / "out",
        "unwritable": _unwritable_dir(tmp_path) / "exostab_out",
    }[where]
    spec = _write(tmp_path / "spec.toml", "seeds = 1\n" + SPEC_HEAD)
    fields = {
        "frost": str(tmp_path / "missing.yaml"),
        "spec": str(spec),
        "results": str(_results_dir(tmp_path)),
    }
    for argv in _writer_commands(str(target)):
        if (
            where == "an_existing_file"
            and argv[0] in ("model", "gait", "walk")
            and argv[1] not in ("check", "library")
        ):
            continue  # commands writing one file may replace an existing file
        code, lines = run_cli([part.format(**fields) for part in argv])
        assert (code, len(lines)) == (2, 1), (argv, lines)
        assert str(target) in lines[0], (argv, lines)
        assert blocker.read_text() == "keep me\n"
    assert not target.exists() or target == blocker


def test_a_directory_is_refused_as_an_output_file(tmp_path, run_cli, no_long_work):
    folder = tmp_path / "folder"
    folder.mkdir()
    for argv in (
        ["gait", "optimize", "--out", str(folder)],
        ["model", "export", "--format", "mjcf", str(folder)],
    ):
        code, lines = run_cli(argv)
        _assert_one_line_error(code, lines)
        assert "is a directory" in lines[0]
    assert list(folder.iterdir()) == []


def test_the_baselines_of_the_mutated_files_are_valid(tmp_path):
    """Each mutated file differs from a valid one by its defect alone."""
    from exostab.campaign.spec import load_campaign_spec
    from exostab.gait.frost import parse_frost_yaml
    from exostab.gait.gait_file import parse_gait
    from exostab.model.description import load_description

    model = load_description(_write(tmp_path / "model.toml", MODEL_TOML))
    assert parse_gait(json.loads(_gait()), model.joint_names).domains[0].step_duration > 0
    assert parse_frost_yaml(GOOD_FROST, model).domains[0].step_duration > 0
    assert load_campaign_spec(_write(tmp_path / "spec.toml", "seeds = 1\n" + SPEC_HEAD)).rollouts == 1


@pytest.mark.slow
def test_the_installed_command_prints_one_line_and_exits_2(tmp_path):
    """The same through a real process (interpreter start-up ≈ 2 s, hence slow)."""
    import subprocess
    import sys

    path = _write(tmp_path / "binary.json", BINARY)
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "exostab.cli.main",
            "gait",
            "check",
            str(path),
            "--plot",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")},
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        f"exostab: error: {path}: not a UTF-8 text file (byte 0x80 at offset 128)"
    ]
    assert not (tmp_path / "out").exists()
