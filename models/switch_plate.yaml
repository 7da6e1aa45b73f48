# Standard single-gang toggle switch wall plate: 2.75 in wide, 4.5 in tall.
name: switch_plate
description: Single-gang toggle switch wall plate (standard size, 2.75 in x 4.5 in)
rectangle: {width: 2.75 in, height: 4.5 in, at: back}  # outline at the wall
thickness: 6 mm
appearance:
  bevel: 4 mm
  toggle: {y: 0 in, z: 0 in, width: 0.4 in, height: 0.95 in}
