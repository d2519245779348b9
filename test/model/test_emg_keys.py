"""A muscle's EMG keys in the model file: defaults, round trip, and every refusal by name."""

import math
import os

import pytest

from thickwrap_ros.model import model_file as mf, schema
from thickwrap_ros.model.presets import load_parameters
import yaml

CONFIG = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                      'config', 'shoulder.yaml')


def shoulder_params():
    return load_parameters(CONFIG)


def load(**keys):
    """Return the shoulder preset with ``keys`` set on middle_deltoid."""
    params = shoulder_params()
    params['middle_deltoid'] = {**params['middle_deltoid'], **keys}
    return mf.from_parameters(params, schema.NODE_PARAMS)


def test_absent_keys_take_the_defaults_of_the_schema_and_are_not_written_back():
    m = load().muscle('middle_deltoid')
    for k in schema.EMG_FIELDS:
        v, d = getattr(m.emg, k), schema.KEYS['<muscle>'][k].default
        assert v == d or (math.isnan(v) and math.isnan(d)), k
    assert not m.emg.mapped and not m.emg.lloyd_besier
    assert not set(schema.EMG_FIELDS) & set(m.block())
    assert 'emg_' not in mf.dump(load())


def test_given_keys_reach_the_chain_and_survive_a_dump():
    model = load(activation_model='lloyd_besier', emg_channel='EMG1', emg_mvc=2e-4,
                 emg_band_upper_hz=450, emg_delay=0.02, activation_tau1=0.01,
                 activation_tau2=0.05, activation_shape=-2.0)
    m = model.muscle('middle_deltoid')
    assert m.emg.mapped and m.emg.lloyd_besier
    s = m.emg.settings(2000.0)
    assert (s.mvc, s.band_upper_hz, s.notch_hz, s.delay_s) == (2e-4, 450.0, None, 0.02)
    assert (s.tau1_s, s.tau2_s, s.shape_factor, s.high_pass_hz) == (0.01, 0.05, -2.0, 30.0)
    assert s.delay_samples == 40
    back = mf.parse(yaml.safe_load(mf.dump(model)), schema.NODE_PARAMS)
    assert back.muscle('middle_deltoid').emg == m.emg
    assert back.muscle('supraspinatus').emg == mf.EMGMap()


@pytest.mark.parametrize('keys, message', [
    ({'activation_model': 'lloyd_besier'},
     'middle_deltoid.activation_model = lloyd_besier needs middle_deltoid.emg_channel'),
    ({'activation_model': 'second_order'},
     'middle_deltoid.activation_model must be one of first_order, lloyd_besier'),
    ({'emg_channel': 'EMG1', 'emg_mvc': 0.0}, 'middle_deltoid.emg_mvc must lie in (0, 1000]'),
    ({'emg_channel': 'EMG1', 'emg_mvc': -1e-4}, 'middle_deltoid.emg_mvc must lie in (0, 1000]'),
    ({'emg_high_pass_hz': 0.0}, 'middle_deltoid.emg_high_pass_hz must lie in (0, 100000]'),
    ({'emg_band_upper_hz': 20.0},
     'middle_deltoid.emg_band_upper_hz = 20 Hz is not above middle_deltoid.emg_high_pass_hz'),
    ({'activation_shape': 0.5}, 'middle_deltoid.activation_shape must lie in (-3, 0]'),
    ({'activation_shape': -3.0}, 'middle_deltoid.activation_shape must lie in (-3, 0]'),
    ({'activation_tau1': 0.0}, 'middle_deltoid.activation_tau1 must lie in (0, 10]'),
    ({'emg_delay': 2.0}, 'middle_deltoid.emg_delay must lie in [0, 1]'),
    ({'emg_channel': 7}, 'middle_deltoid.emg_channel must be a string'),
    ({'emg_channel': ' EMG1'}, 'has leading or trailing spaces'),
    ({'emg_cutoff': 6.0}, 'unknown parameter middle_deltoid.emg_cutoff'),
])
def test_bad_keys_are_refused_by_name_and_reason(keys, message):
    with pytest.raises(mf.ModelFileError) as err:
        load(**keys)
    assert message in str(err.value)


def test_a_rate_the_chain_cannot_work_at_is_refused_by_the_settings():
    m = load(emg_channel='EMG1', emg_low_pass_hz=50.0).muscle('middle_deltoid')
    m.emg.settings(2000.0)
    with pytest.raises(ValueError, match=r'emg_high_pass_hz = 30 Hz is at or above 0.45 x'):
        m.emg.settings(60.0)
