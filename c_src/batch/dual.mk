# `make reproduce` also runs position and stiffness control on the physical virtual rig:
# cosim identify (stiffness estimate, motors, loops), cosim tune --dual-loop, scenarios
# rig_5_1..5 with the DualLoopController beside GAHAM and LS on the same rig, report in
# results/reproduce/dual/DUAL-REPORT.md.
.PHONY: reproduce-dual
reproduce: reproduce-dual
reproduce-dual: fmus
	$(PY) -m orchestration.studies.identify.dual --out results/reproduce/dual
