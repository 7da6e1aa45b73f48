# Standard single-gang toggle switch wall plate: 2.75 in wide, 4.5 in tall.
name: switch_plate
description: Single-gang toggle switch wall plate (standard size, 2.75 in x 4.5 in)
rectangle: {width: 2.75 in, height: 4.5 in, at: back}  # outline at the wall
thickness: 6 mm
# What the camera sees of the outline (bpcsp.model docstring; see outlet_cover.yaml):
# the rim, the flat face inset by 4 mm, 6 mm out of the wall.
bevel: 4 mm
# Light and shade, outward positive, for room light from above. At 48 in a switch is
# ~1.2 m below the ceiling, so a fixture 1.2-1.7 m out lights it from ~35-45 deg off the
# wall normal: the top rim shines (seen mid-rim, -bevel/2); the shadow below reaches
# thickness * tan(35-45 deg) - bevel = 0-2 mm past the outline (1.5 mm); ~1 mm side
# shadows from fixtures to either side.
outline_band: {top: -2 mm, bottom: 1.5 mm, sides: 1 mm}
appearance:
  bevel: 4 mm            # the renderer's rim (the same as the model's bevel above)
  toggle: {y: 0 in, z: 0 in, width: 0.4 in, height: 0.95 in}
# Verification after the outline fit (bpcsp.features.verify_inner_features): the two long
# sides of the toggle's opening (0.4 in x 0.95 in; inside them the opening is dark, the
# lever standing out of it hides its top or bottom end, so the ends are not declared) and
# the two screws 2.375 in apart, as on a standard single-gang toggle plate and as
# bpcsp.synth renders it. A segment's polarity is that of its side towards the plate centre.
inner_features:
  - {name: toggle_left, kind: segment, centre: [-0.2 in, 0 in], size: [0 in, 0.95 in], polarity: darker}
  - {name: toggle_right, kind: segment, centre: [0.2 in, 0 in], size: [0 in, 0.95 in], polarity: darker}
  - {name: screw_top, kind: circle, centre: [0 in, 1.1875 in], size: 0.28 in, polarity: either}
  - {name: screw_bottom, kind: circle, centre: [0 in, -1.1875 in], size: 0.28 in, polarity: either}
