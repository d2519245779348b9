"""
The targets of ``fit``: tables of moment arm (and length) against joint angle, in metres.

A target is a CSV with columns ``angle_deg,moment_arm_m`` and optionally ``length_m``
(``config/targets/``). The moment arm is r = -dl/dtheta, the velocity-level arm of the node:
that is what OpenSim's ``computeMomentArm`` and cadaver tendon-excursion studies report.
"""

from __future__ import annotations

import csv
from typing import NamedTuple

import numpy as np

from ..model import model_file as mf

#: Largest moment arm and length of a target row, in magnitude [m]; larger ones are refused.
MAX_TARGET_ARM = 0.2
MAX_TARGET_LENGTH = 2.0


class Target(NamedTuple):
    angle: np.ndarray  # [rad], ascending
    moment_arm: np.ndarray  # [m]
    length: np.ndarray | None  # [m]


def read_target(path: str) -> Target:
    """
    Read a target CSV: angle_deg, moment_arm_m and optionally length_m.

    The arm and the length are in metres: a row with a moment arm over ``MAX_TARGET_ARM``
    or a length over ``MAX_TARGET_LENGTH`` in magnitude is refused, naming the row (a
    table in millimetres would otherwise be fitted, to every bound).
    """
    with open(path, encoding='utf-8', newline='') as fh:
        reader = csv.DictReader(fh)
        rows = [(reader.line_num, r) for r in reader]
    if not rows or 'angle_deg' not in rows[0][1] or 'moment_arm_m' not in rows[0][1]:
        raise mf.ModelFileError(f'{path}: needs the columns angle_deg,moment_arm_m[,length_m]')
    has_length = 'length_m' in rows[0][1]
    try:
        data = np.array(
            [
                [float(r['angle_deg']), float(r['moment_arm_m'])]
                + ([float(r['length_m'])] if has_length else [])
                for _, r in rows
            ]
        )
    except (TypeError, ValueError) as exc:
        raise mf.ModelFileError(f'{path}: not a number: {exc}') from None
    if not np.all(np.isfinite(data)):
        raise mf.ModelFileError(f'{path}: values must be finite')
    for k, (line, _) in enumerate(rows):
        for col, limit, what in ((1, MAX_TARGET_ARM, 'moment_arm_m'),
                                 (2, MAX_TARGET_LENGTH, 'length_m')):
            if col < data.shape[1] and abs(data[k, col]) > limit:
                raise mf.ModelFileError(
                    f'{path}: row {k + 1} (line {line}): {what} = {data[k, col]:g} is over '
                    f'{limit:g} m and looks like millimetres: the targets are in metres'
                )
    order = np.argsort(data[:, 0])
    data = data[order]
    if np.any(np.diff(data[:, 0]) <= 0):
        raise mf.ModelFileError(f'{path}: angles must be distinct')
    return Target(
        np.radians(data[:, 0]), data[:, 1], data[:, 2] if has_length else None
    )
