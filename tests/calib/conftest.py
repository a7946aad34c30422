"""Shared fixtures: the CLI entry (without command modules not yet on this branch) and small studies."""
from __future__ import annotations

import importlib.util
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# Runs ``calib`` in a subprocess the way ``python -m calib`` does, skipping command modules that
# are listed in calib.cli but not present on this branch (they arrive with other branches).
CLI_SNIPPET = textwrap.dedent("""
    import importlib.util, sys
    sys.path.insert(0, {root!r})
    import calib.cli as c
    c.COMMAND_MODULES = tuple(m for m in c.COMMAND_MODULES if importlib.util.find_spec(m) is not None)
    raise SystemExit(c.main(sys.argv[1:]))
""")


def cli_command(*args) -> list[str]:
    return [sys.executable, "-c", CLI_SNIPPET.format(root=str(ROOT)), *args]


@pytest.fixture
def cli(monkeypatch, capsys):
    """Call ``calib.cli.main(argv)``; returns (exit code, stdout, stderr)."""
    import calib.cli as c

    present = tuple(m for m in c.COMMAND_MODULES if importlib.util.find_spec(m) is not None)
    monkeypatch.setattr(c, "COMMAND_MODULES", present)

    def run(*argv):
        code = c.main(list(argv))
        out = capsys.readouterr()
        return code, out.out, out.err
    return run


SYNTHETIC = ROOT / "targets" / "three_dof_synthetic.toml"


def small_study(tmp_path: Path, name="small", method="least_squares", n_trials=40, parameters=("k1", "k3"),
                settings="", use=None, extra="") -> Path:
    """A study file in ``tmp_path`` against the shipped synthetic targets."""
    bounds = {"k1": ('"3e5 N/m"', '"1.5e7 N/m"'), "k3": ('"300 N/mm"', '"30000 N/mm"'),
              "c1": ('"14.7 N*s/m"', '"1466 N*s/m"'), "c3": ('"5 N*s/m"', '"500 N*s/m"'),
              "m3": ('"4.9 kg"', '"14.7 kg"'), "friction.mag": ("0.26", "1.0")}
    params = "".join(f'\n[[parameters]]\npath = "{p}"\nbounds = [{bounds[p][0]}, {bounds[p][1]}]\n' for p in parameters)
    use_line = f"use = {list(use)!r}".replace("'", '"') if use else ""
    text = f"""[study]
name = "{name}"
seed = 5

[model]
name = "3dof"

[targets]
file = "{SYNTHETIC.as_posix()}"
{use_line}
{params}
{extra}
[optimizer]
method = "{method}"
n_trials = {n_trials}
{settings}
"""
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="session")
def postgres_base_url():
    """Base URL ``postgresql://user@127.0.0.1:PORT`` of a real PostgreSQL server: the one ``.ci/run``
    started (``$CALIB_TEST_POSTGRES``), else one started here for the session (tests/pgserver.py).
    Skipped only where the PostgreSQL binaries are absent."""
    import os

    from tests.pgserver import binaries, postgres_server

    if os.environ.get("CALIB_TEST_POSTGRES"):
        yield os.environ["CALIB_TEST_POSTGRES"]
        return
    if binaries() is None:
        pytest.skip("PostgreSQL binaries (initdb, pg_ctl) are not on this machine: the PostgreSQL tests need a server")
    with postgres_server() as server:
        yield server.base_url


@pytest.fixture
def postgres_url(postgres_base_url, request):
    """URL of a fresh database for this test on the session's PostgreSQL server."""
    import re

    from tests.pgserver import create_database

    name = "t_" + re.sub(r"[^a-z0-9_]", "_", request.node.name.lower())[:50]
    return create_database(postgres_base_url, name)


@pytest.fixture(scope="session")
def dask_scheduler():
    """Address of a dask LocalCluster for the session: 2 worker processes, one thread each, started with
    OPENBLAS_NUM_THREADS=2 in their environment (the engine must still give them one BLAS thread)."""
    import distributed    # a test dependency (pyproject [test]): CI runs these tests, never skips them

    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                       env={"OPENBLAS_NUM_THREADS": "2"})
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()
