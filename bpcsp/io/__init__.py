"""File formats: camera_info YAML, images, detections JSON/JSONL; streams of stamped frames
(ROS 1/2 bags, video, stamped manifests)."""

from ._bag_writer import BagWriter
from ._camera_info import camera_info_dict, load_yaml, read_camera_info, write_camera_info
from ._frame import Frame
from ._image import read_image, to_gray
from ._sources import Source, open_source, parse_stamped_pose

__all__ = ["read_camera_info", "write_camera_info", "camera_info_dict", "load_yaml",
           "read_image", "to_gray", "Frame", "Source", "open_source", "parse_stamped_pose",
           "BagWriter"]
