# Duplex receptacle cover plate, as the thesis models it (4.1): a rectangle of four
# points and four edges, 3 in wide and 4.75 in tall: the plate's outline where it meets
# the wall (its nominal size), 6 mm behind the front face. Frame: origin at the centre of
# the front face, X out of the wall into the room, Z up (DESIGN.md section 2).
name: outlet_cover
description: Single-gang duplex outlet cover plate (thesis model, 3 in x 4.75 in)
rectangle: {width: 3 in, height: 4.75 in, at: back}   # outline at the wall
thickness: 6 mm          # how far the plate stands out of the wall
appearance:              # rendering hints for bpcsp.synth; the engine ignores them
  bevel: 4 mm            # width of the bevelled rim around the flat face
  sockets:               # two duplex sockets, centres relative to the plate centre
    - {y: 0 in, z: 0.78 in, width: 1.35 in, height: 1.15 in}
    - {y: 0 in, z: -0.78 in, width: 1.35 in, height: 1.15 in}
# Verification after the outline fit (bpcsp.features.verify_inner_features): measured
# top-down where the fit predicts them, on the front face. They match appearance above
# and a real NEMA 5-15 duplex cover: two receptacle faces (a 1.35 in circle with flats
# 1.15 in apart), recessed and darker than the plate, 1.56 in apart, and the centre screw.
inner_features:
  - {name: socket_top, kind: duplex, centre: [0 in, 0.78 in], size: [1.35 in, 1.15 in], polarity: darker}
  - {name: socket_bottom, kind: duplex, centre: [0 in, -0.78 in], size: [1.35 in, 1.15 in], polarity: darker}
  - {name: screw, kind: circle, centre: [0 in, 0 in], size: 0.28 in, polarity: either}
