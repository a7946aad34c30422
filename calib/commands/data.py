"""``calib data show|spectrum|frf|generate|import|targets``, ``calib ods``, ``calib wire-id``: rig measurements.

Values given on the command line carry their unit (``--pressure "8 bar"``, ``--speed 4mm/s``); a
bare number only where it cannot be misread: Hz and s (``--freq 25``), see :mod:`calib.inputs.quantity_options`.
Every command takes ``--json``.
"""
from __future__ import annotations

import argparse

from calib.common.baseline import BASELINE
from calib.commands._options import emit
from calib.common.progress import stderr_progress
from calib.commands._options import add_output, add_rig_value_options, echo_applied, positive_quantity, quantity, rig_selection, seed_option
from core.errors import InputError


IMPORT_HELP = """Read lab files into a rig dataset (dataset.toml + signals.parquet).

Columns named as Table 3.1 (a1x..a9z, p, F, x) or t/time are taken as they are, with the unit in
brackets or parentheses ("a1x [g0]", "Time (s)"); any other header needs --map. Accelerometers may
have 1, 2 or 3 axes. A headerless all-numbers file is Appendix C's Acceleration.txt and needs
--coordinates.

examples:
  calib data import run1.csv --map "Rod force (N)=F" --map "Pressure (bar)=p" --out data/run1
  calib data import Acceleration.txt --coordinates "Coordinates for ODS.xls" --out data/thesis
  calib data import accel.xlsx force.csv --coordinates sensors.csv --pressure "8 bar" --out data/run2
"""

FRF_HELP = """Resonances of a measured run from the rod-force -> acceleration FRF (H1), each classified by its
operating deflection shape (translational: mode A, rotational: mode B, thesis Table 4.1), with the
coherence at each. The spectrum of a stick-slip run is a comb of stick-slip harmonics; the FRF
divides the comb out, so its peaks are resonances, not harmonics.

examples:
  calib data frf data/run1 --plot out/frf
  calib data frf data/run1 --targets targets/run1.toml --name run1
"""


def _common(p, dataset=True):
    if dataset:
        p.add_argument("dataset", help="dataset directory (dataset.toml + signals.parquet)")
        p.add_argument("--partial", action="store_true",
                       help="accept a dataset without all 30 channels of Table 3.1 (e.g. an Appendix C import)")
    p.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    add_output(p, "--plot", metavar="DIR", help="write PNG plots to DIR")


def register(subparsers) -> None:
    data = subparsers.add_parser("data", help="rig datasets: show, spectrum, generate",
                                 description=__doc__.splitlines()[0])
    sub = data.add_subparsers(dest="data_command", required=True)

    show = sub.add_parser("show", help="channels, duration, operating condition, stick-slip, quick look")
    _common(show)
    show.set_defaults(func=run_show)

    spec = sub.add_parser("spectrum", help="Hann amplitude spectrum of one channel and its peaks")
    _common(spec)
    spec.add_argument("--channel", default="a1z", help="channel name (default a1z)")
    spec.add_argument("--t-start", help="window start (s), default the record start")
    spec.add_argument("--t-end", help="window end (s), default the record end")
    spec.add_argument("--f-max", default="200 Hz", help="upper end of the peak search and plot (Hz)")
    spec.add_argument("--no-filter", action="store_true", help="skip the 20-4000 Hz band-pass")
    spec.set_defaults(func=run_spectrum)

    gen = sub.add_parser("generate", help="write a synthetic dataset (or, later, a rig simulation)")
    gen.add_argument("rig", nargs="?", help="rig TOML path or packaged rig name: simulate it (model.rig.sim.simulate)")
    gen.add_argument("--synthetic", action="store_true", help="modal synthesis with two thesis-like modes")
    gen.add_argument("--pressure", help="brake pressure, with its unit (\"8 bar\"); default: the rig file's chamber pressure (RIG), 8 bar "
                     "(--synthetic); the chamber force is pressure * pi * r_p^2 with the rig file's piston radius")
    gen.add_argument("--speed", default="4 mm/s", help="ramp speed, with its unit (default 4 mm/s)")
    gen.add_argument("--stick-slip", default="3.49 Hz", help="stick-slip frequency (Hz), synthetic only")
    gen.add_argument("--duration", default=f"{BASELINE.duration_s:g} s", help=f"record length (s), default {BASELINE.duration_s:g} s "
                     "(the baseline, calib.common.baseline)")
    gen.add_argument("--friction", default=BASELINE.friction, choices=("adams", "regularized", "switch"),
                     help=f"friction law (RIG only; default {BASELINE.friction}, the baseline of calib.common.baseline)")
    add_rig_value_options(gen, BASELINE.bushings)
    gen.add_argument("--effect", dest="effects", action="append", default=[], metavar="FIELDS",
                     help='an effect or twin built into the simulated rig, repeatable: "kind=added_mass, name=m, '
                          'body=knuckle.hub, mass=0.8 kg" (RIG only; see calib.common.effect_specs)')
    gen.add_argument("--effects", dest="effects_file", metavar="FILE",
                     help="TOML file of [[effect]] tables (kind, name, fields with units), RIG only")
    gen.add_argument("--cutoff", default=f"{BASELINE.cutoff_hz:g} Hz", help=f"modal truncation (Hz), RIG only, default {BASELINE.cutoff_hz:g} Hz")
    gen.add_argument("--seed", type=seed_option(), default=0, help="noise and jitter seed")
    add_output(gen, "--out", required=True, help="output dataset directory")
    gen.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    gen.set_defaults(func=run_generate)

    imp = sub.add_parser("import", help="lab files (CSV/TSV, .xlsx, .xls, Appendix C matrix) -> a dataset",
                         description=IMPORT_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    imp.add_argument("files", nargs="+", metavar="FILE", help="lab files (several are joined column-wise)")
    imp.add_argument("--map", action="append", default=[], metavar="HEADER=CHANNEL",
                     help='column mapping, repeatable: "Rod force (N)=F", "Acc 1 X=a1x [g0]", "Temp (C)=-" (drop)')
    imp.add_argument("--coordinates", metavar="FILE",
                     help="sensor positions: the Appendix C sheet (CSV/.xlsx/.xls) or 'sensor, x [mm], y [mm], z [mm]'")
    imp.add_argument("--pressure", default="8 bar", help="brake pressure of the run (default 8 bar)")
    imp.add_argument("--speed", default="4 mm/s", help="ramp speed of the run (default 4 mm/s)")
    imp.add_argument("--sample-rate", help="sample rate when the files have no time column (e.g. '12.5 kHz')")
    add_output(imp, "--out", required=True, help="dataset directory to write")
    imp.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    imp.set_defaults(func=run_import)

    frf = sub.add_parser("frf", help="resonances from the rod-force FRF, each with its ODS; a target set",
                         description=FRF_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    _common(frf)
    frf.add_argument("--t-start", help="window start (s)")
    frf.add_argument("--t-end", help="window end (s)")
    frf.add_argument("--segment", default="2.6 s", help="Welch segment (resolution 1/segment), default 2.6 s")
    frf.add_argument("--f-max", default="200 Hz", help="upper end of the resonance search (Hz)")
    add_output(frf, "--targets", kind="file", suffix=".toml", metavar="FILE", help="write a target set (modes A/B, stick-slip, mu_s) to FILE")
    frf.add_argument("--name", default="measured", help="name of the target set written (default measured)")
    frf.set_defaults(func=run_frf)

    tg = sub.add_parser("targets", help="a target set of every feature of measured datasets, with condition and sensor",
                        description="Every feature of every dataset, each mode with its frequency (near). The file is "
                                    "the measurement's: whether the model has a simulated mode for each measured one "
                                    "is checked when a study that uses it starts (calib study run names the targets "
                                    "to leave out).")
    tg.add_argument("datasets", nargs="+", metavar="DATASET", help="dataset directories, one operating condition each")
    add_output(tg, "--out", kind="file", suffix=".toml", required=True, help="target file to write (.toml)")
    tg.add_argument("--name", default="measured", help="name of the target set written (default measured)")
    tg.add_argument("--features", nargs="+", metavar="FEATURE",
                    help="write only these features (e.g. stick_mode_frequency; default every feature)")
    tg.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    tg.set_defaults(func=run_targets)

    ods = subparsers.add_parser("ods", help="operating deflection shape at a frequency (Appendix C, Fig. 4.6)")
    _common(ods)
    ods.add_argument("--freq", required=True, help="frequency (Hz), e.g. 25")
    ods.add_argument("--t-start", help="window start (s)")
    ods.add_argument("--t-end", help="window end (s)")
    ods.add_argument("--snap", default="0", help="snap to the largest peak within +- this (Hz)")
    ods.add_argument("--plane", choices=("xy", "xz", "yz"), help="plane of the rigid-motion fit (default: auto)")
    ods.add_argument("--animate", action="store_true", help="with --plot: also write an animated GIF")
    ods.set_defaults(func=run_ods)

    wire = subparsers.add_parser("wire-id", help="wire stiffness and damping of section 4.2, eq. (4.10)")
    wire.add_argument("--f-a", default="26.5 Hz", help="resonance of take A (Hz)")
    wire.add_argument("--f0", "--f-b", dest="f_b", default="39.4 Hz", help="resonance of take B (Hz)")
    wire.add_argument("--f1", default="38.5 Hz", help="lower half-power point of take B (Hz)")
    wire.add_argument("--f2", default="40.7 Hz", help="upper half-power point of take B (Hz)")
    wire.add_argument("--mass", default="10 kg", help="suspended mass, with its unit (default 10 kg)")
    wire.add_argument("--length-b", default="0.33 m", help="wire length of take B, with its unit (default 0.33 m)")
    wire.add_argument("--length-a", help="wire length of take A, with its unit, if known: fits a series compliance")
    wire.add_argument("--length", default="0.57 m", help="rig wire length to evaluate, with its unit (default 0.57 m)")
    wire.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    wire.set_defaults(func=run_wire)


def _load(args):
    from calib.data.dataset import load_dataset

    return load_dataset(args.dataset, require_all_channels=not args.partial)


def _window(args):
    t0 = None if args.t_start is None else quantity(args.t_start, "s", "--t-start")
    t1 = None if args.t_end is None else quantity(args.t_end, "s", "--t-end")
    return t0, t1


def run_import(args) -> int:
    from calib.data.dataset import OperatingCondition, save_dataset
    from calib.data.lab_import import import_lab_files

    condition = OperatingCondition(positive_quantity(args.pressure, "Pa", "--pressure"),
                                   positive_quantity(args.speed, "m/s", "--speed"))
    rate = None if args.sample_rate is None else quantity(args.sample_rate, "Hz", "--sample-rate")
    made = import_lab_files(args.files, condition=condition, mapping=args.map, coordinates=args.coordinates,
                            sample_rate=rate)
    sidecar = save_dataset(made.dataset, args.out)
    ds = made.dataset
    as_named = [c for c in made.columns if c.channel and c.header.split("[")[0].split("(")[0].strip() == c.channel]
    lines = [f"  {c.header!r} -> {c.channel or 'dropped'}" + (f" [{c.unit}]" if c.unit and c.channel else "")
             for c in made.columns if c not in as_named]
    if as_named:
        lines.insert(0, f"  {len(as_named)} columns named as Table 3.1 / t, taken as they are "
                        f"({', '.join(sorted({c.unit or '-' for c in as_named}))})")
    lines.append(f"wrote {sidecar}: {len(ds.channels)} channels, {ds.n_samples} samples at {ds.sample_rate:g} Hz "
                 f"({ds.duration:.4g} s); positions {ds.provenance['positions'] if 'positions' in ds.provenance else '-'}")
    lines.append(f"next: calib data show {args.out} --partial ; calib data frf {args.out} --partial")
    emit(args, {"dataset": str(args.out), **made.to_dict()}, "\n".join(lines))
    return 0


def run_frf(args) -> int:
    from calib.tasks.measured_targets import frf_report

    ds = _load(args)
    t0, t1 = _window(args)
    rep = frf_report(ds, segment_s=quantity(args.segment, "s", "--segment"), f_max=quantity(args.f_max, "Hz", "--f-max"),
                     t_start=t0, t_end=t1, plot_dir=args.plot, targets_out=args.targets, name=args.name,
                     source=f"calib data frf {args.dataset}")
    lines = [f"FRF F -> {len(rep.frf.channels)} acceleration channels, resolution {rep.frf.resolution_hz:.3g} Hz:",
             f"{'f [Hz]':>9s} {'coherence':>9s}  ODS"]
    for r in rep.resonances:
        kind = r.ods_kind or f"no ODS ({r.ods_note})"
        pick = " <- mode A" if r is rep.mode_a else " <- mode B" if r is rep.mode_b else ""
        lines.append(f"{r.frequency_hz:9.2f} {r.coherence:9.2f}  {kind}"
                     + (f", rotation ratio {r.rotation_ratio:.2f}" if r.rotation_ratio is not None else "") + pick)
    lines += [f"note: {n}" for n in rep.notes]
    if rep.target_file:
        lines.append(f"wrote {rep.target_file}: " + ", ".join(f"{t['name']} {t['value']} +- {t['uncertainty']}"
                                                             for t in rep.targets))
    lines += [f"plot: {p}" for p in rep.plots]
    emit(args, rep.to_dict(), "\n".join(lines))
    return 0


def run_targets(args) -> int:
    from calib.tasks.measured_targets import dataset_feature_targets

    made = dataset_feature_targets(args.datasets, args.out, name=args.name, features=args.features)
    emit(args, made.to_dict(), f"wrote {made.out}: {len(made.targets)} targets from {len(made.datasets)} dataset(s)")
    return 0


def run_show(args) -> int:
    from calib.data.overview import dataset_overview

    view = dataset_overview(_load(args), plot_dir=args.plot)
    ds, ss, mu = view.dataset, view.stick_slip, view.static_friction
    lines = [f"{args.dataset}: {ds.n_samples} samples at {ds.sample_rate:g} Hz ({ds.duration:.4g} s), "
             f"{ds.condition.brake_pressure / 1e5:g} bar, {ds.condition.ramp_speed * 1e3:g} mm/s",
             f"channels ({len(ds.channels)}): {' '.join(ds.channel_names)}"]
    if ss:
        lines.append(f"stick-slip from F: {ss['frequency_hz']:.4g} Hz, {ss['n_cycles']} cycles"
                     if ss["has_stick_slip"] else f"stick-slip from F: none ({ss['reason']})")
    if mu:
        lines.append(f"static friction (eq. 4.10): mu_s = {mu['mu_s_mean_peak']:.4f} at the mean peak force "
                     f"{mu['mean_peak_force_n']:.5g} N, {mu['mu_s_max']:.4f} at the largest")
    lines += [f"provenance {k}: {v}" for k, v in ds.provenance.items()] + [f"plot: {p}" for p in view.plots]
    emit(args, {"dataset": str(args.dataset), **view.to_dict()}, "\n".join(lines))
    return 0


def run_spectrum(args) -> int:
    from calib.data.channel_spectrum import channel_spectrum

    ds = _load(args)
    t0, t1 = _window(args)
    res = channel_spectrum(ds, args.channel, t_start=t0, t_end=t1, f_max=quantity(args.f_max, "Hz", "--f-max"),
                           band_pass=not args.no_filter, plot_dir=args.plot)
    text = [f"{args.channel}: resolution {res.spectrum.resolution_hz:.4g} Hz, peaks (of a stick-slip run these sit on "
            f"stick-slip harmonics, not on the modes: 'calib data frf {args.dataset}' gives the resonances):"]
    text += [f"  {p.frequency_hz:9.3f} Hz  {p.amplitude:.4g}" for p in res.peaks]
    if res.frf is not None:
        text.append(f"resonances from the F -> acceleration FRF (resolution {res.frf.resolution_hz:.3g} Hz): "
                    + ", ".join(f"{p.frequency_hz:.2f} Hz" for p in res.frf.peaks))
    text += [f"plot: {p}" for p in res.plots]
    emit(args, res.to_dict(), "\n".join(text))
    return 0


def run_ods(args) -> int:
    from calib.data.ods import ods_report
    from calib.present.display import display_units

    ds = _load(args)
    frequency = quantity(args.freq, "Hz", "--freq")
    t0, t1 = _window(args)
    rep = ods_report(ds, frequency, t_start=t0, t_end=t1,
                     snap_to_peak_hz=quantity(args.snap, "Hz", "--snap"),
                     plane=tuple(args.plane) if args.plane else None, plot_dir=args.plot, animate=args.animate)
    res, m = rep.result, rep.result.motion
    text = [f"ODS at {res.frequency_hz:.4g} Hz (asked {res.requested_frequency_hz:g}, resolution "
            f"{res.resolution_hz:.3g} Hz): {m.kind} in {''.join(m.plane)}, rotation ratio {m.rotation_ratio:.3g}, "
            f"rigid fraction {m.rigid_fraction:.3f}, complexity {res.complexity:.3g}"]
    text += ods_displacement_lines(res, display_units())
    text += [f"plot: {p}" for p in rep.plots]
    emit(args, rep.to_dict(), "\n".join(text))
    return 0


def ods_displacement_lines(res, display) -> list[str]:
    """The pivot and the displacement amplitude per sensor and axis (x, y, z labelled; "-" for an axis
    the dataset does not have), in the engineer's length unit (mm; ``--json`` stays in m)."""
    from calib.data.ods import AXES

    m = res.motion
    unit = display.unit("m")
    lines = []
    if m.pivot is not None:
        lines.append(f"pivot ({m.plane[0]}, {m.plane[1]}) = ({display.text(m.pivot[0], 'm', 5)}, "
                     f"{display.text(m.pivot[1], 'm', 5)})")
    lines.append(f"displacement amplitude |u| per sensor, {unit}:")
    width = 10
    lines.append("  sensor " + "".join(f"{a:>{width}s}" for a in AXES))
    for i, (s, u) in enumerate(zip(res.sensors, res.displacement)):
        seen = [True] * len(AXES) if res.observed is None else res.observed[i]
        cells = [f"{display.value(abs(v), 'm'):{width}.3g}" if ok else f"{'-':>{width}s}" for v, ok in zip(u, seen)]
        lines.append(f"  {s:6s} " + "".join(cells))
    return lines


def run_wire(args) -> int:
    from calib.data.wire import identify_wire

    length_a = None if args.length_a is None else quantity(args.length_a, "m", "--length-a")
    wire = identify_wire(quantity(args.f_a, "Hz", "--f-a"), quantity(args.f_b, "Hz", "--f-b"),
                         quantity(args.f1, "Hz", "--f1"), quantity(args.f2, "Hz", "--f2"),
                         mass=quantity(args.mass, "kg", "--mass"), length_b=quantity(args.length_b, "m", "--length-b"),
                         length_a=length_a, length=quantity(args.length, "m", "--length"))
    k, c, length = wire.stiffness, wire.damping, wire.length
    text = "\n".join([
        f"omega_0,B = {k.omega_b:.2f} rad/s, k_B = {k.k_b:.4g} N/m, k_A = {k.k_a:.4g} N/m",
        f"k L = A E = {k.axial_stiffness:.4g} N  (eq. 4.5: k_x = {k.axial_stiffness:.3g} / L_x)"
        + ("" if length_a else f"; take A implies L_A = {k.length_a:.4f} m"),
        f"eta_0 = {c.eta:.5f}; gamma_x = {c.gamma_coefficient:.2f} L_x^-0.5 N s/m "
        f"(printed 25.08 is eta*sqrt(AE) = {c.printed_coefficient:.2f}: the mass is missing)",
        f"at L = {length:g} m: k = {k.stiffness(length):.4g} N/m, gamma = {c.damping(length):.4g} N s/m",
        f"eq. 4.10 static friction mu_s = {wire.mu_s:.4f} (printed 0.34)"])
    emit(args, wire.to_dict(), text)
    return 0


def run_generate(args) -> int:
    from calib.data.dataset import OperatingCondition
    from calib.data.synthetic import write_synthetic_dataset

    if args.rig is not None and args.synthetic:
        raise InputError("calib data generate", "takes either a RIG file or --synthetic", args.rig,
                         "drop one of them")
    if args.rig is not None:
        return _generate_rig(args)
    if not args.synthetic:
        raise InputError("calib data generate", "needs a RIG file or --synthetic", None, "add --synthetic")
    if args.effects or args.effects_file:
        raise InputError("--effect/--effects", "act on a simulated RIG, not on --synthetic data",
                         args.effects or args.effects_file, "give a RIG file instead of --synthetic")
    condition = OperatingCondition(positive_quantity(args.pressure or "8 bar", "Pa", "--pressure", args.si),
                                   positive_quantity(args.speed, "m/s", "--speed", args.si))
    made = write_synthetic_dataset(args.out, stick_slip_frequency=positive_quantity(args.stick_slip, "Hz", "--stick-slip"),
                                   duration=positive_quantity(args.duration, "s", "--duration"), condition=condition,
                                   seed=args.seed)
    ds, truth = made.dataset, made.truth
    emit(args, made.to_dict(), f"wrote {made.sidecar} ({ds.n_samples} samples, true stick-slip "
                               f"{truth.stick_slip_frequency_hz:.4g} Hz, modes "
                               + ", ".join(f"{m.frequency_hz:g} Hz" for m in truth.modes) + ")")
    return 0


def _generate_rig(args) -> int:
    """``calib data generate RIG``: the rig simulation at the given pressure and speed, as a dataset."""
    from calib.data.dataset import OperatingCondition
    from calib.common.effect_specs import load_effects_file, parse_effect_option
    from calib.tasks.simulation import simulate_rig_dataset
    from model.rig.spec.load import load_rig

    effects = tuple(parse_effect_option(e) for e in args.effects)
    if args.effects_file:
        effects += load_effects_file(args.effects_file)
    if args.pressure is None:
        reading = load_rig(args.rig, args.bushings or BASELINE.bushings).chamber.reading()
        if reading is None:
            raise InputError("--pressure", "is needed: the rig file's chamber gives no pressure", None,
                             'give --pressure "8 bar"')
        pressure = reading
    else:
        pressure = positive_quantity(args.pressure, "Pa", "--pressure", args.si)
    condition = OperatingCondition(pressure, positive_quantity(args.speed, "m/s", "--speed", args.si))
    duration = positive_quantity(args.duration, "s", "--duration")
    sim = simulate_rig_dataset(rig_selection(args), condition, duration=duration, friction=args.friction,
                               cutoff_hz=quantity(args.cutoff, "Hz", "--cutoff"), out=args.out, seed=args.seed,
                               progress=stderr_progress(), effects=effects)
    out = {"dataset": sim.files["dataset"], "summary": sim.files["summary"],
           "parameter_set": sim.parameter_set, "applied": list(sim.applied),
           "brake_pressure_pa": condition.brake_pressure, "ramp_speed_m_per_s": condition.ramp_speed,
           "stick_slip_frequency_hz": sim.stick_slip_frequency_hz,
           "simulation_rod_force_stick_slip_frequency_hz": sim.stick_slip_frequency_rod_force_hz,
           "dataset_rod_force_stick_slip_frequency_hz": sim.dataset_stick_slip_frequency_rod_force_hz}
    f = out["stick_slip_frequency_hz"]
    wrote = (f"wrote {out['dataset']} (simulated {duration:g} s at {condition.brake_pressure / 1e5:g} bar, "
             f"{condition.ramp_speed * 1e3:g} mm/s; stick-slip " + (f"{f:.4g} Hz" if f is not None else "none")
             + f"); summary {out['summary']}")
    emit(args, out, "\n".join(echo_applied(sim.applied) + [wrote]))
    return 0
