"""String and Binary connections (same type at both ends) on the hand-written
test FMUs of tests/fixture_fmus/typed/: TypesProbe3 (FMI 3: label = "step k",
blob = {k, 0xAB, 0}, text_out = text_in, blob_out = blob_in) and TermProbe2
(FMI 2: label = "k=<k>", text_out = text_in). The values expected at point k
are written from those definitions. The refusals (type mismatch, gain,
offset, convert, delay) are in test_master_types.py with the other check cases."""

import pytest

import orchestration as co
from support.cosim_helpers import cosim, text_links_config, typed_fmu, write_config


@pytest.fixture(scope="module")
def fmus():
    return {"TYPES": typed_fmu("TypesProbe3"), "TERM": typed_fmu("TermProbe2")}


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_strings_and_binaries_pass_every_point(tmp_path, fmus, algorithm):
    """FMI 3 String -> FMI 2 String -> FMI 3 String, FMI 2 String -> FMI 3
    String and FMI 3 Binary -> Binary: each input gets its source's value of
    the same point (the start point included), so at point k
    t.text_out = b.text_out = "step k", b.blob_out = {k, 0xAB, 0} and
    a.text_out = "k=k"."""
    cfg = text_links_config(tmp_path, fmus, algorithm)
    r = cosim("check", cfg)
    assert r.returncode == 0, r.stderr
    assert "a.blob -> b.blob_in (Binary: passed after the numeric values of each point)" in r.stdout
    res = co.run(cfg, out=tmp_path / "out")
    assert res.status == "completed"
    ks = range(5)
    assert res["a.counter"].tolist() == list(ks)
    assert res["t.text_out"] == [f"step {k}" for k in ks]
    assert res["b.text_out"] == [f"step {k}" for k in ks]
    assert res["b.blob_out"] == [bytes([k, 0xAB, 0]) for k in ks]
    assert res["a.text_out"] == [f"k={k}" for k in ks]
    rows = (tmp_path / "out" / "results.csv").read_text().splitlines()[2:]
    assert rows[3].endswith('"step 3","step 3",03ab00,"k=3"')


def test_unconnected_binary_input_is_empty(tmp_path, fmus):
    cfg = write_config(tmp_path, """
        [simulation]
        stop = 0.1
        step = 0.1
        [components.b]
        fmu = "{TYPES}"
        [record]
        variables = ["b.blob_out"]
        """, **fmus)
    assert co.run(cfg, out=False)["b.blob_out"] == [b"", b""]


def test_text_connections_survive_the_ssp_round_trip(tmp_path, fmus):
    """An SSP connection has no type: the export writes the String/Binary
    connections beside the others and the imported system passes them too."""
    from orchestration.config.schema import load_config
    from orchestration.run import run_config
    from orchestration.ssp import load_system
    from orchestration.ssp.export import export_ssp

    cfg = write_config(tmp_path, """
        connections = ["a.label -> b.text_in", "a.blob -> b.blob_in"]
        [simulation]
        stop = 0.2
        step = 0.1
        [components.a]
        fmu = "{TYPES}"
        [components.b]
        fmu = "{TYPES}"
        [record]
        variables = ["b.text_out", "b.blob_out"]
        """, **fmus)
    export_ssp(load_config(cfg), tmp_path / "s.ssp")
    res = run_config(load_system(tmp_path / "s.ssp"), out=False)
    ks = range(3)  # stop 0.2 s, step 0.1 s: the SSP's experiment
    assert len(res.time) == 3
    assert res["b.text_out"] == [f"step {k}" for k in ks]
    assert res["b.blob_out"] == [bytes([k, 0xAB, 0]) for k in ks]
