"""The master on small FMUs whose exact answer is computed here with numpy:
Gauss-Seidel vs Jacobi coupling, step order, initialization, recording."""

import numpy as np
import pytest

import orchestration as co
from orchestration.execution.algorithms import GaussSeidel
from support.cosim_helpers import built_fmu, project_fmu, write_config

# (Gain FMI version, Filter FMI version)
VERSIONS = {"fmi2": (2, 2), "fmi3": (3, 3), "mixed": (3, 2)}


@pytest.fixture(params=list(VERSIONS))
def fmus(request):
    g, f = VERSIONS[request.param]
    return {"GAIN": built_fmu("Gain", g), "FILTER": built_fmu("Filter", f)}


def loop_config(tmp_path, fmus, algorithm, T=0.5, x0=1.0, k=-0.5, h=0.1, stop=2.0):
    return write_config(tmp_path, f"""
        connections = ["f.y -> g.u", "g.y -> f.u"]
        [simulation]
        step = {h}
        stop = {stop}
        algorithm = "{algorithm}"
        [components.g]
        fmu = "{{GAIN}}"
        parameters = {{ k = {k} }}
        [components.f]
        fmu = "{{FILTER}}"
        parameters = {{ T = {T}, x0 = {x0} }}
        """, **fmus)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_feedback_loop_matches_the_recursion_of_each_algorithm(tmp_path, fmus, algorithm):
    T, x0, k, h, n = 0.5, 1.0, -0.5, 0.1, 20
    res = co.run(loop_config(tmp_path, fmus, algorithm, T, x0, k, h, n * h), out=False)
    a = np.exp(-h / T)
    x = np.empty(n + 1)
    x[0] = x0
    for i in range(n):
        # Gauss-Seidel steps the filter (no feedthrough) first and the gain then
        # sees x[i]; Jacobi gives the filter the gain output of the previous
        # communication point, k x[i-1] (k x[0] from initialization).
        u = k * x[i] if algorithm == "gauss-seidel" else k * x[max(i - 1, 0)]
        x[i + 1] = u + (x[i] - u) * a
    assert res.status == "completed"
    np.testing.assert_allclose(res.time, h * np.arange(n + 1), rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["f.y"], x, rtol=1e-13, atol=1e-15)
    gain_in = x if algorithm == "gauss-seidel" else np.concatenate([[x0], x[:-1]])
    np.testing.assert_allclose(res["g.y"], k * gain_in, rtol=1e-13, atol=1e-15)


def test_gauss_seidel_and_jacobi_differ_by_the_one_step_coupling_delay(tmp_path, fmus):
    T, x0, k, h = 0.5, 1.0, -0.5, 0.1
    gs = co.run(loop_config(tmp_path, fmus, "gauss-seidel", T, x0, k, h, 1.0), out=False)["f.y"]
    ja = co.run(loop_config(tmp_path, fmus, "jacobi", T, x0, k, h, 1.0), out=False)["f.y"]
    a = np.exp(-h / T)
    x1 = a * x0 + (1 - a) * k * x0  # both algorithms agree on the first step
    assert gs[1] == pytest.approx(x1, rel=1e-14) and ja[1] == pytest.approx(x1, rel=1e-14)
    # second step: the filter input is k x1 (Gauss-Seidel) against k x0 (Jacobi)
    assert gs[2] - ja[2] == pytest.approx((1 - a) * k * (x1 - x0), rel=1e-12)


def chain_config(tmp_path, fmus, algorithm, interval=None):
    record = f"interval = {interval}" if interval else ""
    # listed against the signal flow: the master must find the order itself
    return write_config(tmp_path, f"""
        connections = ["g2.y -> g3.u", "g1.y -> g2.u", "f.y -> g1.u",
                       "g2.n_out -> g3.n_in", "g1.n_out -> g2.n_in",
                       "g2.b_out -> g3.b_in", "g1.b_out -> g2.b_in"]
        [simulation]
        step = 0.05
        stop = 1.0
        algorithm = "{algorithm}"
        [components.g3]
        fmu = "{{GAIN}}"
        parameters = {{ k = 5.0 }}
        [components.g2]
        fmu = "{{GAIN}}"
        parameters = {{ k = -3.0 }}
        [components.g1]
        fmu = "{{GAIN}}"
        parameters = {{ k = 2.0 }}
        start = {{ n_in = 5, b_in = true }}
        [components.f]
        fmu = "{{FILTER}}"
        parameters = {{ T = 0.2, x0 = 1.5 }}
        start = {{ u = 0.5 }}
        [record]
        {record}
        """, **fmus)


def filter_free_response(x0, u, T, h, n):
    return u + (x0 - u) * np.exp(-h * np.arange(n + 1) / T)


def test_gauss_seidel_orders_a_feedthrough_chain_by_model_structure(tmp_path, fmus):
    cfg = co.load_config(chain_config(tmp_path, fmus, "gauss-seidel"))
    assert co.check(cfg).order == ["f", "g1", "g2", "g3"]
    res = co.run(cfg, out=False)
    x = filter_free_response(1.5, 0.5, 0.2, 0.05, 20)
    # within each step the value passes the whole chain: no delay at all
    np.testing.assert_allclose(res["g3.y"], -30.0 * x, rtol=1e-13)
    np.testing.assert_allclose(res["g2.y"], -6.0 * x, rtol=1e-13)


def test_jacobi_delays_a_feedthrough_chain_one_step_per_fmu(tmp_path, fmus):
    res = co.run(chain_config(tmp_path, fmus, "jacobi"), out=False)
    x = filter_free_response(1.5, 0.5, 0.2, 0.05, 20)
    delayed = x[np.maximum(np.arange(21) - 3, 0)]  # f -> g1 -> g2 -> g3: three steps
    np.testing.assert_allclose(res["g3.y"], -30.0 * delayed, rtol=1e-13)


def test_initialization_propagates_connected_values_in_dependency_order(tmp_path, fmus):
    for algorithm in ("gauss-seidel", "jacobi"):
        res = co.run(chain_config(tmp_path, fmus, algorithm), out=False)
        first = {n: res[n][0] for n in res.names}
        # Real: x0 through three gains; Integer: +1 per gain; Boolean: negated per gain
        assert first["g3.y"] == pytest.approx(-30.0 * 1.5, rel=1e-15)
        assert (first["g1.n_out"], first["g2.n_out"], first["g3.n_out"]) == (6, 7, 8)
        assert (first["g1.b_out"], first["g2.b_out"], first["g3.b_out"]) == (0, 1, 0)
        assert first["f.y"] == 1.5
        assert set(res["g3.n_out"]) == {8}
        np.testing.assert_array_equal(res["g3.steps"], np.arange(21))


def test_recording_at_an_interval_keeps_every_nth_point(tmp_path, fmus):
    res = co.run(chain_config(tmp_path, fmus, "gauss-seidel", interval=0.15), out=False)
    x = filter_free_response(1.5, 0.5, 0.2, 0.05, 20)[::3]
    np.testing.assert_allclose(res.time, 0.15 * np.arange(7), atol=1e-12)
    np.testing.assert_allclose(res["f.y"], x, rtol=1e-13)
    np.testing.assert_array_equal(res["g1.steps"], 3 * np.arange(7))


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_signals_step_through_gain_and_filter_has_the_exact_response(tmp_path, algorithm):
    """Signals (step, unfiltered) -> Gain (feedthrough) -> Filter, with a
    linear transformation on the first connection."""
    A, d, k, T, h, n = 0.4, 0.255, 3.0, 0.3, 0.01, 100
    cfg = write_config(tmp_path, f"""
        connections = [{{ connect = "s.theta_ref -> g.u", gain = 2.0, offset = 0.1 }}, "g.y -> f.u"]
        [simulation]
        step = {h}
        stop = {n * h}
        algorithm = "{algorithm}"
        [components.s]
        fmu = "{{SIGNALS}}"
        [components.s.parameters]
        position_waveform = "step"
        position_amplitude = {A}
        position_offset = 0.0
        position_delay = {d}
        position_filter_tau = 0.0
        [components.g]
        fmu = "{{GAIN}}"
        parameters = {{ k = {k} }}
        [components.f]
        fmu = "{{FILTER}}"
        parameters = {{ T = {T} }}
        [record]
        variables = ["s.theta_ref", "g.u", "f.y"]
        """, SIGNALS=project_fmu("Signals", 3), GAIN=built_fmu("Gain", 2), FILTER=built_fmu("Filter", 3))
    res = co.run(cfg, out=False)
    t = h * np.arange(n + 1)
    theta = np.where(t >= d, A, 0.0)
    gain_out = k * (2.0 * theta + 0.1)  # the gain output consistent with theta at each point
    if algorithm == "gauss-seidel":
        u = gain_out[:-1]  # consistent at t_i: the filter holds the gain output of the step's start
    else:
        u = gain_out[np.maximum(np.arange(n) - 1, 0)]  # one step behind per feedthrough FMU
    x = np.zeros(n + 1)
    for i in range(n):
        x[i + 1] = u[i] + (x[i] - u[i]) * np.exp(-h / T)
    np.testing.assert_allclose(res["s.theta_ref"], theta, atol=1e-15)
    np.testing.assert_allclose(res["g.u"], 2.0 * theta + 0.1, rtol=1e-15)
    np.testing.assert_allclose(res["f.y"], x, rtol=1e-12, atol=1e-15)


def test_a_setting_in_a_display_unit_is_converted(tmp_path):
    cfg = write_config(tmp_path, """
        [simulation]
        step = 0.1
        stop = 0.2
        [components.f]
        fmu = "{FILTER}"
        parameters = { x0 = { value = 30.0, unit = "deg" }, T = { value = 500, unit = "ms" } }
        """, FILTER=built_fmu("Filter"))
    res = co.run(cfg, out=False)
    assert res["f.y"][0] == pytest.approx(np.pi / 6, rel=1e-15)
    assert res["f.y"][1] == pytest.approx(np.pi / 6 * np.exp(-0.1 / 0.5), rel=1e-14)


def test_feedthrough_to_an_unconnected_output_does_not_force_the_order(tmp_path):
    """g1.y -> g2.u feeds through to g2.y, which goes on to f: g2 must step
    after g1. g2.n_out -> g1.n_in feeds through only to g1.n_out, which goes
    nowhere: that edge is broken (like the plant's V -> stiffness)."""
    cfg = write_config(tmp_path, """
        connections = ["g1.y -> g2.u", "g2.y -> f.u", "g2.n_out -> g1.n_in"]
        [simulation]
        step = 0.1
        stop = 0.5
        [components.g2]
        fmu = "{GAIN}"
        [components.g1]
        fmu = "{GAIN}"
        start = { u = 1.0 }
        [components.f]
        fmu = "{FILTER}"
        """, GAIN=built_fmu("Gain"), FILTER=built_fmu("Filter"))
    assert co.check(cfg).order == ["g1", "g2", "f"]
    res = co.run(cfg, out=False)
    np.testing.assert_array_equal(res["g1.n_out"], np.full(6, 2))  # (g2.n_in = 0) + 1 + 1
    np.testing.assert_allclose(res["f.y"], 1.0 - np.exp(-res.time), rtol=1e-13)  # u = g2.y = g1.y = 1


def test_gauss_seidel_values_are_consistent_where_a_value_leaves_an_fmu_and_comes_back(tmp_path):
    """Like plant theta -> controller -> plant V: g1.n_out goes to g2 and
    g2.y comes back to g1.u. Every recorded point must satisfy all the
    algebraic relations at once; one component is set (and read) in two
    batches, all others once."""
    cfg = write_config(tmp_path, """
        connections = ["f.y -> g2.u", "g2.y -> g1.u", "g0.n_out -> g1.n_in", "g1.n_out -> g2.n_in"]
        [simulation]
        step = 0.1
        stop = 1.0
        [components.g1]
        fmu = "{GAIN}"
        parameters = { k = 3.0 }
        [components.g2]
        fmu = "{GAIN3}"
        parameters = { k = -2.0 }
        [components.g0]
        fmu = "{GAIN}"
        start = { n_in = 10 }
        [components.f]
        fmu = "{FILTER}"
        parameters = { x0 = 1.0, T = 0.4 }
        start = { u = 0.25 }
        """, GAIN=built_fmu("Gain"), GAIN3=built_fmu("Gain", 3), FILTER=built_fmu("Filter"))
    plan = co.check(cfg)
    sets = [b[1] for b in GaussSeidel().plan(plan).after if b[0] == "set"]
    assert sorted(sets) in (["g1", "g1", "g2"], ["g1", "g2", "g2"])
    res = co.run(cfg, out=False)
    x = filter_free_response(1.0, 0.25, 0.4, 0.1, 10)
    np.testing.assert_allclose(res["f.y"], x, rtol=1e-13)
    np.testing.assert_allclose(res["g2.y"], -2.0 * x, rtol=1e-13)
    np.testing.assert_allclose(res["g1.y"], -6.0 * x, rtol=1e-13)  # through g2 and back, at the same point
    np.testing.assert_array_equal(res["g2.n_out"], np.full(11, 13))  # 10 + 1 (g0) + 1 (g1) + 1 (g2)
    jac = co.run(cfg, out=False, overrides={"simulation.algorithm": "jacobi"})
    np.testing.assert_allclose(jac["g1.y"][2:], -6.0 * x[:-2], rtol=1e-13)  # two feedthrough delays
