# The residential scene ontology: entity kinds, their models and the relations between
# them (thesis 4.1 and chapter 7). Quantities may carry units; bare numbers are metres
# and radians. Loaded and validated by bpcsp.constraints.Ontology.
name: residential
entities:
  floor:
    kind: plane
    description: The floor; base_link's z = 0 plane, known from the robot (proprioception).
    known: true

  wall:
    kind: plane
    description: A flat wall standing on the floor; its frame has X the normal into the room, Z up, origin on the front plane at floor height.
    relations:
      - perpendicular_to: floor
      - stands_on: floor
      - faces: camera

  baseboard:
    kind: strip
    description: Trim along the foot of a wall; its top edge runs parallel to the floor.
    relations:
      - on: wall
      - height_above: {of: floor, value: 3.5 in, tolerance: 2.5 in}

  outlet:
    kind: object
    model: outlet_cover
    description: Duplex receptacle cover plate; the thesis's target (12 in ± 1 in to its centre).
    relations:
      - on: wall
      - height_above: {of: floor, value: 12 in, tolerance: 1 in}
      - faces: camera

  light_switch:
    kind: object
    model: switch_plate
    description: >
      Toggle switch wall plate. Common US residential practice puts the centre of the box
      44-48 in above the finished floor (ADA limits the operable part to 48 in); we take
      48 in ± 4 in.
    relations:
      - on: wall
      - height_above: {of: floor, value: 48 in, tolerance: 4 in}
      - faces: camera

  door:
    kind: opening
    description: Placeholder for a door in a wall (no model yet).
    relations:
      - on: wall
      - stands_on: floor

  window:
    kind: opening
    description: Placeholder for a window in a wall (no model yet).
    relations:
      - on: wall
