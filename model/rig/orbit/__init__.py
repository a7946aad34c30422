"""Periodic stick-slip orbits of the exact switch-law rig: the Poincare map at slip onset modulo the
drive advance (:mod:`.poincare`), limit cycles with Floquet multipliers and their classification
(:mod:`.limit_cycle`), and f_ss derivatives by the implicit function theorem (:mod:`.sensitivity`)."""
