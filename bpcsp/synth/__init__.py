"""Scene synthesizer for the thesis test protocol (thesis 5.3-5.4), with exact ground truth.

A flat white prop wall with a baseboard on a textured floor, an outlet cover (green or
white, bevelled, with duplex sockets) 12 in above the floor, four red tracking balls,
optional tape and index-card decoys, three overhead lamps with cast shadows; seen by the
thesis robot's camera (URDF, 0.5 m, 15 deg down) from 0/45/85 degrees and 1.5-2.25 m.
Beyond the protocol: rooms (furniture, clutter, trim, other plates), wall variants
without baseboard contrast, wall-less floors (:mod:`._room`), a raised switch view and a
wider distorting lens (:func:`lens_camera`).

>>> from bpcsp.synth import make_scene, render_scene
>>> image, gt = render_scene(make_scene("easy", 45, 2.0, 0, seed=0))  # doctest: +SKIP
"""

from ._dataset import write_dataset
from ._render import ground_truth, render_linear, render_scene
from ._scene import (ALL_SCENARIOS, FAMILIES, LENSES, NOWALL_SCENARIOS, ROOM_SCENARIOS,
                     SCENARIOS, WALL_SCENARIOS, Scene, default_camera, image_rng, lens_camera,
                     make_scene)
from ._sequence import (SEQUENCE_KINDS, SEQUENCE_SCENARIOS, Sequence, make_sequence,
                        render_sequence, sequence_truth, truth_path, write_sequence_bag,
                        write_sequence_video)

__all__ = ["make_scene", "render_scene", "write_dataset", "ground_truth", "render_linear",
           "Scene", "image_rng", "default_camera", "lens_camera", "SCENARIOS", "FAMILIES",
           "ROOM_SCENARIOS", "WALL_SCENARIOS", "NOWALL_SCENARIOS", "ALL_SCENARIOS", "LENSES",
           "Sequence", "make_sequence", "render_sequence", "sequence_truth",
           "write_sequence_bag", "write_sequence_video", "truth_path", "SEQUENCE_KINDS",
           "SEQUENCE_SCENARIOS"]
