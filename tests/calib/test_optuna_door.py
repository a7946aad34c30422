"""Optuna's private names stay behind one door (calib/common/optuna_private.py): the installed Optuna still
has every one of them (else the failure names what changed), and no other file of the project names
an underscore attribute or module of Optuna."""
from __future__ import annotations

import ast
from pathlib import Path

import optuna

from calib.common import optuna_private

ROOT = Path(__file__).resolve().parents[2]
DOOR = ROOT / "calib" / "common" / "optuna_private.py"
FOLDERS = ("core", "signals", "model", "calib", "bench", "tests", "tools")


def test_the_installed_optuna_has_what_the_door_relies_on():
    missing = optuna_private.check()
    assert not missing, (f"Optuna {optuna.__version__} lacks what calib/common/optuna_private.py relies on: "
                         + "; ".join(missing) + ". Adapt that module (and the version range in pyproject.toml).")


def _private(names) -> set[str]:
    return {n for n in names if n.startswith("_") and not n.startswith("__")}


def optuna_private_names() -> set[str]:
    """Underscore attributes of Optuna's study, trial, frozen trial and storages, found on live objects."""
    study = optuna.create_study(storage=optuna.storages.RDBStorage("sqlite:///:memory:"))
    trial = study.ask()
    frozen = study.get_trials(deepcopy=False)[0]
    storage = optuna_private.storage_of(study)
    objects = [study, trial, frozen, storage, optuna_private.backend_of(storage), optuna.create_study()]
    names = set()
    for obj in objects:
        names |= _private(dir(type(obj))) | _private(vars(obj))
    return names


def uses_of_optuna_privates(path: Path, names: set[str], root: Path = ROOT) -> list[str]:
    """``file:line`` of every underscore Optuna attribute (not on ``self``/``cls``), ``getattr`` of one
    by name, and import of an underscore Optuna module in ``path``."""
    out = []
    rel = path.relative_to(root)
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        hit = None
        if isinstance(node, ast.Attribute) and node.attr in names and not (
                isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
            hit = node.attr
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("getattr", "hasattr", "setattr")
              and len(node.args) > 1 and isinstance(node.args[1], ast.Constant) and node.args[1].value in names):
            hit = node.args[1].value
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("optuna") and (
                any(p.startswith("_") for p in node.module.split(".")) or any(a.name.startswith("_") for a in node.names)):
            hit = node.module
        elif isinstance(node, ast.Import):
            hit = next((a.name for a in node.names if a.name.startswith("optuna")
                        and any(p.startswith("_") for p in a.name.split("."))), None)
        if hit:
            out.append(f"{rel}:{node.lineno}: {hit}")
    return out


def test_no_file_but_the_door_names_an_optuna_private():
    names = optuna_private_names()
    assert {"_storage", "_trial_id", "_cached_frozen_trial", "_thread_local", "_study_id"} <= names
    bad = [hit for folder in FOLDERS for path in sorted((ROOT / folder).rglob("*.py"))
           if path != DOOR and ".venv" not in path.parts for hit in uses_of_optuna_privates(path, names)]
    assert not bad, "Optuna private names outside calib/common/optuna_private.py:\n" + "\n".join(bad)


def test_the_grep_sees_a_private_name(tmp_path):
    # the checker itself, on a file in a temporary folder (nothing written into the project)
    probe = tmp_path / "probe.py"
    probe.write_text("import optuna\nfrom optuna.storages._rdb import models\n"
                     "def f(study, t, u):\n    return study._storage, getattr(t, '_trial_id'), u._cached_frozen_trial\n"
                     "def g(self):\n    return self._storage\n")
    hits = uses_of_optuna_privates(probe, optuna_private_names(), tmp_path)
    assert sorted(hits) == ["probe.py:2: optuna.storages._rdb", "probe.py:4: _cached_frozen_trial",
                            "probe.py:4: _storage", "probe.py:4: _trial_id"]
