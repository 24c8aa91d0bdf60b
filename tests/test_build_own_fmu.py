"""cosim new-fmu / build-fmu on a model folder outside the project: the template builds
as it stands into FMI 2 and FMI 3 FMUs fmpy validates; a hook left out, an unknown unit
and a missing @common source are refused with one line naming the file; units the
model declares itself are written into the modelDescription."""
import zipfile

import pytest
from fmpy.validation import validate_fmu

from support.own_fmu import build_template, built_template_folder


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    return built_template_folder(tmp_path_factory)


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_template_builds_into_valid_fmus_with_sources_from_common(template, fmi):
    fmu = template / "fmus" / ("MyPD.fmu" if fmi == 2 else "fmi3/MyPD.fmu")
    assert validate_fmu(str(fmu)) == []
    names = zipfile.ZipFile(fmu).namelist()
    assert "sources/avsa_map.c" in names and "sources/model.c" in names  # @common/avsa_map.c


def test_a_template_again_in_the_same_folder_is_refused(template):
    from support.cosim_helpers import cosim

    again = cosim("new-fmu", template / "MyPD", cwd=template)
    assert again.returncode == 2 and "exists already" in again.stderr


def _drop_model_check(model):
    text = (model / "model.c").read_text()
    start = text.index("FmuStatus model_check")
    end = text.index("}\n", start) + 2
    (model / "model.c").write_text(text[:start] + text[end:])


def test_a_hook_left_out_fails_the_link_with_one_line_naming_it(tmp_path):
    model, built = build_template(tmp_path, edit=_drop_model_check, fmi=(2,))
    assert built.returncode != 0
    lines = built.stderr.strip().splitlines()
    assert len(lines) == 1, built.stderr
    assert f"{model}/model.toml" in lines[0] and "undefined model_check" in lines[0] and "fmu_model.h" in lines[0]
    assert not (tmp_path / "fmus" / "MyPD.fmu").exists()


def _unit(declared):
    def edit(model):
        text = (model / "model.toml").read_text().replace('unit = "V/rad"\ndisplay_unit = "V/deg"',
                                                          'unit = "V/mrad"\ndisplay_unit = "V/urad"')
        if declared:
            text += '\n[unit."V/mrad"]\nbase = { kg = 1, m = 2, s = -3, A = -1, rad = -1 }\ndisplay = { "V/urad" = 1e-3 }\n'
        (model / "model.toml").write_text(text)
    return edit


def test_an_unknown_unit_says_how_to_declare_it_in_the_model(tmp_path):
    model, built = build_template(tmp_path, edit=_unit(False))
    assert built.returncode != 0
    assert len(built.stderr.strip().splitlines()) == 1, built.stderr
    assert f"{model}/model.toml" in built.stderr and "'V/mrad' unknown" in built.stderr
    assert '[unit."V/mrad"]' in built.stderr and "unit_catalog" not in built.stderr


def test_a_unit_declared_in_the_model_is_written_with_its_base_and_display_units(tmp_path):
    model, built = build_template(tmp_path, edit=_unit(True), fmi=(3,))  # the FMI 2 file is written alike
    assert built.returncode == 0, built.stderr
    for fmu in (tmp_path / "fmus" / "fmi3" / "MyPD.fmu",):
        assert validate_fmu(str(fmu)) == []
        xml = zipfile.ZipFile(fmu).read("modelDescription.xml").decode()
        unit = xml.split('<Unit name="V/mrad">', 1)[1].split("</Unit>", 1)[0]
        assert '<BaseUnit kg="1" m="2" s="-3" A="-1" rad="-1"/>' in unit
        assert '<DisplayUnit name="V/urad" factor="0.001"/>' in unit


def test_a_missing_common_source_names_the_project_folder(tmp_path):
    def edit(model):
        text = (model / "model.toml").read_text().replace("@common/avsa_map.c", "@common/no_such.c")
        (model / "model.toml").write_text(text)

    model, built = build_template(tmp_path, edit=edit)
    assert built.returncode != 0 and len(built.stderr.strip().splitlines()) == 1, built.stderr
    assert "'@common/no_such.c' not found in the project's c_src/common/" in built.stderr
