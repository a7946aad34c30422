"""The stored study: its file and parsing, run/resume/join, the recorder that stores, storage, trials, leases, storage faults, list/status/export/compare of stored studies, parameter sets."""
