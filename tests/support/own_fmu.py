"""The controller template of `cosim new-fmu`, written and built into a test's folder
(outside the project), and variants of it with one line changed."""
from support.cosim_helpers import cosim


def build_template(folder, name="MyPD", edit=None, fmi=(2, 3)):
    """Write the template to folder/name, apply edit(model_dir) if given, build it into
    folder/fmus (FMI versions fmi). Returns (model_dir, the finished build-fmu process)."""
    made = cosim("new-fmu", folder / name, cwd=folder)
    assert made.returncode == 0, made.stderr
    if edit is not None:
        edit(folder / name)
    built = cosim("build-fmu", folder / name, "--out", folder / "fmus", "--build-dir", folder / "build",
                  "--fmi", *fmi, cwd=folder)
    return folder / name, built


_built = {}


def built_template_folder(tmp_path_factory):
    """A folder with the template built into fmus/, made once per session (tests only read it)."""
    if "folder" not in _built:
        folder = tmp_path_factory.mktemp("own")
        _, built = build_template(folder)
        assert built.returncode == 0, built.stderr
        _built["folder"] = folder
    return _built["folder"]
