"""The review .rrd of EMG-driven muscles: raw EMG, envelope and activation, each in its view."""

from dataclasses import replace

import numpy as np

from thickwrap_ros.model.emg_input import block_times, EMGInput
from thickwrap_ros.model.presets import default_config_path, load_model
from thickwrap_ros.review.logger import RerunLogger
from thickwrap_ros.review.reader import read_rrd

T0_NS = 1_700_000_000 * 10**9


def test_the_emg_of_each_muscle_is_read_back_at_its_sample_times(tmp_path):
    model = load_model(default_config_path())
    deltoid = replace(model.muscle('middle_deltoid'), emg=replace(
        model.muscle('middle_deltoid').emg, activation_model='lloyd_besier',
        emg_channel='EMG1', emg_calibration_s=0.1))
    muscles = [deltoid, model.muscle('supraspinatus')]  # the second maps no channel
    rng = np.random.default_rng(3)
    x = 1e-4 * rng.standard_normal(2000) * (1 + np.sin(np.arange(2000) / 300.0))
    inp = EMGInput(muscles)
    log = RerunLogger(str(tmp_path / 'emg.rrd'), muscles, curves={}, flush_period=0.05)
    blocks = []
    for b in range(100):
        seen = inp.counts()
        inp.add(T0_NS + b * 10**7, 2000.0, 20 * b, ['EMG1'], x[20 * b:20 * b + 20])
        for m, blk in inp.new_blocks(seen):
            log.emg(m, block_times(blk), blk.raw, blk.envelope, blk.activation)
            blocks.append(blk)
    log.close()
    rec = read_rrd(log.path)
    t = np.concatenate([block_times(b) for b in blocks])
    np.testing.assert_allclose(t, T0_NS * 1e-9 + np.arange(2000) / 2000.0, rtol=0, atol=1e-6)
    for series, field in (('raw', 'raw'), ('envelope', 'envelope'),
                          ('activation', 'activation')):
        stamps, values = rec.series[f'emg/{series}/middle_deltoid']
        np.testing.assert_allclose(stamps, t, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(values, np.concatenate([getattr(b, field)
                                                              for b in blocks]))
        assert f'emg/{series}/supraspinatus' not in rec.series
    np.testing.assert_array_equal(rec.series['emg/raw/middle_deltoid'][1], x)
    assert rec.series['emg/activation/middle_deltoid'][1].max() > 0.2
    for title, series in (('EMG raw [V]', 'raw'), ('EMG envelope [V]', 'envelope'),
                          ('EMG activation [0..1]', 'activation')):
        kind, _, contents = rec.views[title]
        assert kind == 'TimeSeries' and contents == [f'+ /emg/{series}/**']


def test_no_emg_views_without_an_emg_driven_muscle(tmp_path):
    model = load_model(default_config_path())
    log = RerunLogger(str(tmp_path / 'plain.rrd'), model.muscles, curves={}, flush_period=0.05)
    log.close()
    views = read_rrd(log.path).views
    assert 'force [N]' in views and not any(v.startswith('EMG') for v in views)
