import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

#: Figures drawn for a person to look at during this run.
_FIGURES = []


@pytest.fixture(scope='session')
def figure_dir(tmp_path_factory):
    """Return ``$THICKWRAP_FIGURE_DIR`` (created if needed), or else a temporary directory."""
    path = os.environ.get('THICKWRAP_FIGURE_DIR')
    if path:
        os.makedirs(path, exist_ok=True)
        return path
    return str(tmp_path_factory.mktemp('figures'))


@pytest.fixture()
def save_figure(figure_dir):
    """Save a matplotlib figure as ``<figure_dir>/<name>``, print and return its path."""

    def save(fig, name, **kwargs):
        path = os.path.join(figure_dir, name)
        fig.savefig(path, **kwargs)
        _FIGURES.append(path)
        print(f'figure: {path}')
        return path

    return save


def pytest_terminal_summary(terminalreporter):
    if _FIGURES:
        terminalreporter.write_sep('-', 'figures (THICKWRAP_FIGURE_DIR)')
        for path in _FIGURES:
            terminalreporter.write_line(path)


@pytest.fixture()
def cli():
    """Run ``python -m thickwrap_ros ARGS`` from the repository; return the finished process."""
    import subprocess

    def run(*args, timeout=600, **kwargs):
        return subprocess.run([sys.executable, '-m', 'thickwrap_ros', *map(str, args)],
                              capture_output=True, text=True, timeout=timeout, cwd=ROOT,
                              **kwargs)

    return run


@pytest.fixture(scope='session')
def thesis():
    """Return the thesis preset (``config/deltoid.yaml``), checked as the node checks it."""
    from thickwrap_ros.model.presets import load_model, thesis_config_path

    return load_model(thesis_config_path())


@pytest.fixture(scope='session')
def shoulder():
    """Return the default preset (``config/shoulder.yaml``), checked as the node checks it."""
    from thickwrap_ros.model.presets import default_config_path, load_model

    return load_model(default_config_path())
