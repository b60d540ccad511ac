"""benchmarks/push_variants.py's inputs: the push plan's force bound and count are checked
before any walk starts."""

from __future__ import annotations

import pytest

BENCHMARK = "push_variants"
"""benchmarks/push_variants.py, imported by the ``benchmark`` fixture (conftest.py)."""


@pytest.mark.parametrize(
    ("argv", "field"), [(["--max-peak", "0"], "--max-peak"), (["--pushes", "0"], "--pushes")]
)
def test_bad_push_plan_is_refused_with_the_field_named(benchmark, argv, field, capsys):
    with pytest.raises(SystemExit):
        benchmark.main(argv)
    assert field in capsys.readouterr().err
