"""File formats: YAML, camera_info, images, camera poses, manifests, the detection record;
streams of stamped frames (ROS 1/2 bags, video, stamped manifests) and a bag writer."""

from ._bag_writer import BagWriter
from ._camera_info import camera_info_dict, load_yaml, read_camera_info, write_camera_info
from ._camera_pose import parse_camera_pose
from ._frame import Frame
from ._image import read_image
from ._record import (RECORD_KEYS, detection_record, output_line, rejected_record,
                      wall_record)
from ._sources import Source, open_source, parse_stamped_pose

__all__ = ["read_camera_info", "write_camera_info", "camera_info_dict", "load_yaml",
           "read_image", "parse_camera_pose", "output_line", "detection_record", "wall_record",
           "rejected_record", "RECORD_KEYS", "Frame", "Source", "open_source",
           "parse_stamped_pose", "BagWriter"]
