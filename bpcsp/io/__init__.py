"""File formats: camera_info YAML, images, detections JSON/JSONL."""

from ._camera_info import camera_info_dict, load_yaml, read_camera_info, write_camera_info
from ._image import read_image, to_gray

__all__ = ["read_camera_info", "write_camera_info", "camera_info_dict", "load_yaml",
           "read_image", "to_gray"]
