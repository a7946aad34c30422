"""The sim-to-real gap diagnosis (issue 10): where the gap lies, which unmodelled effect causes it, how
far it shrinks. Front door: :func:`calib.gap.diagnose.diagnose` (``calib diagnose``)."""
