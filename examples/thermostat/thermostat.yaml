# An ontology file that adds one entity to the bundled residential ontology:
#   Ontology.load("residential", "examples/thermostat/thermostat.yaml")
# Quantities carry units and are converted to SI on load; `model:` is a path relative
# to this file (or a bundled model name).
name: thermostat
description: A wall thermostat, about 60 in above the finished floor.
entities:
  thermostat:
    kind: object
    model: thermostat_model.yaml
    description: >
      Programmable thermostat on an interior wall. Installation guides put it about
      52-60 in above the floor (away from drafts and sun); we take 60 in ± 4 in to
      its centre.
    relations:
      - on: wall
      - height_above: {of: floor, value: 60 in, tolerance: 4 in}
      - faces: camera
