"""Reduced-order model of the thesis's creep-groan rig (Fransson 2016, chapters 3-6).

Pipeline (spec -> compiled model -> pure analyses)::

    spec = load_rig("thesis", bushings="thesis-calibrated")        # model.rig.spec  (frozen RigSpec)
    model = compile_rig(spec, {"bushing.B3.k.z": "900 N/mm"},       # model.rig.compile (frozen RigModel)
                        effects=(AddedMass("bearing", "disc", 0.5),))   # model.rig.effects
    result = modes(model)                                           # model.rig.modes (ModalResult)
    changed = modes(compile_rig(spec, effects=...), reference=reference_from(result, model))
                                                                    # labels follow the rig's modes
    track(result, reference_shape)                                  # MAC tracking, fails loudly
    run = simulate_rig(model, 3.0, rig_friction_law(model.spec, "switch", model.effects))   # model.rig.sim

For the time simulation built on top: use ``model.free`` (M, C, K in free coordinates z, z[0] =
disc spin relative to the knuckle), the pad friction through ``model.contacts[i]`` (slip velocity
``w @ z'``, radial ``r @ z'``, normal force ``N + k_n g @ z + c_n g @ z'``, friction on the system
``-mu(v) N w``), the wire through ``model.drive`` (tension ``k (s0 + speed t - g @ z) + c (speed -
g @ z')``, clipped at 0, acting as ``+tension * g``), sensors ``model.free.sensors @ z''`` (channels
``model.sensor_channels``) and the static start ``model.static.z``. The disc is axisymmetric and the
wire wraps on the rim, so the linear model stays valid for large spin angles.

Independent cross-check: :mod:`model.rig.crosscheck.build` builds the same spec in exudyn 1.13 (rigid
bodies, generic joints, RigidBodySpringDamper bushings, Craig-Bampton superelements, pad contacts);
:mod:`model.rig.crosscheck.modes` compares the stick modes (equal to < 1e-6 in the small-motion
linearisation) and :mod:`model.rig.crosscheck.drive` runs the driven rig with bristle friction.

Conclusions drawn from the thesis where the code uses them (details in model/rigs/thesis_rig.toml):

- Eq. (5.1): k = 1e5 "N/mm" with e = 2 must be N/mm^2 (ADAMS evaluates k*delta^e in mm): 2200 N
  then gives 0.148 mm penetration, deeper than d = 0.1 mm as sec. 5.2.3 requires. The loader checks
  the unit of k against the exponent.
- Tables 5.4 / 6.2: the rotational stiffnesses are the same numbers in N*mm/rad and N*mm/deg
  (every Table 5.4 value = Table 6.2 value * 180/pi); the thesis's calibration left them unchanged.
- Eq. (4.9): gamma = 25.08 L^-0.5 is eq. (4.7) without the 10 kg mass (eta0*sqrt(k) instead of
  eta0*sqrt(m k), which would give 79.3 L^-0.5). The rig file follows eq. (4.9) as the ADAMS model did.
- Stick is modelled as a tangential lock of both pads; ADAMS's eq. (5.2) at v = 0 is a viscous
  coupling of ~1.5 mu_s N / v_s ~ 1.9e7 N*s/m per pad, which is a lock at structural frequencies and
  explains Table 6.1's very slow overdamped row 1.
"""
