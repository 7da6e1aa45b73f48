# Standard single-gang toggle switch wall plate: 2.75 in wide, 4.5 in tall.
name: switch_plate
description: Single-gang toggle switch wall plate (standard size, 2.75 in x 4.5 in)
rectangle: {width: 2.75 in, height: 4.5 in, at: back}  # outline at the wall
thickness: 6 mm
appearance:
  bevel: 4 mm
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
