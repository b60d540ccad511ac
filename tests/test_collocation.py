"""The gait NLP: structure without solving, and a coarse solve that converges (it takes ~10 s on
2 shared cores, so the tests that read it are marked slow)."""

from __future__ import annotations

import numpy as np
import pytest

from exostab.errors import ConfigError
from exostab.gait.collocation import build_gait_problem, solve_gait_problem
from exostab.gait.hybrid import relabel_coordinates
from exostab.gait.settings import GaitConstraints, Transcription, load_gait_config

COARSE = Transcription(intervals=4, print_level=0, max_iterations=300)


@pytest.fixture(scope="module")
def coarse_problem(description):
    return build_gait_problem(description, GaitConstraints(), COARSE)


@pytest.fixture(scope="module")
def coarse_result(coarse_problem):
    return solve_gait_problem(coarse_problem)


def block_size(problem, name):
    return sum(s.stop - s.start for s in problem.blocks[name])


def test_problem_structure_without_solving(coarse_problem):
    points = 2 * COARSE.intervals + 1
    assert coarse_problem.tau.size == points
    assert block_size(coarse_problem, "dynamics") == 18 * points
    assert block_size(coarse_problem, "contact_acceleration") == 6 * points
    assert block_size(coarse_problem, "outputs") == 3 * 12 * points  # positions, velocities, accelerations
    assert block_size(coarse_problem, "collocation") == 4 * 6 * COARSE.intervals  # base only
    assert block_size(coarse_problem, "periodicity") == 36
    assert block_size(coarse_problem, "impact") == 18 + 6 + 2
    assert coarse_problem.lbg.size == coarse_problem.ubg.size == coarse_problem.nlp["g"].shape[0]
    assert np.all(coarse_problem.lbx <= coarse_problem.x0) and np.all(coarse_problem.x0 <= coarse_problem.ubx)


@pytest.mark.slow  # a second NLP build (~1 s) for the other transcription
def test_trapezoidal_structure(description):
    problem = build_gait_problem(
        description, GaitConstraints(), Transcription(intervals=4, collocation="trapezoidal", print_level=0)
    )
    assert problem.tau.size == 5
    assert block_size(problem, "collocation") == 2 * 6 * 4


@pytest.mark.slow
def test_coarse_solve_converges(coarse_result):
    assert coarse_result.success, coarse_result.status
    assert coarse_result.max_violation < 1e-6
    assert coarse_result.iterations < 300
    assert coarse_result.build_time > 0 and coarse_result.solve_time > 0


@pytest.mark.slow
def test_solution_is_periodic_through_the_reset(description, coarse_result):
    gait = coarse_result.gait
    x = gait.nodes["x"]
    mirrored = relabel_coordinates(description, x[-1])
    mirrored[0] -= gait.step_length
    np.testing.assert_allclose(x[0], mirrored, atol=1e-6)


@pytest.mark.slow
def test_vertical_momentum_balances_over_a_step(description, coarse_problem, coarse_result):
    """Periodic vertical momentum: ∫ Fz dt + impact impulse = m g T (quadrature accuracy)."""
    gait = coarse_result.gait
    weights = np.zeros(coarse_problem.tau.size)
    h = gait.domains[0].step_duration / COARSE.intervals
    for i in range(COARSE.intervals):
        weights[2 * i : 2 * i + 3] += np.array([1, 4, 1]) * h / 6
    impulse = gait.nodes["impact_impulse"][0, 2]
    vertical = weights @ gait.nodes["wrench"][:, 2] + impulse
    weight = description.total_mass * description.gravity * gait.domains[0].step_duration
    assert abs(vertical - weight) < 0.02 * weight


@pytest.mark.slow
def test_gait_constraints_are_met_at_the_nodes(coarse_result):
    gait, limits = coarse_result.gait, GaitConstraints()
    wrench = gait.nodes["wrench"]
    assert np.all(wrench[:, 2] >= limits.min_normal_force - 1e-6)
    assert np.all(np.hypot(wrench[:, 0], wrench[:, 1]) <= limits.friction_coefficient * wrench[:, 2] + 1e-6)


def test_config_file_errors_name_the_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[constraints]\nstep_lenght = 0.1\n")
    with pytest.raises(ConfigError, match="constraints.step_lenght: unknown setting"):
        load_gait_config(bad)
    bad.write_text("[transcription]\ncollocation = 'euler'\n")
    with pytest.raises(ConfigError, match="transcription.collocation"):
        load_gait_config(bad)
    bad.write_text("[constraints]\nimpact_vertical_speed = [0.1, -0.8]\n")
    with pytest.raises(ConfigError, match="constraints.impact_vertical_speed"):
        load_gait_config(bad)


@pytest.mark.slow  # a second solve, after the coarse one
def test_warm_re_solve_for_a_new_step_length_is_short(coarse_problem, coarse_result):
    from exostab.gait.collocation import GaitSolver

    solver = GaitSolver(coarse_problem)
    result = solver.solve(step_length=0.13, warm=coarse_result)
    assert result.success and result.max_violation < 1e-6
    assert result.iterations < coarse_result.iterations
    assert result.gait.step_length == 0.13
    x = result.gait.nodes["x"]
    mirrored = relabel_coordinates(coarse_problem.description, x[-1])
    mirrored[0] -= 0.13
    np.testing.assert_allclose(x[0], mirrored, atol=1e-6)


def test_cache_directory_follows_the_environment(monkeypatch, tmp_path):
    from exostab.gait.collocation.derivative_cache import cache_root

    monkeypatch.setenv("EXOSTAB_CACHE_DIR", str(tmp_path / "override"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_root() == tmp_path / "override"
    monkeypatch.delenv("EXOSTAB_CACHE_DIR")
    assert cache_root() == tmp_path / "xdg" / "exostab"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_root() == tmp_path / "home" / ".cache" / "exostab"


def test_cache_key_is_the_problem_not_the_targets(description, coarse_problem):
    """The same NLP gives the same key; new step targets (NLP parameters) too, so re-solving
    for them reuses the cached derivatives; a changed constraint gives a new key."""
    from exostab.gait.collocation.derivative_cache import problem_key

    key = problem_key(coarse_problem)
    # Built anew (so the key is reproducible) and with other targets: the same key.
    assert problem_key(build_gait_problem(description, GaitConstraints(step_length=0.15), COARSE)) == key
    changed = build_gait_problem(description, GaitConstraints(friction_coefficient=0.5), COARSE)
    assert problem_key(changed) != key


def test_point_rows_and_rest_rebuild_g(coarse_problem):
    """Every row of g is either a point output (at the recorded point and row) or a row of
    g_rest, which zeroes exactly the point rows: what the structured derivatives rely on."""
    import casadi as cs

    problem = coarse_problem
    nlp = problem.nlp
    rng = np.random.default_rng(1)
    z = problem.x0 + 0.01 * rng.standard_normal(problem.x0.size)
    evaluate = cs.Function("g", [nlp["x"], nlp["p"]], [nlp["g"], problem.g_rest])
    g, rest = (np.array(value).ravel() for value in evaluate(z, problem.parameters))
    point_rows = np.zeros(g.size, dtype=bool)
    for block in problem.point_blocks:
        points = block.columns.shape[0]
        inputs = [z[block.columns[:, start : start + size]].T for start, size in _input_spans(block)]
        outputs = np.array(block.function.map(points)(*inputs)).ravel(order="F")
        np.testing.assert_allclose(g[block.g_rows], outputs[block.g_sources], rtol=1e-12, atol=1e-12)
        point_rows[block.g_rows] = True
    assert np.all(rest[point_rows] == 0.0)
    np.testing.assert_allclose(rest[~point_rows], g[~point_rows], rtol=1e-12, atol=1e-9)
    assert point_rows.sum() == sum(
        block_size(problem, name)
        for name in ("dynamics", "contact_acceleration", "friction", "cop", "yaw_moment", "swing_height")
    ) + len(problem.point_blocks)  # + the clearance row, a second use of the mid-step height


def _input_spans(block):
    start = 0
    for index in range(block.function.n_in()):
        size = block.function.size1_in(index)
        yield start, size
        start += size


@pytest.mark.slow  # the coarse solve derives (or loads) its structured derivatives first
def test_structured_derivatives_equal_casadis(coarse_problem, coarse_result):
    """The Jacobian and Hessian handed to IPOPT equal CasADi's own at a random point."""
    import casadi as cs

    from exostab.gait.collocation.derivative_cache import structured_derivatives

    problem = coarse_problem
    functions, record = structured_derivatives(problem)  # the coarse solve has cached them
    assert record.origin == "cached"
    reference = cs.nlpsol("reference", "ipopt", problem.nlp, {"print_time": False, "ipopt.print_level": 0})
    rng = np.random.default_rng(0)
    z = problem.x0 + 0.01 * rng.standard_normal(problem.x0.size)
    lam_g = rng.standard_normal(problem.lbg.size)
    ours = np.array(cs.densify(functions["jac_g"](z, problem.parameters)[1]))
    theirs = np.array(cs.densify(reference.get_function("nlp_jac_g")(z, problem.parameters)[1]))
    np.testing.assert_allclose(ours, theirs, rtol=1e-10, atol=1e-9)
    ours = np.array(cs.densify(functions["hess_lag"](z, problem.parameters, 0.7, lam_g)))
    theirs = np.array(cs.densify(reference.get_function("nlp_hess_l")(z, problem.parameters, 0.7, lam_g)))
    assert np.all(np.tril(ours, -1) == 0.0)
    np.testing.assert_allclose(ours, theirs, rtol=1e-10, atol=1e-7)


def test_cache_entries_are_reused_and_a_damaged_one_is_rebuilt(coarse_problem, tmp_path, monkeypatch):
    """The cache's bookkeeping, with a cheap stand-in for the (slow) derivation."""
    import casadi as cs

    from exostab.gait.collocation import derivative_cache

    derived = []

    def stand_in(problem, points, hessian=True):
        derived.append(len(points))
        x = cs.SX.sym("x", 2)
        return {
            "jac_g": cs.Function("nlp_jac_g", [x], [2 * x]),
            "hess_lag": cs.Function("nlp_hess_l", [x], [x]),
        }

    monkeypatch.setattr(derivative_cache, "derive_point_derivatives", lambda point: (point, point))
    monkeypatch.setattr(derivative_cache, "structured_nlp_functions", stand_in)
    monkeypatch.setenv("EXOSTAB_CACHE_DIR", str(tmp_path))
    _, record = derivative_cache.structured_derivatives(coarse_problem)
    assert record.origin == "derived" and derived == [1]
    entry = tmp_path / "gait-derivatives" / record.key
    assert sorted(path.name for path in entry.iterdir()) == ["hess_lag.casadi", "jac_g.casadi"]
    functions, record = derivative_cache.structured_derivatives(coarse_problem)
    assert record.origin == "cached" and derived == [1]
    assert float(functions["jac_g"]([1.0, 2.0])[1]) == 4.0
    (entry / "hess_lag.casadi").write_bytes(b"damaged")
    _, record = derivative_cache.structured_derivatives(coarse_problem)
    assert record.origin == "derived" and derived == [1, 1]
    _, record = derivative_cache.structured_derivatives(coarse_problem, use_cache=False)
    assert record.origin == "derived" and record.path == ""


@pytest.mark.slow  # a second solve of the coarse problem, with CasADi's own derivatives
def test_structured_and_casadi_derivatives_reach_the_same_optimum(coarse_problem, coarse_result):
    from exostab.gait.collocation import GaitSolver

    reference = GaitSolver(coarse_problem, derivatives="casadi").solve()
    assert coarse_result.gait.solver["derivatives"] == "structured"
    assert reference.success and reference.gait.solver["derivatives"] == "casadi"
    assert abs(coarse_result.cost - reference.cost) <= 1e-8 * abs(reference.cost)
    np.testing.assert_allclose(coarse_result.z, reference.z, atol=1e-6)
    assert coarse_result.max_violation < 1e-6


def test_unknown_derivatives_are_rejected(coarse_problem):
    from exostab.errors import ExostabError
    from exostab.gait.collocation import GaitSolver

    with pytest.raises(ExostabError, match="derivatives"):
        GaitSolver(coarse_problem, derivatives="finite_differences")


@pytest.mark.slow  # compiles the point derivatives' C (-O0: ~30 s on 2 cores)
def test_compiled_derivatives_equal_the_structured_ones(coarse_problem, coarse_result, tmp_path, monkeypatch):
    """The compiled Jacobian and Hessian give the SX ones' numbers, the second call loads the
    libraries from the cache, and without a C compiler the structured ones are used."""
    import casadi as cs

    from exostab.gait.collocation import derivative_cache

    problem = coarse_problem
    reference, _ = derivative_cache.structured_derivatives(problem)  # cached by the coarse solve
    cache = derivative_cache.cache_root()
    monkeypatch.setenv("EXOSTAB_CACHE_DIR", str(tmp_path))
    compiled, record = derivative_cache.compiled_derivatives(problem, flags=("-O0",))
    assert record.origin == "compiled now"
    entry = tmp_path / "gait-derivatives" / record.path.rsplit("/", 1)[-1]
    assert {path.suffix for path in entry.iterdir()} == {".so", ".json", ".casadi"}  # no C left behind
    rng = np.random.default_rng(1)
    z = problem.x0 + 0.01 * rng.standard_normal(problem.x0.size)
    lam_g = rng.standard_normal(problem.lbg.size)
    for name, arguments in (
        ("jac_g", (z, problem.parameters)),
        ("hess_lag", (z, problem.parameters, 0.7, lam_g)),
    ):
        ours = compiled[name](*arguments)
        theirs = reference[name](*arguments)
        ours, theirs = (np.array(cs.densify(v[-1] if isinstance(v, tuple) else v)) for v in (ours, theirs))
        np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-12)
    _, record = derivative_cache.compiled_derivatives(problem, flags=("-O0",))
    assert record.origin == "compiled, cached"
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setenv("EXOSTAB_CACHE_DIR", str(cache))  # where the structured ones are
    _, record = derivative_cache.compiled_derivatives(problem, flags=("-O0",))
    assert record.origin == "cached (no C compiler)"
