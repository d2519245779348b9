"""ament_flake8 over the package sources, as ament_python packages run it."""

import os

from ament_flake8.main import main_with_errors
import pytest
from support import ROOT


#: The package's own Python files; build/, install/, log/ and .venv/ are not sources.
SOURCES = ['thickwrap_ros', 'test', 'launch', 'setup.py']


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=[os.path.join(ROOT, p) for p in SOURCES])
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
