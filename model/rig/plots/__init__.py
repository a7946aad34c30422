"""Figures of the rig model (matplotlib, PNG), apart from the physics: mode shapes (:mod:`.modes`),
simulated runs (:mod:`.sim`)."""
