# A rectangular programmable thermostat, defined only in YAML (no code): 5.5 in wide,
# 3.5 in tall, its housing standing 20 mm out of the wall. The model is the housing's
# outline where it meets the wall (at: back), `thickness` behind the front face; the
# frame is the bundled models' (DESIGN.md section 2): origin at the centre of the front
# face, X out of the wall into the room, Z up, +Y to the viewer's right.
name: thermostat
description: Programmable wall thermostat, 5.5 in x 3.5 in, 20 mm deep, tapered sides
rectangle: {width: 5.5 in, height: 3.5 in, at: back}
thickness: 20 mm
appearance:                       # rendering hints for bpcsp.synth; the engine ignores them
  albedo: [0.50, 0.50, 0.47]      # housing: warm light grey (linear RGB, 0-1)
  # The housing tapers: its flat front face is inset 16 mm from the outline at the
  # wall on every side, so its sides slope back to the wall (a wedge profile). With
  # steep sides (a small bevel) the far side's front edge, not the outline at the
  # wall, bounds the housing seen obliquely (see README.md).
  bevel: 16 mm
  panels:                         # flat regions painted on the front face
    - {y: -0.55 in, z: 0.12 in, width: 2.6 in, height: 1.2 in,          # LCD window
       albedo: [0.06, 0.08, 0.07]}
    - {y: 1.42 in, z: 0.40 in, width: 0.45 in, height: 0.30 in,         # "up" key
       albedo: [0.30, 0.30, 0.28]}
    - {y: 1.42 in, z: -0.15 in, width: 0.45 in, height: 0.30 in,        # "down" key
       albedo: [0.30, 0.30, 0.28]}
    - {y: 0.0 in, z: -0.85 in, width: 3.2 in, height: 0.18 in,          # key row
       albedo: [0.34, 0.34, 0.32]}
