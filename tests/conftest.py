"""Test-wide settings: property tests draw the same examples on every run (CI must not be flaky)."""
from hypothesis import settings

settings.register_profile("project", derandomize=True, print_blob=True)
settings.load_profile("project")
