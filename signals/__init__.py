"""Signal analysis on plain arrays (SI): stick-slip cycles, spectra, band-pass, peaks.

The ground floor of the project: it imports only numpy, scipy and :mod:`core`, and both the physics
(:mod:`model`) and the calibration layer (:mod:`calib`) use it, so a simulated run and a measured
dataset are analysed by the same code.
"""
