"""File formats: YAML, camera_info, images, camera poses, manifests, the detection record."""

from ._camera_info import camera_info_dict, load_yaml, read_camera_info, write_camera_info
from ._camera_pose import parse_camera_pose
from ._image import read_image
from ._record import (RECORD_KEYS, detection_record, output_line, rejected_record,
                      wall_record)

__all__ = ["read_camera_info", "write_camera_info", "camera_info_dict", "load_yaml",
           "read_image", "parse_camera_pose", "output_line", "detection_record", "wall_record",
           "rejected_record", "RECORD_KEYS"]
