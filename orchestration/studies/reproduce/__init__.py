"""`python -m orchestration.studies.reproduce --out results/reproduce`: runs the
report sections (SECTIONS: modules with a run(out) -> Markdown text
function; a thesis section can be appended) and writes REPORT.md."""
