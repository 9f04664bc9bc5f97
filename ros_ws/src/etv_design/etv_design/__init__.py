"""LMI design library: PDC and NUIO synthesis with certificates, baselines' designs, the paper's
numbers.

Modules:

* ``cli``: etv-design: T-S model, PDC and NUIO synthesis by LMIs, and the gains file.
* ``lmi``: LMI plumbing shared by every design: certificate checks, the SDP solve, formatting.
* ``nuio_design``: NUIO synthesis, Theorems 3 and 4: E from (39), N_i, G_i, L_i, K_i from
  (31)-(32),
* ``paper_gains``: The paper's published gains K_TS,1..4, X1 (35) and X2 (36), evaluated on its own
  model.
* ``pdc_design``: PDC state-feedback synthesis, Theorem 2: LMIs (26)-(27) with X > 0, M_i = K_i X.
* ``pid_design``: Industry baseline: PID with limp-home and friction feedforward and anti-windup.
* ``switched_design``: Switched-system baseline: two linear models from (9), a UIO and a state
  feedback per mode.
* ``synthesis``: The loop's gains in one call: T-S model, PDC (Theorem 2) and NUIO (Theorems 3-4).
"""

__all__ = [
    "cli",
    "lmi",
    "nuio_design",
    "paper_gains",
    "pdc_design",
    "pid_design",
    "switched_design",
    "synthesis",
]

from etv_core.cli_exit import lazy_main

# the console scripts (pyproject.toml, setup.py): each imports its module when it runs
main = lazy_main("etv_design.cli:main")
