"""benchmarks/push_variants.py's inputs: the push plan's force bound and count are checked
before any walk starts."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def benchmark():
    with pytest.MonkeyPatch.context() as patch:
        patch.syspath_prepend(str(ROOT / "benchmarks"))
        yield importlib.import_module("push_variants")


@pytest.mark.parametrize(
    ("argv", "field"), [(["--max-peak", "0"], "--max-peak"), (["--pushes", "0"], "--pushes")]
)
def test_bad_push_plan_is_refused_with_the_field_named(benchmark, argv, field, capsys):
    with pytest.raises(SystemExit):
        benchmark.main(argv)
    assert field in capsys.readouterr().err
