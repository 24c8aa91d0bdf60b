"""Studies of the sources around the master: genetic tuning of the gain sets
(tuning), the reproduction report (reproduce), the plant's poles (avsa_poles)
and the stiffness fits (stiffness_fit)."""
