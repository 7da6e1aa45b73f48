# Duplex receptacle cover plate, as the thesis models it (4.1): a rectangle of four
# points and four edges, 3 in wide and 4.75 in tall: the plate's outline where it meets
# the wall (its nominal size), 6 mm behind the front face. Frame: origin at the centre of
# the front face, X out of the wall into the room, Z up (DESIGN.md section 2).
name: outlet_cover
description: Single-gang duplex outlet cover plate (thesis model, 3 in x 4.75 in)
rectangle: {width: 3 in, height: 4.75 in, at: back}   # outline at the wall
thickness: 6 mm          # how far the plate stands out of the wall
# What the camera sees of the outline (bpcsp.model docstring; the refinement fits it,
# the pose stays that of the front-face centre). The rim: the flat face is the outline
# inset by 4 mm, 6 mm out; seen more than atan(4/6) = 34 deg off square, the face's far
# edge is the silhouette.
bevel: 4 mm
# Light and shade around the outline, outward positive, for room light from above
# (a ceiling fixture ~2 m above the plate, ~1.2-1.7 m out: 50-60 deg from the wall
# normal): the top rim faces the light and shines, its edge is seen mid-rim
# (-bevel/2 = -2 mm); the bottom rim is in shade and the plate's shadow on the wall
# reaches thickness * tan(50-60 deg) - bevel = 3-6 mm below the outline, whose lower
# edge is the edge seen (4 mm); fixtures to either side cast ~1 mm side shadows.
outline_band: {top: -2 mm, bottom: 4 mm, sides: 1 mm}
appearance:              # rendering hints for bpcsp.synth; the engine ignores them
  bevel: 4 mm            # the renderer's rim (the same as the model's bevel above)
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
