"""calib diagnose gives the same JSON document whichever engine runs its simulations (calib/common/executor.py):
a local pool of 2 processes and a dask LocalCluster of 2 workers (tests/calib/conftest.py)."""
from __future__ import annotations

import json


def _document(rig_datasets, **engine) -> dict:
    from calib.gap.diagnose import DiagnosisSettings, diagnose
    from calib.inputs.rig_inputs import RigSelection
    from calib.present.jsonout import to_json_ready

    d = diagnose([rig_datasets["p6"], rig_datasets["p10"]], selection=RigSelection(bushings="thesis-calibrated"),
                 candidates=["pressure_law"], progress=False, settings=DiagnosisSettings(replicates=2), **engine)
    doc = json.loads(json.dumps(to_json_ready(d.to_dict())))
    timing = doc.pop("timing")
    return doc, timing


def test_the_local_pool_and_dask_give_the_same_diagnosis(rig_datasets, dask_scheduler):
    local, t_local = _document(rig_datasets, workers=2, scheduler="local")
    remote, t_remote = _document(rig_datasets, scheduler=dask_scheduler)
    # every job carries its seeds (sensor noise, replicate perturbation): the document is the same to the bit
    assert t_local["simulations"] == t_remote["simulations"] > 0
    assert remote == local
