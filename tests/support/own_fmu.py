"""The controller template of `cosim new-fmu`, written and built into a test's folder
(outside the project), and variants of it with one line changed."""
from support.cosim_helpers import cosim


def build_template(folder, name="MyPD", edit=None):
    """Write the template to folder/name, apply edit(model_dir) if given, build it into
    folder/fmus. Returns (model_dir, the finished build-fmu process)."""
    made = cosim("new-fmu", folder / name, cwd=folder)
    assert made.returncode == 0, made.stderr
    if edit is not None:
        edit(folder / name)
    built = cosim("build-fmu", folder / name, "--out", folder / "fmus", "--build-dir", folder / "build", cwd=folder)
    return folder / name, built
