"""3-D object models (named points, edges) loaded from ``models/*.yaml``."""

from ._object_model import (MAX_OUTLINE_BAND, ObjectModel, bundled_dir, list_bundled,
                            list_models, model_path, resolve_bundled)

__all__ = ["ObjectModel", "model_path", "bundled_dir", "list_models", "list_bundled",
           "resolve_bundled", "MAX_OUTLINE_BAND"]
