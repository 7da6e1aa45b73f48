"""File formats: YAML (safe, bounded), camera_info, images (header first), camera poses,
manifests, batch output, the detection record; streams of stamped frames (ROS 1/2 bags,
video, stamped manifests) and a bag writer."""

from ._bag_writer import BagWriter
from ._camera_info import camera_info_dict, load_yaml, read_camera_info, write_camera_info
from ._camera_pose import parse_camera_pose
from .._files import LIMITS, MAX_PIXELS
from ._frame import Frame
from ._image import read_image
from ._manifest import (MANIFEST_ERROR_KEY, ManifestError, check_manifest_line, iter_manifest,
                        manifest_error, read_jsonl, read_manifest)
from ._output import BatchOutput
from ._record import (RECORD_KEYS, detection_record, output_line, rejected_record,
                      wall_record)
from ._sources import Source, open_source, parse_stamped_pose
from ._yaml import parse_yaml

__all__ = ["read_camera_info", "write_camera_info", "camera_info_dict", "load_yaml",
           "parse_yaml", "read_image", "parse_camera_pose", "output_line", "detection_record",
           "wall_record", "rejected_record", "RECORD_KEYS", "read_manifest", "read_jsonl",
           "manifest_error", "MANIFEST_ERROR_KEY", "iter_manifest", "check_manifest_line",
           "ManifestError", "BatchOutput", "LIMITS", "MAX_PIXELS", "Frame", "Source",
           "open_source", "parse_stamped_pose", "BagWriter"]
