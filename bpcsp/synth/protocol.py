"""The thesis's test protocol (thesis 5.3-5.4): the one definition of its constants.

The renderer (:mod:`bpcsp.synth`) draws these scenarios at these angles and distances;
the experiment, the tables and the bench (:mod:`bpcsp.evaluate`) import them from here.
Nothing here imports anything, so every layer may use it.
"""

__all__ = ["THESIS_SCENARIOS", "FAMILIES", "ALL_SCENARIOS", "THESIS_ANGLES_DEG",
           "THESIS_DISTANCES_M", "THESIS_REPEATS"]

#: The thesis's five wall configurations (thesis 5.3, figure 5.3), in the tables' order.
THESIS_SCENARIOS: tuple[str, ...] = ("easy", "decoy", "low-contrast", "occlusion", "challenge")
#: Extra families beyond the thesis protocol.
FAMILIES: tuple[str, ...] = ("switch",)
#: Every scenario the renderer knows, in the order tables list them.
ALL_SCENARIOS: tuple[str, ...] = THESIS_SCENARIOS + FAMILIES
#: Viewing angles (degrees) of thesis 5.4.
THESIS_ANGLES_DEG: tuple[int, ...] = (0, 45, 85)
#: Camera-to-wall distances (metres) of thesis 5.4.
THESIS_DISTANCES_M: tuple[float, ...] = (1.5, 1.75, 2.0, 2.25)
#: Images per position in the thesis (the quick data set takes one).
THESIS_REPEATS: int = 10
