"""Rooms whose outlet cover is swapped for another plate: shared by the plate-check
tests."""

from __future__ import annotations

import dataclasses

from bpcsp.synth import make_scene
from bpcsp.synth._room import COVERS, _plate_model, _wall_plate
from bpcsp.synth._scene import OUTLET_HEIGHT


def swapped(kind, angle, seed, scenario="room", distance=1.75):
    """A room scene whose outlet cover is replaced by another plate (a data jack, a
    blank plate, a decora switch) at the cover's place: 12 in, on the wall."""
    sc = make_scene(scenario, angle, distance, 0, seed=seed)
    cover = sc.objects[0]
    _, prim = _wall_plate("decoy_here", _plate_model(kind), 0.0, OUTLET_HEIGHT,
                          COVERS["white"], group="outlet")
    prims = [prim if p is cover["prim"] else p for p in sc.primitives]
    return dataclasses.replace(sc, primitives=prims, objects=[dict(cover, prim=prim)])
