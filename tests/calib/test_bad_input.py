"""Bad input at 100 %: a corpus of study, target, rig and dataset files and command-line arguments.

Every case gets one line on stderr naming the element, the rule, the value and the fix, exit code 2,
no traceback, and nothing written: the folder the command runs in holds exactly the files the case
set up (no database, no partial output folder). The resource cases are refused before any work
starts (each would take hours or more memory than the machine has).
"""
from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

from model.rig.spec.load import packaged_rig
from tests.calib.conftest import cli_command
from tests.calib.test_malformed import GOOD_STUDY, GOOD_TARGETS

# element[ (source)]: rule, got value; fix   (core.errors.InputError)
INPUT_ERROR = re.compile(r"^calib: error: (?P<element>.+?)(?: \((?P<source>[^()]*)\))?: (?P<rule>.+), got (?P<value>.+?); "
                         r"(?P<fix>.+)$")
# argparse's own errors, one line: the command, the argument, what is wrong with the value, where to look
USAGE_ERROR = re.compile(r"^calib: error: calib[a-z ]*: .+: .+; see 'calib[a-z -]* --help'$")
RIG = packaged_rig("thesis").read_text()


def _study(tmp, text=GOOD_STUDY, targets=GOOD_TARGETS):
    (tmp / "targets.toml").write_text(targets)
    (tmp / "study.toml").write_text(text)
    return ["study", "run", "study.toml", "--no-progress"]


def _lin(path, lo, hi, extra=""):
    """GOOD_STUDY with one lin-scale parameter ``path`` and the bounds given."""
    return GOOD_STUDY.replace('path = "k1"\nbounds = ["3e5 N/m", "1.5e7 N/m"]\nscale = "log"',
                              f'path = "{path}"\nbounds = [{lo}, {hi}]\nscale = "lin"{extra}')


RIG_STUDY = """[study]
name = "rigbad"

[model]
name = "rig"
parameter_set = "nominal"

[targets]
file = "targets.toml"

[[parameters]]
path = "PATH"
bounds = [LO, HI]
scale = "lin"

[optimizer]
method = "least_squares"
n_trials = 5
"""
RIG_TARGETS = GOOD_TARGETS.replace("stick_mode_1_frequency", "mode_a_frequency")


def _rig_study(path, lo, hi):
    return lambda tmp: _study(tmp, RIG_STUDY.replace("PATH", path).replace("LO", lo).replace("HI", hi), RIG_TARGETS)


def _rig(old, new):
    def setup(tmp):
        assert old in RIG, old
        (tmp / "rig.toml").write_text(RIG.replace(old, new, 1))
        return ["modes", "rig.toml"]
    return setup


def _rig_text(data: bytes):
    def setup(tmp):
        (tmp / "rig.toml").write_bytes(data)
        return ["modes", "rig.toml"]
    return setup


def _bytes(name, argv, data=b"\xff\xfe[study]\n"):
    def setup(tmp):
        _study(tmp)
        (tmp / name).write_bytes(data)
        return argv
    return setup


def _afile(argv):
    def setup(tmp):
        (tmp / "afile").write_text("a file, not a folder")
        return argv
    return setup


def _with_study_in_afile(tmp):
    (tmp / "afile").write_text("a file, not a folder")
    return _study(tmp) + ["--storage", "sqlite:///afile/x.db"]


def _dataset(edit=None):
    def setup(tmp):
        from calib.data.synthetic import write_synthetic_dataset

        write_synthetic_dataset(tmp / "ds", duration=1.0)
        if edit:
            edit(tmp / "ds" / "dataset.toml")
        return ["data", "show", "ds"]
    return setup


def _sidecar(old, new):
    def edit(path):
        text = path.read_text()
        assert old in text, old
        path.write_text(text.replace(old, new, 1))
    return edit


def _afile_and(setup):
    def both(tmp):
        (tmp / "afile").write_text("a file, not a folder")
        return setup(tmp) + ["--plot", "afile/p"]
    return both


def _argv(*argv):
    return lambda tmp: list(argv)


LAB_MAP = ["--map", "Rod force (N)=F", "--map", "Pressure (bar)=p", "--map", "Temp (C)=-"]


def _lab(tmp, sensors=None, duration=1.0):
    """A small lab export (tools/make_lab_csv.py's layout: DAQ headers, a sensor table)."""
    from calib.data.synthetic import generate_synthetic
    from tests.calib.data.test_lab_import import write_lab_csv

    write_lab_csv(generate_synthetic(seed=2, duration=duration)[0], tmp / "lab.csv")
    rows = ["sensor,x [mm],y [mm],z [mm]"] + [f"a{i},{1500 + 10 * i},700,{500 + 20 * i}" for i in range(1, 9)
                                             if sensors is None or f"a{i}" in sensors]
    (tmp / "sensors.csv").write_text("\n".join(rows) + "\n")
    return ["data", "import", "lab.csv", *LAB_MAP]


def _import(*extra, sensors=None, afile=False):
    def setup(tmp):
        if afile:
            (tmp / "afile").write_text("a file, not a folder")
        return _lab(tmp, sensors) + list(extra)
    return setup


def _dataset_and(*extra, afile=False, folder=None):
    def setup(tmp):
        if afile:
            (tmp / "afile").write_text("a file, not a folder")
        if folder:
            (tmp / folder).mkdir()
        _dataset()(tmp)
        return list(extra)
    return setup


def _export(out, afile=False, folder=None):
    def setup(tmp):
        if afile:
            (tmp / "afile").write_text("a file, not a folder")
        if folder:
            (tmp / folder).mkdir()
        return ["study", "export", "anything", "--out", out]
    return setup


# name -> (setup(tmp) -> argv, fragment the message must contain)
CASES = {
    # -- study files ---------------------------------------------------------------------------------
    "study_not_utf8": (_bytes("study.toml", ["study", "run", "study.toml"]), "must be UTF-8 text, got 'byte 0xff at line 1'"),
    "stiffness_bound_below_zero": (lambda t: _study(t, _lin("k3", '"-300 N/mm"', '"30000 N/mm"')),
                                   "parameter 'k3' lower bound (study.toml:13): must be physically possible: a stiffness: >= 0"),
    "all_negative_bounds": (lambda t: _study(t, _lin("k3", '"-3000 N/mm"', '"-300 N/mm"')),
                            "must be physically possible: a stiffness: >= 0"),
    "mass_bound_zero": (lambda t: _study(t, _lin("m3", '"0 kg"', '"14.7 kg"')), "a mass: > 0 (kg), got 0.0"),
    "damping_below_zero": (lambda t: _study(t, _lin("c3", '"-5 N*s/m"', '"500 N*s/m"')), "a damping: >= 0"),
    "friction_above_two": (lambda t: _study(t, _lin("friction.mag", "0.3", "2.5")),
                           "parameter 'friction.mag' upper bound (study.toml:13): must be physically possible: "
                           "a friction coefficient in [0, 2]"),
    "normal_force_negative": (lambda t: _study(t, _lin("N", '"-100 N"', '"9000 N"')), "a normal force: > 0"),
    "nominal_impossible": (lambda t: _study(t, _lin("k3", '"0 N/mm"', '"30000 N/mm"', '\nnominal = "-5 N/mm"')),
                           "parameter 'k3' nominal (study.toml:15): must be physically possible"),
    "bound_nan": (lambda t: _study(t, GOOD_STUDY.replace('"3e5 N/m"', '"nan N/m"')),
                  "must be a finite quantity (no nan or inf), got 'nan N/m'"),
    "bound_inf": (lambda t: _study(t, GOOD_STUDY.replace('"1.5e7 N/m"', '"inf N/m"')),
                  "must be a finite quantity (no nan or inf), got 'inf N/m'"),
    "bound_not_a_number": (lambda t: _study(t, GOOD_STUDY.replace('"3e5 N/m"', '"abc N/m"')),
                           "parameter 'k1' bounds (study.toml:13): must be a quantity in N/m"),
    "seed_negative": (lambda t: _study(t, GOOD_STUDY.replace("seed = 1", "seed = -1")), "study.seed (study.toml:3): must be an integer >= 0"),
    "storage_in_a_file": (_with_study_in_afile, "storage 'sqlite:///afile/x.db': must be a folder (or a path where one "
                                                "can be made), got 'afile'; it is an existing file"),
    "storage_unknown_dialect": (lambda t: _study(t) + ["--storage", "mysql://u@h/db"],
                                "storage: must be a SQLite or PostgreSQL URL"),
    "workers_zero": (lambda t: _study(t) + ["--workers", "0"], "--workers: must be >= 1, got 0"),
    "workers_for_least_squares": (lambda t: _study(t) + ["--workers", "2"],
                                  "--workers: must be 1 for the sequential method least_squares, got 2"),
    "n_trials_zero": (lambda t: _study(t) + ["--n-trials", "0"], "--n-trials: must be >= 1, got 0"),
    "rig_mu_above_two": (_rig_study("friction.mu_s", "0.3", "2.5"), "a friction coefficient in [0, 2]"),
    "rig_stiffness_below_zero": (_rig_study("bushing.B1.k.z", '"-270 N/mm"', '"2700 N/mm"'),
                                 "parameter 'bushing.B1.k.z' lower bound (study.toml:13): must be physically possible: >= 0"),
    "rig_mass_zero": (_rig_study("body.caliper.mass", '"0 kg"', '"8 kg"'), "must be physically possible: > 0 (kg)"),
    # -- target files ----------------------------------------------------------------------------------
    "targets_not_utf8": (_bytes("targets.toml", ["study", "run", "study.toml"], b"[target_set]\nname = \"\xe9\"\n"),
                         "targets.toml:2): must be UTF-8 text, got 'byte 0xe9 at line 2'"),
    "target_value_nan": (lambda t: _study(t, targets=GOOD_TARGETS.replace('"11.5 Hz"', '"nan Hz"')),
                         "targets.toml:7): value must be finite, got 'nan Hz'"),
    "target_uncertainty_inf": (lambda t: _study(t, targets=GOOD_TARGETS.replace('"0.06 Hz"', '"inf Hz"')),
                               "got 'inf Hz'"),
    # -- rig files (calib modes RIG.toml) ------------------------------------------------------------------
    "rig_not_utf8": (_rig_text(RIG.encode()[:200] + b"\xff\n"),
                     "must be UTF-8 text, got 'byte 0xff at line"),
    "rig_com_nan": (_rig('com = "(-137, 21, 0) mm"', 'com = "(nan, 21, 0) mm"'),
                    "rigid.outer_back_plate.com (rig.toml:46): vector entries must be finite numbers (no nan or inf)"),
    "rig_com_inf": (_rig('com = "(-137, 21, 0) mm"', 'com = "(inf, 21, 0) mm"'), "vector entries must be finite numbers"),
    "rig_com_two_entries": (_rig('com = "(-137, 21, 0) mm"', 'com = "(-137, 21) mm"'), "must have 3 entries"),
    "rig_com_text": (_rig('com = "(-137, 21, 0) mm"', 'com = "(a, 21, 0) mm"'), "vector entries must be numbers"),
    "rig_inertia_not_definite": (_rig('inertia = "(600, 700, 120, 0, 0, 0) kg*mm^2"',
                                      'inertia = "(600, 700, -120, 0, 0, 0) kg*mm^2"'),
                                 "rigid body 'outer_back_plate' inertia (rig.toml:47): must be positive definite"),
    "rig_inertia_triangle": (_rig('inertia = "(600, 700, 120, 0, 0, 0) kg*mm^2"',
                                  'inertia = "(100, 100, 5000, 0, 0, 0) kg*mm^2"'),
                             "rigid body 'outer_back_plate' inertia (rig.toml:47): principal moments must satisfy the "
                             "triangle inequality (I1 + I2 >= I3, as for any real body), got (0.0001, 0.0001, 0.005)"),
    "rig_effective_inertia_text": (_rig('inertia = "(600, 700, 120, 0, 0, 0) kg*mm^2"',
                                        'inertia = "(600, 700, 120, 0, 0, 0) kg*mm^2"\neffective_inertia = "yes"'),
                                   "rigid.outer_back_plate.effective_inertia (rig.toml:48): must be true or false"),
    "rig_mass_negative": (_rig('mass = "0.35 kg"', 'mass = "-0.35 kg"'), "rigid.outer_back_plate.mass (rig.toml:45): must be > 0 kg"),
    "rig_mass_no_unit": (_rig('mass = "0.35 kg"', "mass = 0.35"), "needs a unit compatible with kg"),
    "rig_mu_s_three": (_rig('mu_s = 0.34', 'mu_s = 3.0'), "friction.mu_s (rig.toml:"),
    "rig_mu_d_negative": (_rig('mu_d = ', 'mu_d = -0.1 #'), "must be a friction coefficient in [0, 2], got -0.1"),
    "rig_mu_text": (_rig('mu_s = 0.34', 'mu_s = "a lot"'), "friction.mu_s (rig.toml:"),
    "rig_poisson_too_large": (_rig("nu = 0.28", "nu = 0.7"), "Poisson's ratio must be in (-1, 0.5), got 0.7"),
    "rig_poisson_text": (_rig("nu = 0.28", 'nu = "steel"'), "must be a quantity in dimensionless"),
    "rig_modes_text": (_rig("modes = ", 'modes = "six" #'), "must be an integer, got 'six'"),
    "rig_exponent_text": (_rig("exponent = ", 'exponent = "two" #'), "contact_law.exponent (rig.toml:"),
    "rig_unknown_key": (_rig('mass = "0.35 kg"', 'mass = "0.35 kg"\nmas = "1 kg"'), "unknown key, got 'mas'; did you mean 'mass'?"),
    "rig_bushing_negative": (_rig('k = "(', 'k = "(-'), "must be >= 0 N/m"),
    "rig_direction_zero": (_rig('axis = "(0, 1, 0)"', 'axis = "(0, 0, 0)"'), "direction must be non-zero"),
    "rig_toml_syntax": (_rig('mass = "0.35 kg"', 'mass = = "0.35 kg"'), "must be valid TOML"),
    "rig_missing_section": (_rig_text(RIG.replace("[wire]", "[wirex]").encode()),
                            "unknown key, got 'wirex'"),
    "rig_file_missing": (_argv("modes", "nope.toml"), "rig file: must exist, got 'nope.toml'"),
    # -- command-line arguments ----------------------------------------------------------------------------
    "n_trials_not_a_number": (lambda t: _study(t) + ["--n-trials", "abc"], "argument --n-trials: invalid int value: 'abc'"),
    "unknown_option": (_argv("modes", "thesis", "--max-frequncy", "5"), "unrecognized arguments: --max-frequncy 5"),
    "max_frequency_negative": (_argv("modes", "thesis", "--max-frequency", "-5"), "--max-frequency: must be > 0 Hz, got -5.0"),
    "max_frequency_zero": (_argv("modes", "thesis", "--max-frequency", "0"), "--max-frequency: must be > 0 Hz"),
    "set_bare_number_with_unit_path": (_argv("modes", "thesis", "--set", "bushing.B1.k.z=1e-3"),
                                       "--set bushing.B1.k.z: needs a unit (it is a quantity in N/m: a bare number is read as 0.001 N/m, "
                                       "not N/mm), got 0.001"),
    "set_negative_stiffness": (_argv("modes", "thesis", "--set", "bushing.B1.k.z=-5 N/mm"), "must be >= 0 N/m"),
    "set_friction_above_two": (_argv("modes", "thesis", "--set", "friction.mu_s=3"), "must be [0, 2]"),
    "set_unknown_path": (_argv("modes", "thesis", "--set", "bushing.B9.k.z=5 N/mm"), "parameter path"),
    "set_without_value": (_argv("modes", "thesis", "--set", "bushing.B1.k.z"), "--set: must be PATH=VALUE"),
    "modes_plot_in_a_file": (_afile(["modes", "thesis", "--plot", "afile/modes.png"]),
                             "--plot: must be a path whose folders can be created, got 'afile/modes.png'"),
    "reference_plot_in_a_file": (_afile(["reference", "sdof", "--plot", "afile/p"]),
                                 "--plot: must be a path whose folders can be created, got 'afile/p'"),
    "reference_plot_is_a_file": (_afile(["reference", "sdof", "--plot", "afile"]),
                                 "--plot: must be a folder (or a path where one can be made), got 'afile'"),
    "reference_duration_huge": (_argv("reference", "sdof", "--duration", "1e7 s"),
                                "--duration: must fit the resource limits: 1e+07 s of the sdof model implies"),
    "reference_duration_negative": (_argv("reference", "sdof", "--duration", "-1"), "--duration: must be > 0 s, got '-1'"),
    "reference_duration_nan": (_argv("reference", "sdof", "--duration", "nan s"), "must be a finite quantity"),
    "reference_tolerance_no_unit": (_argv("reference", "sdof", "--stick-tolerance", "1"),
                                    "--stick-tolerance: needs a unit (it is a quantity in m/s: a bare number is read as 1 m/s, not "
                                    "mm/s), got '1'; write --stick-tolerance \"1 mm/s\""),
    "reference_duration_wrong_unit": (_argv("reference", "sdof", "--duration", "5 mm"), "unit must be compatible with s"),
    "stability_speed_no_unit": (_argv("stability", "sdof", "--v-rel0", "0.001"), "--v-rel0: needs a unit"),
    "reference_set_not_a_quantity": (_argv("reference", "sdof", "--set", "k=abc"), "parameter 'k'"),
    "stability_plot_in_a_file": (_afile(["stability", "sdof", "--plot", "afile/p"]), "--plot: must be a path whose folders"),
    "simulate_duration_huge": (_argv("simulate", "thesis", "--duration", "1e6 s"),
                               "--duration: must fit the resource limits: 1e+06 s of the rig simulation implies"),
    "simulate_duration_negative": (_argv("simulate", "thesis", "--duration", "-1"), "--duration: must be > 0 s, got '-1'"),
    "simulate_out_in_a_file": (_afile(["simulate", "thesis", "--out", "afile/sim"]), "--out: must be a path whose folders"),
    "simulate_cutoff_zero": (_argv("simulate", "thesis", "--cutoff", "0 Hz"), "--cutoff: must be > 0 Hz"),
    "generate_duration_tiny": (_argv("data", "generate", "--synthetic", "--duration", "1e-6", "--out", "d"),
                               "duration: must give at least 16 samples at 12500 Hz (the stick-slip analysis needs them), got 1e-06"),
    "generate_duration_huge": (_argv("data", "generate", "--synthetic", "--duration", "1e9 s", "--out", "d"),
                               "duration: must fit the resource limits"),
    "generate_out_in_a_file": (_afile(["data", "generate", "--synthetic", "--out", "afile/d"]), "--out: must be a path"),
    "generate_pressure_negative": (_argv("data", "generate", "--synthetic", "--pressure", "-8 bar", "--out", "d"),
                                   "--pressure: must be > 0 Pa"),
    # bare numbers of quantities whose engineer's unit is not SI (issue 20: 8 Pa, 4 m/s taken silently)
    "generate_pressure_bare": (_argv("data", "generate", "--synthetic", "--pressure", "10", "--out", "d"),
                               "--pressure: needs a unit (it is a quantity in Pa: a bare number is read as 10 Pa, not bar), "
                               "got '10'; write --pressure \"10 bar\", or add --si if 10 is in Pa"),
    "generate_rig_pressure_bare": (_argv("data", "generate", "thesis", "--pressure", "8", "--out", "d"),
                                   "--pressure: needs a unit"),
    "generate_speed_bare": (_argv("data", "generate", "thesis", "--speed", "4", "--out", "d"),
                            "--speed: needs a unit (it is a quantity in m/s: a bare number is read as 4 m/s, not mm/s), "
                            "got '4'; write --speed \"4 mm/s\", or add --si if 4 is in m/s"),
    "import_pressure_bare": (_import("--pressure", "8", "--out", "run"),
                             "--pressure: needs a unit (it is a quantity in Pa: a bare number is read as 8 Pa, not bar), "
                             "got '8'; write --pressure \"8 bar\""),
    "import_speed_bare": (_import("--speed", "4", "--out", "run"), "--speed: needs a unit"),
    "wire_length_bare": (_argv("wire-id", "--length", "570"), "--length: needs a unit (it is a quantity in m: "
                                                             "a bare number is read as 570 m, not mm)"),
    "generate_seed_negative": (_argv("data", "generate", "--synthetic", "--seed", "-1", "--out", "d"),
                               "argument --seed: must be >= 0, got -1"),
    "sensitivity_samples_huge": (_argv("sensitivity", "studies/x.toml", "--method", "morris", "--samples", "10" * 7),
                                 "argument --samples: must be <= 100000 (a Morris or Sobol design"),
    "n_trials_beyond_64_bits": (lambda t: _study(t, GOOD_STUDY.replace("n_trials = ", "n_trials = 99999999999999999999 #")),
                                "optimizer.n_trials (study.toml:"),
    "n_trials_option_huge": (lambda t: _study(t) + ["--n-trials", str(2 ** 70)], "argument --n-trials: must be <= 1000000"),
    "seed_beyond_32_bits": (lambda t: _study(t, GOOD_STUDY.replace("seed = 1", f"seed = {2 ** 40}")),
                            "study.seed (study.toml:3): must be <= 4294967295 (numpy's RandomState"),
    "workers_huge": (lambda t: _study(t) + ["--workers", "100000"], "argument --workers: must be <= 64"),
    # -- outputs, checked before any work (issue 20: tracebacks of export, import and frf) ------------------
    "export_out_in_a_file": (_export("afile/c.toml", afile=True),
                             "--out: must be a path whose folders can be created, got 'afile/c.toml'"),
    "export_out_is_a_folder": (_export("sets.toml", folder="sets.toml"),
                               "--out: must be a file path, got 'sets.toml'; it is a folder: add a file name"),
    "export_out_not_toml": (_export("calibrated.txt"), "--out: must be a .toml file, got 'calibrated.txt'; "
                                                       "write e.g. --out calibrated.toml"),
    "import_out_is_a_file": (_import("--out", "afile", afile=True),
                             "--out: must be a folder (or a path where one can be made), got 'afile'"),
    "import_out_in_a_file": (_import("--out", "afile/run", afile=True), "--out: must be a path whose folders"),
    "import_coordinates_missing": (_import("--coordinates", "nope.csv", "--out", "run"),
                                   "--coordinates: must name an existing file, got 'nope.csv'"),
    "import_coordinates_lack_sensors": (_import("--coordinates", "sensors.csv", "--out", "run",
                                                sensors=("a1", "a2", "a4", "a5", "a6", "a8")),
                                        "--coordinates (sensors.csv): must place every accelerometer the files have "
                                        "(a1, a2, a3, a4, a5, a6, a7, a8), got 'no position for a3, a7'; add a row per "
                                        "missing sensor to sensors.csv, or drop its columns (a3x, a3y, a3z, ...) with "
                                        "--map \"HEADER=-\""),
    "frf_targets_in_a_file": (_dataset_and("data", "frf", "ds", "--partial", "--targets", "afile/t.toml", afile=True),
                              "--targets: must be a path whose folders can be created"),
    "frf_targets_is_a_folder": (_dataset_and("data", "frf", "ds", "--targets", "t.toml", folder="t.toml"),
                                "--targets: must be a file path, got 't.toml'"),
    "frf_targets_not_toml": (_dataset_and("data", "frf", "ds", "--targets", "t.csv"), "--targets: must be a .toml file"),
    "data_targets_out_in_a_file": (_dataset_and("data", "targets", "ds", "--out", "afile/t.toml", afile=True),
                                   "--out: must be a path whose folders can be created"),
    "report_out_in_a_file": (_afile(["report", "anything", "--out", "afile/r"]), "--out: must be a path whose folders"),
    "worker_unknown_study": (lambda t: _study(t) and ["study", "worker", "nope", "--storage", "sqlite:///nope.db"],
                             "no such database file"),
    # -- dataset files -------------------------------------------------------------------------------------
    "dataset_sidecar_not_utf8": (_dataset(lambda p: p.write_bytes(p.read_bytes() + b"# \xff\n")), "must be UTF-8 text"),
    "dataset_sample_rate_nan": (_dataset(_sidecar('sample_rate = "12500.0 Hz"', 'sample_rate = "nan Hz"')),
                                "sample_rate (ds/dataset.toml:4): must be a finite quantity"),
    "dataset_plot_in_a_file": (_afile_and(_dataset()), 
                               "--plot: must be a path whose folders can be created"),
}


def _stored_db(tmp, edit):
    """A real study database (one 3-trial study 'kept'), then ``edit(path)`` damages it in place."""
    from calib.study.runner import run_study
    from calib.study.spec import read_study_file

    _study(tmp)
    db = tmp / "kept.db"
    run_study(read_study_file(tmp / "study.toml", n_trials=3, storage=f"sqlite:///{db}"))
    edit(db)
    return f"sqlite:///{db}"


def _truncated(db):
    db.write_bytes(db.read_bytes()[: db.stat().st_size // 2])


def _half_created(tmp):
    import optuna

    from calib.study.storage import open_storage

    _study(tmp)
    optuna.create_study(storage=open_storage(f"sqlite:///{tmp / 'half.db'}"), study_name="bad")
    return "sqlite:///half.db"


# Issue 20: quantities are never evaluated, stored studies never name paths for a worker, storage faults
TRUST_CASES = {
    "bound_arithmetic": (lambda t: _study(t, GOOD_STUDY.replace('"3e5 N/m"', '"2**2**2 N/m"')),
                         "parameter 'k1' bounds (study.toml:13): must be a quantity in N/m, got '2**2**2 N/m'"),
    "bound_that_hangs_pint": (lambda t: _study(t, GOOD_STUDY.replace('"3e5 N/m"', '"9**9**9 N/m"')),
                              "must be a quantity in N/m, got '9**9**9 N/m'"),
    "target_value_arithmetic": (lambda t: _study(t, targets=GOOD_TARGETS.replace('"11.5 Hz"', '"9**9**9 Hz"')),
                                "target 'f1' value ("),
    "set_arithmetic": (_argv("modes", "thesis", "--set", "bushing.B1.k.z=9**9**9 N/mm"),
                       "--set bushing.B1.k.z: must be a quantity in N/m, got '9**9**9 N/mm'"),
    "reference_set_arithmetic": (_argv("reference", "3dof", "--set", "k3=2**2**2 N/mm"), "parameter 'k3'"),
    "duration_arithmetic": (_argv("reference", "sdof", "--duration", "9**9**9 s"),
                            "--duration: must be a quantity in s, got '9**9**9 s'"),
    "rig_mass_arithmetic": (_rig('mass = "0.35 kg"', 'mass = "9**9**9 kg"'),
                            "rigid.outer_back_plate.mass (rig.toml:45): must be a quantity in kg"),
    "dataset_sample_rate_arithmetic": (_dataset(_sidecar('sample_rate = "12500.0 Hz"', 'sample_rate = "9**9**9 Hz"')),
                                       "sample_rate (ds/dataset.toml:4): must be a quantity in Hz"),
    "dataset_channel_unit_arithmetic": (_dataset(_sidecar('unit = "m/s^2"', 'unit = "m/s**9**9**9"')),
                                        "unit must be a known unit of acceleration, got 'm/s**9**9**9'"),
    "storage_truncated_file": (lambda t: ["study", "list", "--storage", _stored_db(t, _truncated)],
                               "the database file is damaged or not a SQLite database (database disk image is "
                               "malformed)"),
    "storage_empty_file": (lambda t: (t / "empty.db").write_bytes(b"") and None or
                           ["study", "status", "--storage", "sqlite:///empty.db"], "(an empty file); it holds no studies"),
    "storage_resume_truncated": (lambda t: ["study", "resume", "bad", "--no-progress", "--storage",
                                            _stored_db(t, _truncated)], "database disk image is malformed"),
    "half_created_study_resumed": (lambda t: ["study", "resume", "bad", "--no-progress", "--storage", _half_created(t)],
                                   "study 'bad': has no stored definition"),
    "half_created_study_worker": (lambda t: ["study", "worker", "bad", "--no-progress", "--storage", _half_created(t)],
                                  "calib study delete bad --storage sqlite:///half.db"),
    "delete_unknown_study": (lambda t: ["study", "delete", "nope", "--storage", _stored_db(t, lambda db: None)],
                             "study 'nope': must exist in the storage"),
    "delete_without_database": (_argv("study", "delete", "x", "--storage", "sqlite:///none.db"), "no such database file"),
}
CASES.update(TRUST_CASES)


def test_corpus_has_sixty_kinds_or_more():
    assert len(CASES) >= 60, len(CASES)


def _files(folder: Path) -> set:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_gets_one_line_exit_2_and_writes_nothing(case, tmp_path, cli, monkeypatch):
    setup, fragment = CASES[case]
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("CALIB_STORAGE", "sqlite:///out/studies.db")   # the default a valid run would create
    argv = setup(tmp_path)
    before = _files(tmp_path)
    code, out, err = cli(*argv)
    assert code == 2, (out, err)
    assert "Traceback" not in err and err.count("\n") == 1, err
    line = err.rstrip("\n")
    assert INPUT_ERROR.match(line) or USAGE_ERROR.match(line) or line.startswith("calib: error: storage"), line
    assert fragment in line, (fragment, line)
    assert _files(tmp_path) == before, "nothing may be written for bad input"


def test_the_issue_cases_in_a_subprocess_have_no_traceback(tmp_path):
    """The first reproductions of the issue, as a user runs them (a fresh interpreter, the real entry point)."""
    (tmp_path / "bad.toml").write_bytes(b"\xff\xfe[study]\n")
    (tmp_path / "afile").write_text("x")
    for argv in (["study", "run", "bad.toml"], ["reference", "sdof", "--plot", "afile/p"],
                 ["simulate", "thesis", "--duration", "1e6 s"], ["study", "run", "bad.toml", "--n-trials", "abc"]):
        proc = subprocess.run(cli_command(*argv), capture_output=True, text=True, cwd=tmp_path, timeout=120)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
    assert sorted(os.listdir(tmp_path)) == ["afile", "bad.toml"]


def test_a_read_only_folder_is_refused_before_any_work(tmp_path, cli, monkeypatch):
    """Root may write anywhere, so the test plays an unprivileged user: os.access (what the check asks)
    says no for the read-only folder; the command must stop before computing anything."""
    import core.outputs

    folder = tmp_path / "ro"
    folder.mkdir()
    real = os.access
    monkeypatch.setattr(core.outputs.os, "access", lambda p, mode: False if Path(p) == folder else real(p, mode))
    code, _, err = cli("reference", "sdof", "--plot", str(folder / "p"))
    assert code == 2 and f"--plot: must be in a folder you can write to, got '{folder / 'p'}'; '{folder}' is not " \
                         "writable" in err
    assert os.listdir(folder) == []


@pytest.mark.parametrize("case", ["export", "import", "frf"])
def test_every_output_in_a_read_only_folder_is_refused_before_any_work(case, tmp_path, cli, monkeypatch):
    """issue 20: study export --out, data import --out and data frf --targets wrote without the check the
    other commands make (PermissionError tracebacks); now every declared output is checked by the CLI."""
    import core.outputs

    monkeypatch.chdir(tmp_path)
    folder = tmp_path / "ro"
    folder.mkdir()
    real = os.access
    monkeypatch.setattr(core.outputs.os, "access", lambda p, mode: False if Path(p) == folder else real(p, mode))
    if case == "export":
        argv, flag, out = ["study", "export", "anything", "--out", "ro/c.toml"], "--out", "ro/c.toml"
    elif case == "import":
        argv, flag, out = _lab(tmp_path) + ["--out", "ro/run"], "--out", "ro/run"
    else:
        _dataset()(tmp_path)
        argv, flag, out = ["data", "frf", "ds", "--targets", "ro/t.toml"], "--targets", "ro/t.toml"
    code, _, err = cli(*argv)
    assert code == 2 and err == (f"calib: error: {flag}: must be in a folder you can write to, got '{out}'; '{folder}' is "
                                 "not writable: choose another path or fix its permissions\n")
    assert os.listdir(folder) == []


def test_every_command_that_writes_declares_its_outputs():
    """The one mechanism: each option naming a file or folder to write is an OutputOption of its parser, so
    the CLI checks it before the command starts (a new output option without it fails here)."""
    import argparse

    from calib.cli import build_parser

    writes = {"--out", "--plot", "--report", "--targets"}
    unchecked = []

    def walk(parser, path):
        declared = {o.flag for o in (parser.get_default("outputs") or ())}
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, child in action.choices.items():
                    walk(child, f"{path} {name}")
            elif set(action.option_strings) & writes and not set(action.option_strings) & declared:
                unchecked.append(f"{path} {action.option_strings[0]}")

    walk(build_parser(), "calib")
    # diagnose --targets names a file it READS (published numbers), not one it writes
    assert unchecked == ["calib diagnose --targets"], unchecked


def test_a_byte_order_mark_is_accepted(tmp_path, cli, monkeypatch):
    """issue 20: a UTF-8 BOM (Windows editors, Excel's "CSV UTF-8") at the start of a study, target, rig or
    parameter-set file or a lab CSV gave "Invalid statement"; it is dropped. The study also runs from its
    stored text on a worker (which parses the study text it stored, BOM and all)."""
    bom = b"\xef\xbb\xbf"
    monkeypatch.chdir(tmp_path)
    argv = _study(tmp_path)
    for name in ("study.toml", "targets.toml"):
        (tmp_path / name).write_bytes(bom + (tmp_path / name).read_bytes())
    code, out, err = cli(*argv, "--storage", "sqlite:///s.db")
    assert code == 0, err
    code, out, err = cli("study", "worker", "bad", "--storage", "sqlite:///s.db", "--no-progress")
    assert code == 0 and out.startswith("study bad: "), err
    (tmp_path / "rig.toml").write_bytes(bom + RIG.encode())
    code, out, err = cli("modes", "rig.toml", "--max-frequency", "45")
    assert code == 0 and "A (translational)" in out, err
    (tmp_path / "set.toml").write_bytes(bom + b'[parameter_set]\nname = "s"\n[parameters]\n"bushing.B4.k.y" = "600 N/mm"\n')
    code, out, err = cli("modes", "thesis", "--parameters", "set.toml", "--max-frequency", "45")
    assert code == 0 and "bushing.B4.k.y = 600 N/mm" in out, err
    argv = _lab(tmp_path)
    (tmp_path / "lab.csv").write_bytes(bom + (tmp_path / "lab.csv").read_bytes())
    (tmp_path / "sensors.csv").write_bytes(bom + (tmp_path / "sensors.csv").read_bytes())
    code, out, err = cli(*argv, "--coordinates", "sensors.csv", "--out", "run")
    assert code == 0 and "positions from sensors.csv" in out, err
