"""Work reused without changing a value: ObjectModel.load's name resolution kept per
name (a changed or removed file is still seen)."""

from __future__ import annotations

import numpy as np
import pytest

from bpcsp.model import ObjectModel

MODEL = """\
name: box
units: mm
rectangle: {width: %d, height: 100}
"""


def test_model_load_sees_a_changed_and_a_removed_file(tmp_path):
    from bpcsp.errors import BpcspError

    path = tmp_path / "box.yaml"
    path.write_text(MODEL % 70)
    a = ObjectModel.load(path)
    assert ObjectModel.load(str(path)) is ObjectModel.load(path)
    path.write_text(MODEL % 120)                 # another size: parsed again
    b = ObjectModel.load(path)
    assert b is not a and np.ptp(b.points[:, 1]) > np.ptp(a.points[:, 1])
    path.unlink()
    with pytest.raises((BpcspError, OSError)):
        ObjectModel.load(path)
    path.write_text(MODEL % 90)
    c = ObjectModel.load(path)
    assert c is not b and 0.08 < np.ptp(c.points[:, 1]) < 0.1
