# `make reproduce` also runs the data-driven pipeline on the physical virtual rig:
# identification, retuning on the identified models, scenarios 5.1-5.5 (GAHAM vs LS),
# report in results/reproduce/rig/RIG-REPORT.md.
.PHONY: reproduce-rig
reproduce: reproduce-rig
reproduce-rig: fmus
	$(PY) -m orchestration.studies.identify.rig --out results/reproduce/rig
