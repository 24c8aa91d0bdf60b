"""`python -m orchestration.studies.reproduce --out results/reproduce`: runs the
report sections (SECTIONS: modules with a run(out) -> Markdown text
function: the paper, the thesis experiment, the thesis loop's envelope) and
writes REPORT.md."""
