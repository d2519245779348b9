"""
The EMG chain, raw EMG [V] -> excitation -> activation, against closed forms and scipy.

Gains are measured on the streamed chain in chunks of 20 samples, in steady state, through
its envelope output: a sinusoid of amplitude A rectifies to a mean of (2 / pi) A, so the
high-pass (and band) gain at f is the envelope's mean over (2 / pi) A; a carrier modulated
by (1 + m sin(2 pi fm t)) rectifies to (2 / pi)(1 + m sin(2 pi fm t)), so the low-pass gain
at fm is the envelope's modulation over (2 / pi) m. Needs numpy and scipy only.
"""

import math
import os

import numpy as np
import pytest
from scipy import optimize, signal

from thickwrap_ros.solver import emg
from thickwrap_ros.solver import neural_activation as na

FS = 2000.0
N = emg.ORDER
DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'data',
                    'emg', 'analogs_excerpt.csv')
HALF_POWER_DB = -10 * math.log10(2)  # -3.0103 dB


def db(x):
    return 20 * np.log10(x)


def lowpass_gain(f, fc, fs=None):
    """Butterworth low-pass magnitude: analog (fs None), or the bilinear one at fs."""
    r = f / fc if fs is None else math.tan(math.pi * f / fs) / math.tan(math.pi * fc / fs)
    return 1 / math.sqrt(1 + r ** (2 * N))


def highpass_gain(f, fc, fs=None):
    """Butterworth high-pass magnitude: analog (fs None), or the bilinear one at fs."""
    r = fc / f if fs is None else math.tan(math.pi * fc / fs) / math.tan(math.pi * f / fs)
    return 1 / math.sqrt(1 + r ** (2 * N))


def stream(settings, x, chunk=20, channel=None):
    """Run x through an EMGChannel in chunks; return the outputs concatenated."""
    ch = channel or emg.EMGChannel(settings)
    parts = [ch.process(x[i:i + chunk]) for i in range(0, len(x), chunk)]
    return emg.EMGOutput(*(np.concatenate([p[k] for p in parts]) for k in range(4)),
                         sum(p.dropped for p in parts))


def envelope_of(settings, x, zero_lag):
    if zero_lag:
        return emg.process_offline(x, settings).envelope
    return stream(settings, x).envelope


def sine_gain(settings, f, zero_lag=False, amplitude=1e-4, offset=3e-4):
    """Gain before the rectifier at f: the envelope's steady mean over (2 / pi) A."""
    settle, window = 1.0, 2.0
    t = np.arange(int((2 * settle + window) * FS)) / FS
    env = envelope_of(settings, offset + amplitude * np.sin(2 * np.pi * f * t + 0.3), zero_lag)
    k = int(settle * FS)
    return np.mean(env[k:k + int(window * FS)]) / (amplitude * 2 / np.pi)


def modulation_gain(settings, fm, zero_lag=False, carrier=190.0, m=0.5, amplitude=1e-4):
    """Envelope low-pass gain at fm: the fitted modulation over (2 / pi) m."""
    settle, window = 1.5, max(2.0, 4 / fm)
    t = np.arange(int((2 * settle + window) * FS)) / FS
    x = amplitude * (1 + m * np.sin(2 * np.pi * fm * t)) * np.sin(2 * np.pi * carrier * t)
    env = envelope_of(settings, x, zero_lag)
    k = slice(int(settle * FS), int((settle + window) * FS))
    tt = t[k]
    basis = np.column_stack((np.ones_like(tt), np.sin(2 * np.pi * fm * tt),
                             np.cos(2 * np.pi * fm * tt)))
    c, *_ = np.linalg.lstsq(basis, env[k], rcond=None)
    return math.hypot(c[1], c[2]) / (m * amplitude * 2 / np.pi)


def synthetic_emg(seconds=10.0, seed=1, offset=-2.5e-5):
    """Gaussian noise at 2 kHz in bursts, 1e-5 V scale, with a DC offset [V]."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * FS)) / FS
    envelope = 0.1 + np.clip(np.sin(2 * np.pi * 0.3 * t), 0, None) * (1 + 0.5 * (t > 6))
    return offset + 1e-5 * envelope * rng.standard_normal(len(t))


# chunking


@pytest.mark.parametrize('settings', [
    emg.EMGSettings(rate_hz=FS, calibration_s=2.0),
    emg.EMGSettings(rate_hz=FS, band_upper_hz=450.0, notch_hz=50.0, mvc=1e-5),
], ids=['running-maximum', 'band-notch-mvc'])
def test_chunks_of_any_length_give_the_result_of_one_call(settings):
    x = synthetic_emg()
    x[1234] = np.nan  # a dropped sample inside a chunk is invisible too
    whole = emg.EMGChannel(settings).process(x)
    scale = np.max(np.abs(x[np.isfinite(x)]))
    for chunk in (1, 7, 20, 1000):
        ch = emg.EMGChannel(settings)
        parts = [ch.process(x[i:i + chunk], first_index=i) for i in range(0, len(x), chunk)]
        assert ch.gaps == 0 and ch.dropped == 1
        got = [np.concatenate([p[k] for p in parts]) for k in range(4)]
        assert np.max(np.abs(got[0] - whole.envelope)) <= 1e-12 * scale
        for k in (1, 2, 3):
            assert np.max(np.abs(got[k] - whole[k])) <= 1e-12
    assert whole.excitation.max() > 0.5  # the chain did something


def test_channels_together_equal_each_channel_alone():
    settings = emg.EMGSettings(rate_hz=FS, calibration_s=1.0)
    x = np.column_stack([synthetic_emg(4.0, seed=s) for s in range(3)])
    x[100:140, 1] = np.inf
    x[500, 2] = np.nan
    together = emg.EMGChannels(settings, 3)
    parts = [together.process(x[i:i + 20]) for i in range(0, len(x), 20)]
    assert list(together.dropped) == [0, 40, 1]
    for j in range(3):
        alone = emg.EMGChannel(settings).process(x[:, j])
        for k in range(4):
            assert np.array_equal(np.concatenate([p[k][:, j] for p in parts]), alone[k])


def test_the_sections_run_as_scipy_sosfilt_runs_them():
    # lfilter section by section with carried state is sosfilt's own recursion
    settings = emg.EMGSettings(rate_hz=FS, band_upper_hz=450.0, notch_hz=60.0)
    sos = settings.design.pre
    x = synthetic_emg(3.0)
    ref = signal.sosfilt(sos, x, zi=signal.sosfilt_zi(sos) * x[0])[0]
    bank = emg.SOSStream(sos, 1, steady_start=True)
    got = np.concatenate([bank.process(x[i:i + 7].reshape(-1, 1))[:, 0]
                          for i in range(0, len(x), 7)])
    assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(x))


def test_a_dc_offset_gives_no_start_up_transient():
    # the filters before the rectifier start in the steady state of the first sample
    env = stream(emg.EMGSettings(rate_hz=FS, mvc=1.0), np.full(4000, 0.5)).envelope
    assert np.max(np.abs(env)) < 1e-12 * 0.5


# gains


@pytest.mark.parametrize('zero_lag', [False, True], ids=['streamed', 'zero-lag'])
def test_high_pass_gain_is_butterworth(zero_lag):
    settings = emg.EMGSettings(rate_hz=FS, mvc=1.0)
    power = 2 if zero_lag else 1  # forward and backward: the magnitude squared
    worst = 0.0
    for f in (10.3, 15.7, 21.1, 26.9, 30.0, 34.1, 45.7, 61.3, 151.7):
        measured = db(sine_gain(settings, f, zero_lag))
        expected = db(highpass_gain(f, 30.0) ** power)
        worst = max(worst, abs(measured - expected))
    print(f'high-pass, largest difference from 1/sqrt(1 + (fc/f)^8): {worst:.4f} dB')
    assert worst < 0.1
    target = power * HALF_POWER_DB
    f3 = optimize.brentq(lambda f: db(sine_gain(settings, f, zero_lag)) - target, 24.0, 37.5,
                         xtol=0.01)
    print(f'high-pass {target:.2f} dB at {f3:.3f} Hz ({100 * (f3 / 30 - 1):+.3f} %)')
    assert abs(f3 / 30.0 - 1) < 0.02


@pytest.mark.parametrize('zero_lag', [False, True], ids=['streamed', 'zero-lag'])
def test_envelope_low_pass_gain_is_butterworth(zero_lag):
    settings = emg.EMGSettings(rate_hz=FS, mvc=1.0)
    power = 2 if zero_lag else 1
    worst = 0.0
    for fm in (1.1, 2.3, 4.1, 6.0, 7.9, 11.7):
        measured = db(modulation_gain(settings, fm, zero_lag))
        expected = db(lowpass_gain(fm, 6.0) ** power)
        worst = max(worst, abs(measured - expected))
    print(f'low-pass, largest difference from 1/sqrt(1 + (f/fc)^8): {worst:.4f} dB')
    assert worst < 0.1
    target = power * HALF_POWER_DB
    f3 = optimize.brentq(lambda f: db(modulation_gain(settings, f, zero_lag)) - target,
                         4.8, 7.5, xtol=0.002)
    print(f'low-pass {target:.2f} dB at {f3:.4f} Hz ({100 * (f3 / 6 - 1):+.3f} %)')
    assert abs(f3 / 6.0 - 1) < 0.02


def test_band_upper_edge_is_the_bilinear_butterworth():
    # near fs / 4 the bilinear transform's frequency warping shows: the reference is the
    # digital magnitude, the analog one at tan(pi f / fs) / tan(pi fc / fs); -3 dB stays at fc
    settings = emg.EMGSettings(rate_hz=FS, band_upper_hz=450.0, mvc=1.0)
    worst = 0.0
    for f in (201.3, 301.7, 380.3, 450.0, 517.9, 611.3):
        measured = db(sine_gain(settings, f))
        expected = db(highpass_gain(f, 30.0, FS) * lowpass_gain(f, 450.0, FS))
        worst = max(worst, abs(measured - expected))
    print(f'band edge, largest difference: {worst:.4f} dB')
    assert worst < 0.1
    f3 = optimize.brentq(lambda f: db(sine_gain(settings, f)) - HALF_POWER_DB, 400.0, 500.0,
                         xtol=0.1)
    print(f'band edge -3 dB at {f3:.2f} Hz ({100 * (f3 / 450 - 1):+.3f} %)')
    assert abs(f3 / 450.0 - 1) < 0.02


def test_notch_gain_is_scipy_iirnotch():
    settings = emg.EMGSettings(rate_hz=FS, notch_hz=50.0, notch_q=30.0, mvc=1.0)
    b, a = signal.iirnotch(50.0, 30.0, fs=FS)
    for f in (41.3, 47.9, 49.1, 50.9, 52.3, 58.7):
        _, h = signal.freqz(b, a, worN=[f], fs=FS)
        expected = db(abs(h[0]) * highpass_gain(f, 30.0, FS))
        assert abs(db(sine_gain(settings, f)) - expected) < 0.1, f
    assert db(sine_gain(settings, 50.0)) < -40.0


# normalisation


def test_envelope_of_modulated_gaussian_noise_is_recovered():
    # x = s env(t) n(t), n unit Gaussian. After the 30 Hz high-pass the noise has the
    # variance 1 - (pi/8)/sin(pi/8) fc/(fs/2) (the analog Butterworth's power), its
    # rectified mean is sigma sqrt(2/pi) (E|x| of a Gaussian), so the MVC envelope of env = 1
    # is s sigma sqrt(2/pi). The causal envelope lags by the low-pass's group delay at DC,
    # sum_k sin((2k-1) pi / 2N) / (2 pi fc) = 69.3 ms; the zero-lag one does not lag.
    seconds, scale = 20.0, 2e-5
    t = np.arange(int(seconds * FS)) / FS

    def envelope(tt):
        return 0.2 + 0.8 * (1 - np.cos(2 * np.pi * 0.5 * tt)) / 2

    rng = np.random.default_rng(0)
    x = -3e-5 + scale * envelope(t) * rng.standard_normal(len(t))
    power = 1 - (np.pi / 8) / np.sin(np.pi / 8) * 30.0 / (FS / 2)
    mvc = scale * math.sqrt(power) * math.sqrt(2 / math.pi)
    settings = emg.EMGSettings(rate_hz=FS, mvc=mvc)
    lag = sum(math.sin((2 * k - 1) * math.pi / (2 * N)) for k in range(1, N + 1))
    lag /= 2 * math.pi * 6.0
    skip = int(1.0 * FS)
    live = stream(settings, x).excitation
    rms_live = np.sqrt(np.mean((live[skip:] - envelope(t - lag)[skip:]) ** 2))
    offline = emg.process_offline(x, settings).excitation
    rms_offline = np.sqrt(np.mean((offline[skip:-skip] - envelope(t)[skip:-skip]) ** 2))
    print(f'RMS error of the normalised envelope: streamed {rms_live:.4f}, zero-lag '
          f'{rms_offline:.4f} (peak 1)')
    assert rms_live < 0.05 and rms_offline < 0.05
    # without the lag the causal envelope would be off by more than the limit
    assert np.sqrt(np.mean((live[skip:] - envelope(t)[skip:]) ** 2)) > 0.05


def test_running_maximum_is_causal_and_zero_during_calibration():
    settings = emg.EMGSettings(rate_hz=FS, calibration_s=1.5)
    x = synthetic_emg(8.0)
    n_cal = settings.calibration_samples
    assert n_cal == 3000
    base = stream(settings, x)
    assert not base.excitation[:n_cal].any()
    assert base.excitation[n_cal] > 0
    # the excitation at k depends on samples <= k only: a burst at j changes nothing before it
    j = 9000
    louder = x.copy()
    louder[j:j + 400] *= 20
    loud = stream(settings, louder)
    assert np.array_equal(loud.excitation[:j], base.excitation[:j])
    assert np.array_equal(loud.activation[:j], base.activation[:j])
    assert not np.array_equal(loud.excitation[j:], base.excitation[j:])
    # the maximum keeps growing: the burst sets a new one, which divides what follows
    ch = emg.EMGChannel(settings)
    first = ch.process(louder[:j]).envelope
    before = ch.peak
    assert before == max(first.max(), 0.0)
    out = ch.process(louder[j:])
    assert ch.peak > 5 * before
    assert out.excitation.max() == 1.0 and np.all(out.excitation <= 1.0)
    # e = envelope / running maximum exactly
    peak = np.maximum.accumulate(np.maximum(loud.envelope, 0.0))
    expected = np.clip(loud.envelope / peak, 0, 1)
    assert np.array_equal(loud.excitation[n_cal:], expected[n_cal:])


def test_mvc_normalisation_is_the_envelope_over_the_mvc_clipped():
    settings = emg.EMGSettings(rate_hz=FS, mvc=5e-6)
    out = stream(settings, synthetic_emg(4.0))
    assert np.array_equal(out.excitation, np.clip(out.envelope / 5e-6, 0, 1))
    assert out.excitation.max() == 1.0  # this record exceeds that MVC


# delay and activation in the chain


def test_the_delay_shifts_the_activation_by_d():
    x = synthetic_emg(4.0)
    for rate, samples in ((FS, 30), (500.0, 8)):  # 15 ms: 30 samples; 7.5 -> 8
        xr = x[::int(FS / rate)]
        base = stream(emg.EMGSettings(rate_hz=rate, mvc=1e-5, delay_s=0.0), xr)
        late = stream(emg.EMGSettings(rate_hz=rate, mvc=1e-5, delay_s=0.015), xr)
        assert np.array_equal(late.excitation, base.excitation)  # e is before the delay
        assert not late.activation[:samples].any()
        assert np.array_equal(late.activation[samples:], base.activation[:-samples])
        assert np.array_equal(late.neural_activation[samples:],
                              base.neural_activation[:-samples])


def test_the_activation_is_the_recursion_and_shape_of_the_excitation():
    settings = emg.EMGSettings(rate_hz=FS, mvc=1e-5, tau1_s=0.02, tau2_s=0.05,
                               shape_factor=-2.0)
    out = stream(settings, synthetic_emg(3.0))
    c = na.coefficients(0.02, 0.05, FS)
    d = settings.delay_samples + na.LEAD_SAMPLES
    delayed = np.concatenate((np.zeros(d), out.excitation[:-d]))
    u = signal.lfilter([c.alpha], [1.0, c.beta1, c.beta2], delayed)
    assert np.max(np.abs(out.neural_activation - u)) < 1e-12
    a = (np.exp(-2.0 * u) - 1) / (np.exp(-2.0) - 1)
    assert np.max(np.abs(out.activation - a)) < 1e-12
    assert 0 <= out.activation.min() and out.activation.max() <= 1


# bad input


def test_non_finite_samples_are_dropped_counted_and_hold_the_previous_value():
    settings = emg.EMGSettings(rate_hz=FS, calibration_s=0.5)
    x = synthetic_emg(3.0)
    bad = np.array([0, 1, 777, 778, 779, 2500, len(x) - 1])
    values = [np.nan, np.inf, -np.inf, np.nan, 1e300, np.nan, np.inf]
    dirty = x.copy()
    dirty[bad] = values
    ch = emg.EMGChannel(settings)
    out = stream(settings, dirty, chunk=20, channel=ch)
    assert ch.dropped == len(bad) and out.dropped == len(bad)
    for k in range(4):
        assert np.all(np.isfinite(out[k]))
    keep = np.setdiff1d(np.arange(len(x)), bad)
    clean = emg.EMGChannel(settings).process(x[keep])  # as if the samples were never sent
    for k in range(4):
        assert np.array_equal(out[k][keep], clean[k])
        assert out[k][0] == 0.0 and out[k][1] == 0.0  # nothing before: rest
        for i in bad[2:]:
            assert out[k][i] == out[k][i - 1]  # the previous value
    # a chunk of nothing but NaN changes nothing and holds the last value
    last = out.activation[-2]
    held = ch.process(np.full(5, np.nan))
    assert np.all(held.activation == out.activation[-1]) and held.dropped == 5
    assert out.activation[-1] == last


@pytest.mark.parametrize('mvc', [0.0, -1e-5, math.nan, math.inf])
def test_an_mvc_of_zero_or_less_is_refused(mvc):
    with pytest.raises(ValueError, match='emg_mvc'):
        emg.EMGSettings(rate_hz=FS, mvc=mvc)
    with pytest.raises(ValueError, match=r'emg_mvc\[1\]'):
        emg.EMGChannels(emg.EMGSettings(rate_hz=FS), 2, mvc=[1e-5, mvc])


def test_a_rate_change_restarts_the_chain():
    settings = emg.EMGSettings(rate_hz=FS, calibration_s=0.2)
    x = synthetic_emg(3.0)
    ch = emg.EMGChannel(settings)
    ch.process(x[:3000], first_index=0)
    assert not ch.set_rate(FS)  # the same rate changes nothing
    slow = x[3000::2]
    out = ch.process(slow, first_index=0, rate_hz=1000.0)
    fresh = emg.EMGChannel(emg.EMGSettings(rate_hz=1000.0, calibration_s=0.2)).process(slow)
    for k in range(4):
        assert np.array_equal(out[k], fresh[k])
    assert ch.settings.rate_hz == 1000.0 and ch.settings.delay_samples == 15
    # a rate the settings cannot work at is refused and the chain carries on unchanged
    with pytest.raises(ValueError, match='emg_high_pass_hz = 30 Hz is at or above 0.45 x the '
                                         r'sample rate \(60 Hz\)'):
        ch.set_rate(60.0)
    assert ch.settings.rate_hz == 1000.0


def test_a_gap_in_the_sample_index_restarts_the_filters():
    x = synthetic_emg(4.0)
    settings = emg.EMGSettings(rate_hz=FS, mvc=1e-5)
    ch = emg.EMGChannel(settings)
    assert ch.at_index(0) == 0
    ch.process(x[:4000])
    assert ch.at_index(4000) == 0 and ch.gaps == 0  # contiguous
    assert ch.at_index(4100) == 100 and ch.gaps == 1  # 100 samples lost
    after = ch.process(x[4100:])
    # the filters, the delay line and the activation restarted from rest
    fresh = emg.EMGChannel(settings).process(x[4100:])
    for k in range(4):
        assert np.array_equal(after[k], fresh[k])
    # a repeat or a restart of the stream (backwards) restarts them too
    assert ch.process(x[:10], first_index=0).activation[0] == 0.0 and ch.gaps == 2
    # without a gap nothing restarts
    ch2 = emg.EMGChannel(settings)
    joined = [ch2.process(x[i:i + 500], first_index=i) for i in range(0, 2000, 500)]
    whole = emg.EMGChannel(settings).process(x[:2000])
    assert np.array_equal(np.concatenate([p.activation for p in joined]), whole.activation)


def test_a_gap_keeps_what_the_running_maximum_has_learnt():
    settings = emg.EMGSettings(rate_hz=FS, calibration_s=1.0)
    x = synthetic_emg(6.0)
    ch = emg.EMGChannel(settings)
    ch.process(x[:6000], first_index=0)
    peak = ch.peak
    out = ch.process(x[7000:8000], first_index=7000)
    assert ch.gaps == 1 and ch.peak >= peak
    # the calibration window is over: the excitation is envelope / maximum at once
    assert np.array_equal(out.excitation,
                          np.clip(out.envelope / np.maximum.accumulate(
                              np.maximum(out.envelope, peak)), 0, 1))


@pytest.mark.parametrize('index', [-1, 1.5, None, True, '3'])
def test_a_bad_first_index_is_refused(index):
    ch = emg.EMGChannel(emg.EMGSettings(rate_hz=FS))
    with pytest.raises(ValueError, match='first_index'):
        ch.at_index(index)


@pytest.mark.parametrize('kwargs, message', [
    ({'high_pass_hz': 1200.0},
     'emg_high_pass_hz = 1200 Hz is at or above 0.45 x the sample rate (2000 Hz)'),
    ({'high_pass_hz': 900.0}, 'emg_high_pass_hz = 900 Hz is at or above 0.45'),
    ({'band_upper_hz': 950.0}, 'emg_band_upper_hz = 950 Hz is at or above 0.45'),
    ({'band_upper_hz': 20.0}, 'emg_band_upper_hz = 20 Hz is not above emg_high_pass_hz'),
    ({'notch_hz': 1000.0}, 'emg_notch_hz = 1000 Hz is at or above 0.45'),
    ({'low_pass_hz': 0.0}, 'emg_low_pass_hz = 0 Hz must be > 0'),
    ({'low_pass_hz': math.nan}, 'emg_low_pass_hz = nan Hz is not finite'),
    ({'high_pass_hz': '30'}, "emg_high_pass_hz = '30' is not a number"),
    ({'notch_q': 0.0}, 'emg_notch_q = 0 must be > 0'),
    ({'calibration_s': -1.0}, 'emg_calibration_s = -1 s must be >= 0'),
    ({'delay_s': -0.01}, 'emg_delay_s = -0.01 s is outside [0, 1] s'),
    ({'delay_s': 2.0}, 'emg_delay_s = 2 s is outside [0, 1] s'),
    ({'tau1_s': 0.0}, 'emg_tau1_s = 0 s must be > 0'),
    ({'tau2_s': 1e-9}, 'emg_tau2_s = 1e-09 s gives C = -0'),
    ({'shape_factor': -3.0}, 'emg_shape_factor = -3 is outside (-3, 0]'),
    ({'shape_factor': 0.5}, 'emg_shape_factor = 0.5 is outside (-3, 0]'),
])
def test_bad_settings_are_refused_by_name_and_reason(kwargs, message):
    with pytest.raises(ValueError) as err:
        emg.EMGSettings(rate_hz=FS, **kwargs)
    assert message in str(err.value)


@pytest.mark.parametrize('rate', [0.0, -2000.0, math.inf, None])
def test_a_bad_rate_is_refused(rate):
    with pytest.raises(ValueError, match='emg_rate_hz'):
        emg.EMGSettings(rate_hz=rate)


def test_samples_of_the_wrong_shape_or_type_are_refused():
    ch = emg.EMGChannel(emg.EMGSettings(rate_hz=FS))
    with pytest.raises(ValueError, match=r'expected \(samples,\)'):
        ch.process(np.zeros((10, 2)))
    with pytest.raises(ValueError, match='not real numbers'):
        ch.process(['a', 'b'])
    with pytest.raises(ValueError, match='not real numbers'):
        ch.process(np.zeros(3, dtype=complex))
    many = emg.EMGChannels(emg.EMGSettings(rate_hz=FS), 3)
    with pytest.raises(ValueError, match=r'expected \(samples, 3\)'):
        many.process(np.zeros((10, 2)))
    with pytest.raises(ValueError, match='n_channels'):
        emg.EMGChannels(emg.EMGSettings(rate_hz=FS), 0)
    empty = ch.process(np.zeros(0))
    assert all(len(o) == 0 for o in empty[:4]) and empty.dropped == 0


# offline


def test_offline_says_which_filtering_it_used_and_causal_is_the_live_chain():
    settings = emg.EMGSettings(rate_hz=FS, calibration_s=1.0)
    x = synthetic_emg(4.0)
    x[50] = np.nan
    causal = emg.process_offline(x, settings, zero_lag=False)
    live = emg.EMGChannel(settings).process(x)
    assert causal.filtering == 'causal' and causal.normalisation == ('running maximum',)
    for k in range(4):
        assert np.array_equal(causal[k], live[k])
    assert list(causal.dropped) == [1]
    both = emg.process_offline(np.column_stack((x, 2 * x)), settings, mvc=[1e-5, None],
                               normalisation='record maximum')
    assert both.filtering == 'zero-lag'
    assert both.normalisation == ('mvc', 'record maximum')
    assert both.excitation[:, 1].max() == 1.0
    for k in range(4):
        assert np.all(np.isfinite(both[k]))
    with pytest.raises(ValueError, match='normalisation'):
        emg.process_offline(x, settings, normalisation='global')


def test_offline_on_a_short_record_and_on_nothing():
    settings = emg.EMGSettings(rate_hz=FS, mvc=1e-5)
    for n in (0, 1, 2, 10):
        out = emg.process_offline(synthetic_emg(1.0)[:n], settings)
        assert all(len(o) == n and np.all(np.isfinite(o)) for o in out[:4])
    out = emg.process_offline(np.full(50, np.nan), settings)
    assert not out.activation.any() and list(out.dropped) == [50]


# a real recording


def read_excerpt():
    with open(DATA, encoding='utf-8') as fh:
        lines = fh.read().splitlines()
    rate = float(lines[1])
    names = lines[3].split(',')
    assert lines[4].split(',') == ['V'] * len(names)
    return rate, names, np.loadtxt(DATA, delimiter=',', skiprows=5)


def test_real_delsys_trigno_recording():
    rate, names, x = read_excerpt()
    assert rate == 2000.0 and x.shape == (9400, 3) and np.all(np.isfinite(x))
    settings = emg.EMGSettings(rate_hz=rate, calibration_s=1.0)
    chain = emg.EMGChannels(settings, len(names))
    parts = [chain.process(x[i:i + 20], first_index=i) for i in range(0, len(x), 20)]
    out = emg.EMGOutput(*(np.concatenate([p[k] for p in parts]) for k in range(4)), 0)
    for k in range(4):
        assert np.all(np.isfinite(out[k]))
    for k in (1, 2, 3):
        assert out[k].min() >= 0.0 and out[k].max() <= 1.0
    assert chain.gaps == 0 and not chain.dropped.any()
    # bursts where the raw signal's RMS is high: in quarter-second windows the mean envelope
    # follows the RMS of the raw signal (mean removed), and the quiet start stays low
    w = int(0.25 * rate)
    windows = len(x) // w
    raw = x - x.mean(axis=0)
    for j, name in enumerate(names):
        rms = np.sqrt(np.mean(raw[:windows * w, j].reshape(windows, w) ** 2, axis=1))
        env = np.mean(out.envelope[:windows * w, j].reshape(windows, w), axis=1)
        r = np.corrcoef(rms, env)[0, 1]
        print(f'{name}: correlation of window RMS and envelope {r:.3f}; quiet start '
              f'{env[0] / env.max():.3f} of the largest window; activation up to '
              f'{out.activation[:, j].max():.2f}')
        assert r > 0.8
        assert env[0] < 0.05 * env.max()
        assert out.excitation[np.argmax(out.envelope[:, j]), j] == 1.0
    # the zero-lag offline envelope is the same bursts without the lag: the live envelope
    # follows it best when shifted by the low-pass's group delay, which grows from
    # sum_k sin((2k-1) pi / 8) / (2 pi 6 Hz) = 69.3 ms at DC (139 samples) to 90 ms at 4 Hz
    # (scipy.signal.group_delay), where the bursts' envelopes have their content
    off = emg.process_offline(x, settings, normalisation='record maximum')
    assert off.filtering == 'zero-lag' and np.allclose(off.excitation.max(axis=0), 1.0)
    lag = sum(math.sin((2 * k - 1) * math.pi / 8) for k in range(1, 5)) / (2 * math.pi * 6)
    shift = round(lag * rate)
    _, at_4_hz = signal.group_delay(signal.butter(4, 6.0, fs=rate), w=[4.0], fs=rate)
    for j, name in enumerate(names):
        def follows(s):
            return np.corrcoef(off.envelope[:len(x) - s, j], out.envelope[s:, j])[0, 1]
        best = max(range(0, 400, 5), key=follows)
        print(f'{name}: zero-lag against live, correlation {follows(0):.3f} as is, '
              f'{follows(shift):.3f} shifted by {shift} samples, best at {best}')
        assert follows(shift) > 0.98
        assert shift <= best <= at_4_hz[0]


def test_real_recording_figure(save_figure):
    matplotlib = pytest.importorskip('matplotlib', reason='matplotlib draws the figure')
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    rate, names, x = read_excerpt()
    settings = emg.EMGSettings(rate_hz=rate, calibration_s=1.0)
    live = emg.EMGChannels(settings, len(names)).process(x)
    off = emg.process_offline(x, settings, normalisation='record maximum')
    t = np.arange(len(x)) / rate
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 7), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(t, 1e3 * (x[:, j] - x[:, j].mean()), color='0.75', lw=0.5)
        ax.set_ylabel(f'{names[j]} [mV]')
        twin = ax.twinx()
        twin.plot(t, live.excitation[:, j], 'C0', label='excitation (live)')
        twin.plot(t, live.activation[:, j], 'C1', label='activation (live)')
        twin.plot(t, off.excitation[:, j], 'C2--', label='excitation (zero-lag)')
        twin.set_ylim(0, 1.05)
    axes[0].legend(*twin.get_legend_handles_labels(), loc='upper right', fontsize=7)
    axes[-1].set_xlabel('t [s]')
    path = save_figure(fig, 'emg_pyomeca_excerpt.png', dpi=80)
    plt.close(fig)
    assert os.path.getsize(path) > 1000
