"""ament_pep257 over the package sources, as ament_python packages run it."""

import os

from ament_pep257.main import main
import pytest
from support import ROOT


SOURCES = ['thickwrap_ros', 'test', 'launch', 'setup.py']


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=[os.path.join(ROOT, p) for p in SOURCES])
    assert rc == 0, 'Found code style errors / warnings'
