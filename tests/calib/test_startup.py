"""Start-up of the command line (issue 19): building the parser imports no heavy library, so that
``calib --version`` / ``calib --help`` stay short; each command imports what it needs when it runs.
A test on imports, not on time (bench: ``farm-bench -- .venv/bin/calib --version``)."""
from __future__ import annotations

import json
import subprocess
import sys

from tests.calib.conftest import ROOT

HEAVY = ("optuna", "scipy", "pandas", "casadi", "exudyn", "matplotlib", "pint", "sqlalchemy", "pyarrow", "SALib",
         "sklearn", "jinja2", "distributed", "threadpoolctl", "tqdm")

PROBE = """
import json, sys
sys.path.insert(0, {root!r})
import calib.cli
calib.cli.build_parser()
print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}})))
"""


def test_the_parser_is_built_without_importing_a_heavy_library():
    run = subprocess.run([sys.executable, "-c", PROBE.format(root=str(ROOT))], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    loaded = set(json.loads(run.stdout))
    assert "calib" in loaded                 # the probe did import the command line
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_the_choices_written_out_for_the_parser_are_the_libraries_own():
    from calib.commands.simulate import FRICTION
    from calib.tasks.reference_names import LAWS, MODEL_NAMES
    from calib.tasks.reference_run import MODELS, law_for
    from model.rig.friction import FRICTION_KINDS

    assert FRICTION == FRICTION_KINDS
    assert tuple(MODELS) == MODEL_NAMES
    for model in MODEL_NAMES:           # every --friction choice means a law for every model
        for law in LAWS:
            assert law_for(model, law) is not None
