"""What the tests share: driving one FMU (fmu_harness), configs and test FMUs for
the master's tests (cosim_helpers), and independent implementations of the
sources' equations the models are checked against (avsa_reference, pid_reference)."""
