"""Rig measurements: dataset format, importers, processing of thesis chapter 4, virtual sensors."""
