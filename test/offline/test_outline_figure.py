"""The shoulder with its head as a measured outline against the fitted ellipse (README figure)."""

import os

import numpy as np
import pytest

from thickwrap_ros.model.presets import default_config_path, load_model

OUTLINE_CONFIG = os.path.join(os.path.dirname(default_config_path()), 'shoulder_outline.yaml')


def arm_curves(model, thetas):
    out = {}
    for m in model.muscles:
        tr = m.tracker()
        out[m.name] = np.array([tr.update(th).moment_arm for th in thetas])
    return out


def test_outline_head_moment_arms_figure(save_figure):
    """Draw docs/outline_moment_arms.png: the two heads and both muscles' arms on each."""
    matplotlib = pytest.importorskip('matplotlib', reason='the figure needs matplotlib')
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    ellipse, outline = load_model(default_config_path()), load_model(OUTLINE_CONFIG)
    j = ellipse.joint
    thetas = np.linspace(j.min_angle, j.max_angle, 111)
    a, b = arm_curves(ellipse, thetas), arm_curves(outline, thetas)
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4.5), width_ratios=(1, 1.6))
    e = ellipse.surfaces[0].build().curve(361)
    head = outline.surfaces[0]
    pts = np.reshape(head.points, (-1, 2))
    fit = head.build()
    ax0.plot(1e3 * e[:, 0], 1e3 * e[:, 1], 'k-', lw=1, label='fitted ellipse (shoulder.yaml)')
    ax0.plot(1e3 * pts[:, 0], 1e3 * pts[:, 1], '.', color='C3', ms=4,
             label=f'{len(pts)} outline points, 1 mm noise')
    c = fit.curve(361)
    ax0.plot(1e3 * c[:, 0], 1e3 * c[:, 1], '-', color='C0', lw=1.5,
             label=f'outline fit (RMS {1e3 * fit.fitted.rms:.2f} mm)')
    ax0.set_aspect('equal')
    ax0.set_xlabel('x [mm]')
    ax0.set_ylabel('y [mm]')
    ax0.legend(fontsize=7, loc='lower center')
    ax0.set_title('humeral head')
    deg = np.degrees(thetas)
    for k, name in enumerate(a):
        ax1.plot(deg, 1e3 * a[name], '-', color=f'C{k}', label=f'{name}, ellipse')
        ax1.plot(deg, 1e3 * b[name], '--', color=f'C{k}', label=f'{name}, outline')
    ax1.set_xlabel('joint angle theta [deg]')
    ax1.set_ylabel('moment arm -dl/dtheta [mm]')
    ax1.legend(fontsize=7)
    ax1.grid(alpha=0.3)
    ax1.set_title('moment arms')
    fig.tight_layout()
    path = save_figure(fig, 'outline_moment_arms.png', dpi=90)
    plt.close(fig)
    assert os.path.getsize(path) > 1000
    for name in a:
        gap = np.abs(a[name] - b[name]).max()
        print(f'{name}: the outline head moves the moment arm by at most {1e3 * gap:.3f} mm')
        assert gap < 1e-3  # 1 mm of noise on the head moves the arm well below a millimetre
