"""process on the outline preset: its points_file from the params file's folder, the review."""

import os
import shutil

import numpy as np
import pyarrow.parquet as pq
import pytest
from support import CONFIG

from thickwrap_ros.model import model_file as mf


def test_process_on_a_copied_outline_preset(cli, tmp_path):
    folder = tmp_path / 'model'
    folder.mkdir()
    for name in ('shoulder_outline.yaml', 'humeral_head_outline.csv'):
        shutil.copy(os.path.join(CONFIG, name), folder / name)
    config = str(folder / 'shoulder_outline.yaml')
    t = np.arange(0.0, 1.0, 0.01)
    theta = 0.2 + 0.8 * t
    csv = tmp_path / 'motion.csv'
    csv.write_text('time,position,excitation\n'
                   + ''.join(f'{a:.2f},{float(b)!r},0.2\n' for a, b in zip(t, theta)))
    out = tmp_path / 'out'
    r = cli('process', '--config', config, str(csv), '--out', str(out), '--no-plots')
    assert r.returncode == 0, r.stderr[-3000:]
    table = pq.read_table(out / 'middle_deltoid.parquet')
    spec = mf.load(config).muscle('middle_deltoid')
    assert spec.surface.points_path == str(folder / 'humeral_head_outline.csv')
    tr = spec.tracker()
    ref = [tr.update(float(th)).moment_arm for th in theta]
    assert table.column('moment_arm').to_numpy() == pytest.approx(ref, rel=1e-9)
    # the review draws the fitted outline as the bone
    from rerun.chunk import RrdReader

    bone = None
    for chunk in RrdReader(str(out / 'review.rrd')).stream():
        if chunk.entity_path.lstrip('/').endswith('/bone'):
            batch = chunk.to_record_batch()
            col = [c for c in batch.schema.names if c.endswith('strips')][0]
            bone = np.array(batch.column(col).to_pylist()[0][0])
    assert bone is not None
    assert bone[:, :2] == pytest.approx(spec.surface.build().curve(181), abs=1e-9)
