"""The thesis's test protocol (thesis 5.3-5.4): the one definition of its constants.

The renderer (:mod:`bpcsp.synth`) draws these scenarios at these angles and distances;
the experiment, the tables and the bench (:mod:`bpcsp.evaluate`) import them from here.
Nothing here imports anything, so every layer may use it.
"""

__all__ = ["THESIS_SCENARIOS", "FAMILIES", "ROOM_SCENARIOS", "WALL_SCENARIOS",
           "NOWALL_SCENARIOS", "ALL_SCENARIOS", "THESIS_ANGLES_DEG", "THESIS_DISTANCES_M",
           "THESIS_REPEATS"]

#: The thesis's five wall configurations (thesis 5.3, figure 5.3), in the tables' order.
THESIS_SCENARIOS: tuple[str, ...] = ("easy", "decoy", "low-contrast", "occlusion", "challenge")
#: Extra families beyond the thesis protocol (``switch-high``: the switch family seen by a
#: camera raised to about 1.1 m and pitched up, the floor line out of view).
FAMILIES: tuple[str, ...] = ("switch", "switch-high")
#: Rooms instead of the prop wall (issue 16), built by :mod:`bpcsp.synth._room`: a real
#: room wall with furniture, clutter, trim and other plates (``room`` mixes them all).
ROOM_SCENARIOS: tuple[str, ...] = ("room", "room-furniture", "room-clutter", "room-plates")
#: Room walls without the prop wall's baseboard contrast (issue 13).
WALL_SCENARIOS: tuple[str, ...] = ("wall-nobase", "wall-samecolour", "wall-darkfloor",
                                   "wall-darkwall")
#: No wall in view: a bare floor, a floor with a poster board's long edge (issue 13).
NOWALL_SCENARIOS: tuple[str, ...] = ("nowall-floor", "nowall-card")
#: Every scenario the renderer knows, in the order tables list them.
ALL_SCENARIOS: tuple[str, ...] = (THESIS_SCENARIOS + FAMILIES + ROOM_SCENARIOS
                                  + WALL_SCENARIOS + NOWALL_SCENARIOS)
#: Viewing angles (degrees) of thesis 5.4.
THESIS_ANGLES_DEG: tuple[int, ...] = (0, 45, 85)
#: Camera-to-wall distances (metres) of thesis 5.4.
THESIS_DISTANCES_M: tuple[float, ...] = (1.5, 1.75, 2.0, 2.25)
#: Images per position in the thesis (the quick data set takes one).
THESIS_REPEATS: int = 10
