"""``exostab experiment`` and ``exostab reproduce``: the catalogue, the report, bad input."""

import json

import pytest

from exostab.cli.main import main
from exostab.experiments.catalog import EXPERIMENTS, MATCH, NO_MATCH, PARTIAL


def test_catalogue_covers_the_paper_in_order():
    assert list(EXPERIMENTS) == [
        "impact-angle",
        "hanging-leg",
        "balance-pose",
        "push",
        "tilting-platform",
        "walking",
        "hardware-comparison",
        "imperfections",
        "held-out",
        "lateral-push",
    ]
    # Beyond the paper (and long): not part of reproduce.
    assert [name for name, entry in EXPERIMENTS.items() if not entry.in_reproduce] == [
        "held-out",
        "lateral-push",
    ]


@pytest.mark.parametrize(
    "names",
    [
        pytest.param(["impact-angle"], id="impact-angle"),
        # The tilting platform simulates a 4 s platform cycle per mode even in --quick.
        pytest.param(["impact-angle", "tilting-platform"], id="two", marks=pytest.mark.slow),
    ],
)
def test_reproduce_writes_a_self_contained_report(tmp_path, capsys, names):
    out = tmp_path / "report"
    command = ["reproduce", "--quick", "--only", ",".join(names), "--out", str(out), "--json"]
    assert main(command) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(payload["verdicts"]) == set(names)
    assert all(v in (MATCH, PARTIAL, NO_MATCH) for v in payload["verdicts"].values())
    markdown = (out / "report.md").read_text()
    # Every figure is referenced by a relative path that exists next to the report.
    for experiment in payload["experiments"]:
        assert experiment["claim"] in markdown and experiment["result"] in markdown
        for figure in experiment["figures"]:
            relative = figure.split(str(out) + "/")[1]
            assert f"]({relative})" in markdown
            assert (out / relative).stat().st_size > 10_000
    saved = json.loads((out / "report.json").read_text())
    assert [e["name"] for e in saved["experiments"]] == names


def test_unknown_experiment_is_a_one_line_error(tmp_path, capsys):
    assert main(["reproduce", "--only", "impact-angle,nope", "--out", str(tmp_path / "r")]) == 2
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0 and "--only" in error and "nope" in error
    assert not (tmp_path / "r").exists()


@pytest.mark.slow  # the push test on the stand, even --quick: ~1 min
@pytest.mark.parametrize("name", ["push"])
def test_experiment_command_prints_json_last(tmp_path, capsys, name):
    assert main(["experiment", name, "--quick", "--out", str(tmp_path), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert payload["name"] == name and len(payload["figures"]) == 2
    summaries = payload["metrics"]["summaries"]
    assert {(s["mode"], s["direction"]) for s in summaries} == {
        (mode, direction) for mode in ("pd", "cop_filter") for direction in ("forward", "backward")
    }
