"""A throwaway PostgreSQL server for tests and benchmarks: ``initdb`` + ``pg_ctl`` in a temporary folder,
listening on 127.0.0.1 at a free port, run as an unprivileged user (PostgreSQL refuses root: as root
the server runs as ``nobody`` through ``runuser``).

    with postgres_server() as server:          # None where the binaries are absent
        url = server.create_database("calib")  # postgresql://calib@127.0.0.1:PORT/calib

Also a command line for ``.ci/run``: ``python -m tests.pgserver start DIR`` prints the server's base
URL and leaves it running; ``python -m tests.pgserver stop DIR`` stops it.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

SEARCH = ("/usr/lib/postgresql/17/bin", "/usr/lib/postgresql/16/bin", "/usr/lib/postgresql/15/bin")
USER = "calib"   # the database superuser initdb creates (trust authentication on 127.0.0.1 only)


def binaries() -> Path | None:
    """Folder holding initdb and pg_ctl, or None."""
    found = shutil.which("pg_ctl")
    for folder in ([str(Path(found).resolve().parent)] if found else []) + list(SEARCH):
        if (Path(folder) / "initdb").exists() and (Path(folder) / "pg_ctl").exists():
            return Path(folder)
    return None


def create_database(base_url: str, name: str) -> str:
    """Create database ``name`` on the server at ``base_url`` (``postgresql://user@host:port``),
    dropped first if it exists; its URL."""
    import psycopg   # the driver of the postgres extra

    with psycopg.connect(f"{base_url}/postgres", autocommit=True) as conn:
        conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
        conn.execute(f'CREATE DATABASE "{name}"')
    return f"{base_url}/{name}"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _as_server_user(cmd: list[str]) -> list[str]:
    return ["runuser", "-u", "nobody", "--", *cmd] if os.geteuid() == 0 else cmd


@dataclass
class Server:
    folder: Path
    port: int
    bin: Path

    @property
    def base_url(self) -> str:
        return f"postgresql://{USER}@127.0.0.1:{self.port}"

    def create_database(self, name: str) -> str:
        """Create database ``name`` (dropped first if it exists); its URL."""
        return create_database(self.base_url, name)

    def stop(self) -> None:
        subprocess.run(_as_server_user([str(self.bin / "pg_ctl"), "-D", str(self.folder / "data"), "-m", "immediate",
                                        "-w", "stop"]), capture_output=True)

    def start_again(self) -> None:
        """Start the stopped server again, as it was (same port and options)."""
        subprocess.run(_as_server_user([str(self.bin / "pg_ctl"), "-D", str(self.folder / "data"), "-o",
                                        _options(self.folder, self.port), "-l", str(self.folder / "log"), "-w", "-t",
                                        "60", "start"]), check=True, capture_output=True, cwd=self.folder)


def _options(folder: Path, port: int) -> str:
    return f"-c listen_addresses=127.0.0.1 -p {port} -k {folder} -c fsync=off -c max_connections=200"


def start(folder: Path) -> Server:
    """initdb and start a server in ``folder`` (made, then given to the server user)."""
    bin_ = binaries()
    if bin_ is None:
        raise FileNotFoundError("PostgreSQL binaries (initdb, pg_ctl) not found")
    folder.mkdir(parents=True, exist_ok=True)
    if os.geteuid() == 0:
        shutil.chown(folder, "nobody", "nogroup")
        os.chmod(folder, 0o700)
    data = folder / "data"
    subprocess.run(_as_server_user([str(bin_ / "initdb"), "-D", str(data), "-U", USER, "--auth=trust", "-E", "UTF8",
                                    "--no-sync"]), check=True, capture_output=True, cwd=folder)
    port = _free_port()
    options = _options(folder, port)
    subprocess.run(_as_server_user([str(bin_ / "pg_ctl"), "-D", str(data), "-o", options, "-l", str(folder / "log"),
                                    "-w", "-t", "60", "start"]), check=True, capture_output=True, cwd=folder)
    (folder / "port").write_text(str(port))
    return Server(folder, port, bin_)


@contextlib.contextmanager
def postgres_server():
    """A running server for the block (None where the binaries are absent); removed afterwards."""
    if binaries() is None:
        yield None
        return
    folder = Path(tempfile.mkdtemp(prefix="calib-pg-"))
    os.chmod(folder, 0o755)   # the server user must reach its folder inside
    server = start(folder / "pg")
    try:
        yield server
    finally:
        server.stop()
        shutil.rmtree(folder, ignore_errors=True)


def _main(argv) -> int:
    action, folder = argv[0], Path(argv[1])
    if action == "start":
        if binaries() is None:
            print("tests.pgserver: PostgreSQL binaries (initdb, pg_ctl) not found", file=sys.stderr)
            return 1
        server = start(folder)
        for _ in range(50):   # pg_ctl -w returns when the server accepts connections; be sure
            try:
                socket.create_connection(("127.0.0.1", server.port), timeout=1).close()
                break
            except OSError:
                time.sleep(0.1)
        print(server.base_url)
        return 0
    if action == "stop":
        port = int((folder / "port").read_text())
        Server(folder, port, binaries()).stop()
        return 0
    raise SystemExit(f"usage: python -m tests.pgserver start|stop DIR, got {argv}")


if __name__ == "__main__":
    raise SystemExit(_main(sys.argv[1:]))
