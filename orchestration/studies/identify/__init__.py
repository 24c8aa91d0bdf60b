"""`cosim identify`: the paper's data-driven pipeline on the physical virtual rig (or on a
rig's own logs): the stiffness experiment and its dV(S) polynomials (section 3.1), PRBS
experiments per voltage difference, least-squares Hammerstein models with an order search
and linear models of the same data (sections 3.2-3.3, Table 2), and the parameter-set file
the AVSAPlant FMU and the tuning read. README.md in this folder has the details."""
