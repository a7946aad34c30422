"""The thesis case with two effects (issue 17 item 5): pairs of library candidates fitted jointly to the
published 25 Hz / 41 Hz (modes labelled by shape alone: A translational, B rotational) with f_ss = 3.49 Hz
checked by driven runs, and, between the pairs that meet the numbers at physically possible amounts, the
measurements that would decide: the shapes of modes A and B at the ODS accelerometers (MAC) and f_ss at
other conditions.

Run: ``python bench/thesis_pairs.py [--json FILE]`` (calib.gap.three_numbers.fit_target_pairs).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

PROBES = ((8e5, 8e-3), (8e5, 2e-3), (6e5, 4e-3), (10e5, 4e-3))
ODS = ("a1", "a2", "a3", "a4", "a5", "a6", "a7", "a8")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", default="targets/rig_4mms_8bar.toml")
    ap.add_argument("--json", help="write the pairs and separations here")
    ap.add_argument("--max-separate", type=int, default=4)
    args = ap.parse_args(argv)
    from calib.gap import three_numbers as T
    from calib.gap.candidates import select_candidates
    from calib.gap.compare import floor
    from model.rig.modes import mac
    from model.rig.spec.load import load_rig

    base, fits = T.fit_target_pairs(args.targets, progress=True)
    tg = base["targets"]
    print("baseline (thesis-calibrated bushings, shape labels): " + ", ".join(f"{k} {v:.3f}" for k, v in
                                                                               base["baseline"].items()))
    print("targets: " + ", ".join(f"{k} {v[0]:.3g} +- {v[1]:.2g}" for k, v in tg.items()))
    print(f"{'pair':40s} {'amounts':58s} {'A':>6s} {'B':>6s} {'f_ss':>5s}  z(A,B,f_ss)        meets  bound")
    for r in fits:
        amt = ", ".join(f"{k.split('.', 1)[1]} {v:.4g}" for k, v in r.parameters.items()
                        if not k.endswith("damping") and not k.endswith("rotational_stiffness"))
        f = r.features
        zs = ",".join(f"{r.z.get(k, math.nan):+.1f}" for k in ("mode_a_frequency", "mode_b_frequency",
                                                             "stick_slip_frequency"))
        print(f"{'+'.join(r.names):40s} {amt[:58]:58s} {f.get('mode_a_frequency', math.nan):6.2f} "
              f"{f.get('mode_b_frequency', math.nan):6.2f} {f.get('stick_slip_frequency', math.nan):5.2f}  {zs:18s} "
              f"{'yes' if r.meets else 'no':5s}  {','.join(r.at_bound) or '-'}"
              + (f"  ambiguous {','.join(r.ambiguous)}" if r.ambiguous else "") + (f"  {r.note}" if r.note else ""))
    ok = [r for r in fits if r.meets and not r.at_bound][:args.max_separate]
    print(f"meet every number within 2 sigma with both labels unambiguous, no amount on its bound: {len(ok)} "
          f"of {len(fits)} pairs" + (": " + "; ".join("+".join(r.names) for r in ok) if ok else ""))
    doc = {"baseline": base["baseline"], "pairs": [r.to_dict() for r in fits], "separating": []}
    if len(ok) >= 2:
        spec = load_rig("thesis", "thesis-calibrated")
        cands = {c.name: c for c in select_candidates(spec, list(T.PAIR_POOL))}

        def effects(r):
            out = []
            for n, s in zip(r.names, r.s):
                c = cands[n]
                e = c.at(np.r_[s, np.zeros(c.n_directions - 1)])
                if e is not None:
                    out.append(e)
            return tuple(out)

        from model.rig.compile import compile_rig

        chans = list(compile_rig(spec).sensor_channels)
        idx = [i for i, ch in enumerate(chans) if ch.split(".")[0] in ODS]
        shapes = {r.names: T.shape_labels(spec, effects(r)) for r in ok}
        probes = {(r.names, p, v): T._time_effects(spec, "switch", effects(r), 2, p, v) for r in ok for p, v in PROBES}
        seps = []
        for i, a in enumerate(ok):
            for b in ok[i + 1:]:
                for L in ("A", "B"):
                    m = mac(shapes[a.names][L][3][idx], shapes[b.names][L][3][idx])
                    seps.append({"pairs": ["+".join(a.names), "+".join(b.names)], "measurement": f"mode {L} ODS shape",
                                 "mac": m})
                for p, v in PROBES:
                    ma, sa = probes[(a.names, p, v)]
                    mb, sb = probes[(b.names, p, v)]
                    k = "stick_slip_frequency"
                    if k in ma and k in mb:
                        s = math.sqrt(np.nan_to_num(sa[k]) ** 2 + np.nan_to_num(sb[k]) ** 2 + floor(k, ma[k]) ** 2
                                      + tg[k][1] ** 2)
                        seps.append({"pairs": ["+".join(a.names), "+".join(b.names)],
                                     "measurement": f"f_ss at {p / 1e5:g} bar, {v * 1e3:g} mm/s", "a": ma[k], "b": mb[k],
                                     "difference_sigma": abs(ma[k] - mb[k]) / s})
        print("between them (MAC of the labelled mode's shape at a1..a8; f_ss difference in sigma: both runs' spread, "
              "the model-form floor and the target's own 0.12 Hz):")
        for s in seps:
            what = f"MAC {s['mac']:.3f}" if "mac" in s else f"{s['a']:.3f} vs {s['b']:.3f} Hz, {s['difference_sigma']:.1f} sigma"
            print(f"  {s['pairs'][0]} vs {s['pairs'][1]}: {s['measurement']}: {what}")
        doc["separating"] = seps
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
