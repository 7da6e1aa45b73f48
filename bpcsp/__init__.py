"""bpcsp: back-projective priming for 3-D model-based object recognition.

Find simple man-made objects (outlets, light switches, wall plates) and their full
3-D pose from one calibrated camera, guided by what the robot knows about the scene.
Thesis: *Back-Projective Priming: Toward Efficient 3d Model-based Object Recognition
via Preemptive Top-down Constraints*.
"""

from .errors import BpcspError, FrameLookupError, InputError
from .geometry import Camera, FrameTree, Pose, PoseArray
from .model import ObjectModel

__version__ = "0.1.0"

__all__ = ["Pose", "PoseArray", "FrameTree", "Camera", "ObjectModel", "BpcspError",
           "InputError", "FrameLookupError", "__version__"]
