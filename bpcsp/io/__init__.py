"""File formats: YAML, camera_info, images, camera poses, manifests, the detection record."""

from ._camera_info import camera_info_dict, load_yaml, read_camera_info, write_camera_info
from ._camera_pose import parse_camera_pose
from ._image import read_image
from ._files import LIMITS, MAX_PIXELS
from ._manifest import ManifestError, check_manifest_line, iter_manifest
from ._output import BatchOutput
from ._record import output_line
from ._yaml import parse_yaml

__all__ = ["read_camera_info", "write_camera_info", "camera_info_dict", "load_yaml",
           "read_image", "parse_camera_pose", "output_line", "parse_yaml", "iter_manifest",
           "check_manifest_line", "ManifestError", "BatchOutput", "LIMITS", "MAX_PIXELS"]
