"""
``process`` on a 3-D model file (config/shoulder_3d.yaml).

A bag answered as the channel answers it sample by sample, and a review recording with the
bone and the strand in 3-D.
"""

import os

import numpy as np
import pyarrow.parquet as pq
from support import CONFIG
from test_offline import assert_table_matches, channel_rows, write_bag
from thickwrap_ros.model import spatial_file
from thickwrap_ros.model.presets import load_muscles

SHOULDER_3D = os.path.join(CONFIG, 'shoulder_3d.yaml')


def test_a_bag_through_process_on_a_3d_model(cli, tmp_path):
    bag_dir = str(tmp_path / 'session')
    exp = write_bag(bag_dir, 'mcap', n=200, excitation=False)
    out = tmp_path / 'out'
    r = cli('process', '--config', SHOULDER_3D, bag_dir, '--out', str(out))
    assert r.returncode == 0, r.stderr[-3000:]
    assert '200 samples (0 not OK), one by one through the 3-D channel' in r.stderr, r.stderr
    cfg = load_muscles(SHOULDER_3D)[0]
    assert cfg.spatial
    table = pq.read_table(out / f'{cfg.name}.parquet')
    readings = channel_rows(exp, cfg)
    assert all(r.ok for r in readings)
    assert_table_matches(table, readings)
    # the review recording: the head as its mesh and the strand as a band, in 3-D
    from rerun.chunk import RrdReader

    verts, _, _ = spatial_file.bone_mesh(cfg)
    bone, bands = [], []
    for chunk in RrdReader(str(out / 'review.rrd')).stream():
        ent, batch = chunk.entity_path.lstrip('/'), chunk.to_record_batch()
        if 'Mesh3D:vertex_positions' not in batch.schema.names:
            continue
        rows = batch.column('Mesh3D:vertex_positions').to_pylist()
        if ent == 'shoulder/bone':
            bone += rows
        elif ent == f'shoulder/{cfg.name}/band':
            bands += [np.array(v) for v in rows if v]
    assert len(bone) == 1
    np.testing.assert_allclose(np.array(bone[0]), verts, rtol=2.0 ** -24, atol=1e-12)
    assert len(bands) >= 5
    sphere = spatial_file.surface(cfg.surface)
    for band in bands:
        n = len(band) // 2
        inner = band[n:]
        dist = np.array([sphere.closest(x)[0] for x in inner])
        assert dist.min() > -1e-7 and np.sum(np.abs(dist) < 1e-7) >= 10  # float32 points
        assert np.ptp(band[:, 2]) > 1e-3  # out of the plane z = 0
