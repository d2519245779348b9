"""
From raw surface EMG [V] to excitation, neural activation and activation.

The chain of EMG-driven models (Lloyd & Besier 2003; Buchanan et al. 2004; CEINMS and
CEINMS-RT), per channel:

1. remove the DC offset and movement artefacts: a 4th-order Butterworth high-pass at
   ``high_pass_hz`` (30 Hz), optionally with a 4th-order Butterworth low-pass at
   ``band_upper_hz`` after it (a 30-450 Hz band-pass), and optionally a notch at the mains
   frequency ``notch_hz`` (scipy.signal.iirnotch, quality factor ``notch_q``);
2. full-wave rectify;
3. low-pass with a 4th-order Butterworth at ``low_pass_hz`` (6 Hz): the envelope [V];
4. normalise by the channel's MVC envelope ``mvc`` [V] when it is given, or else by the
   running maximum of the envelope since the start: until ``calibration_s`` of samples have
   been seen the excitation is 0, afterwards it is envelope / maximum, the maximum still
   growing. The result is clipped to [0, 1]: the excitation e(t);
5. delay by the electromechanical delay ``delay_s`` in whole samples (the nearest whole
   number, a half rounded up: ``neural_activation.delay_samples``);
6. the neural activation u of Lloyd & Besier (2003) with time constants ``tau1_s``,
   ``tau2_s`` (``neural_activation``; its input is delayed by one more sample, which
   cancels the recursion's own lead, ``neural_activation.LEAD_SAMPLES``);
7. the activation a = (exp(A u) - 1) / (exp(A) - 1), A = ``shape_factor``.

Every cut-off must lie below 0.45 x the sample rate. The Butterworth filters are designed by
scipy.signal.butter (bilinear transform with the cut-off pre-warped, so that the digital
filter has its -3 dB point at the cut-off exactly); their magnitude is
1 / sqrt(1 + (w(f) / w(fc))^(2N)) with w(f) = tan(pi f / fs) (low-pass; the inverse ratio
for the high-pass), which is the analog 1 / sqrt(1 + (f / fc)^(2N)) for f << fs (the
bilinear transformation: Oppenheim & Schafer, Discrete-Time Signal Processing, ch. 7).

Live (``EMGChannel``, ``EMGChannels``) every filter is causal: second-order sections run in
direct form II transposed with their state carried from one chunk to the next, so that a
chunk of 1 sample and one of 100 000 give the same numbers. Each section is run with
scipy.signal.lfilter, the recursion scipy.signal.sosfilt runs section by section: sosfilt's
own argument checks cost about 70 us a call with scipy 1.17, more than a whole 20-sample
chunk of 8 channels may take. At the first sample (and after a reset) the pre-rectification
filters start in the steady state of a constant input equal to that sample (its DC offset
gives no start-up transient; scipy.signal.sosfilt_zi), the envelope filter at rest.

Offline (``process_offline``) the filters may instead run forward and backward
(scipy.signal.sosfiltfilt): no lag, the magnitude squared (-6 dB at a cut-off). The delay
and the activation recursion model the muscle, not the measurement, and stay causal. The
result says which filtering and which normalisation were used.

Bad input: a sample that is NaN, infinite or beyond +-``MAX_ABS_V`` is dropped (not fed to
any filter, not counted towards the calibration window) and counted; at its place every
output holds the value of the channel's previous sample (0 before the first one). A jump in
the index of the first sample of a chunk (``at_index``) restarts the channel's filters, delay
line and activation from rest, keeping what the normalisation has learnt (the running
maximum and the calibration count); a change of the sample rate (``set_rate``) restarts the
whole chain.

References: D. G. Lloyd, T. F. Besier, J. Biomech. 36 (2003) 765-776; T. S. Buchanan et al.,
J. Appl. Biomech. 20 (2004) 367-395; M. Sartori et al., CEINMS-RT (2024).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
import math
from typing import NamedTuple, Optional, Sequence

import numpy as np
from scipy import signal

from . import neural_activation as na
from .jit import jit

#: Largest accepted |sample| [V]; beyond it a sample is dropped like a non-finite one (an
#: amplifier's output is a few volts; this keeps the filters far from overflow).
MAX_ABS_V = 1e6
#: Every cut-off must lie below this fraction of the sample rate.
MAX_CUTOFF_FRACTION = 0.45
#: Order of the Butterworth filters.
ORDER = 4
#: Longest accepted electromechanical delay [s] (measured ones are 10 to 100 ms).
MAX_DELAY_S = 1.0
#: Prefix of the settings' names in messages (the node's parameters).
PREFIX = 'emg_'


def _number(name: str, value, unit: str) -> float:
    """Return ``value`` as a finite float, or raise ValueError naming the field."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f'{PREFIX}{name} = {value!r} is not a number [{unit or "-"}]')
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f'{PREFIX}{name} = {x}{_unit(unit)} is not finite')
    return x


def _unit(unit: str) -> str:
    return f' {unit}' if unit else ''


def _positive(name: str, value, unit: str) -> float:
    x = _number(name, value, unit)
    if x <= 0.0:
        raise ValueError(f'{PREFIX}{name} = {x:g}{_unit(unit)} must be > 0')
    return x


@dataclass(frozen=True)
class EMGSettings:
    """
    Settings of one channel's chain (module docstring), validated on construction.

    Frequencies in Hz, times in s, the MVC envelope in V. ``band_upper_hz``, ``notch_hz`` and
    ``mvc`` may be None (no band edge, no notch, running-maximum normalisation). A value that
    cannot work raises ValueError naming the field (as the node's parameter ``emg_<field>``)
    and the reason.
    """

    rate_hz: float
    high_pass_hz: float = 30.0
    low_pass_hz: float = 6.0
    band_upper_hz: Optional[float] = None
    notch_hz: Optional[float] = None
    notch_q: float = 30.0
    mvc: Optional[float] = None
    calibration_s: float = 10.0
    delay_s: float = 0.015
    #: Time constants of the activation recursion [s]: by default the activation and
    #: deactivation time constants of De Groote et al. (2016) that ``muscle.py`` uses, taken
    #: here as the two poles of one linear filter; calibrate them per subject.
    tau1_s: float = 0.015
    tau2_s: float = 0.060
    #: A of the activation shape, -3 < A <= 0; -1 is the default of CEINMS'
    #: ExponentialActivation.
    shape_factor: float = -1.0

    def __post_init__(self):
        rate = _positive('rate_hz', self.rate_hz, 'Hz')
        limit = MAX_CUTOFF_FRACTION * rate
        values = {'rate_hz': rate}
        for name in ('high_pass_hz', 'low_pass_hz', 'band_upper_hz', 'notch_hz'):
            value = getattr(self, name)
            if value is None and name in ('band_upper_hz', 'notch_hz'):
                values[name] = None
                continue
            f = _positive(name, value, 'Hz')
            if f >= limit:
                raise ValueError(f'{PREFIX}{name} = {f:g} Hz is at or above '
                                 f'{MAX_CUTOFF_FRACTION:g} x the sample rate ({rate:g} Hz)')
            values[name] = f
        upper = values['band_upper_hz']
        if upper is not None and upper <= values['high_pass_hz']:
            raise ValueError(f'{PREFIX}band_upper_hz = {upper:g} Hz is not above '
                             f'{PREFIX}high_pass_hz = {values["high_pass_hz"]:g} Hz')
        values['notch_q'] = _positive('notch_q', self.notch_q, '')
        values['mvc'] = None if self.mvc is None else _positive('mvc', self.mvc, 'V')
        cal = _number('calibration_s', self.calibration_s, 's')
        if cal < 0.0:
            raise ValueError(f'{PREFIX}calibration_s = {cal:g} s must be >= 0')
        values['calibration_s'] = cal
        delay = _number('delay_s', self.delay_s, 's')
        if not 0.0 <= delay <= MAX_DELAY_S:
            raise ValueError(f'{PREFIX}delay_s = {delay:g} s is outside [0, {MAX_DELAY_S:g}] s')
        values['delay_s'] = delay
        na.coefficients(self.tau1_s, self.tau2_s, rate,
                        names=(f'{PREFIX}tau1_s', f'{PREFIX}tau2_s', f'{PREFIX}rate_hz'))
        values['tau1_s'] = float(self.tau1_s)
        values['tau2_s'] = float(self.tau2_s)
        values['shape_factor'] = na.check_shape_factor(self.shape_factor,
                                                       name=f'{PREFIX}shape_factor')
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @property
    def delay_samples(self) -> int:
        """Return the electromechanical delay in whole samples (``na.delay_samples``)."""
        return na.delay_samples(self.delay_s, self.rate_hz, name=f'{PREFIX}delay_s')

    @property
    def calibration_samples(self) -> int:
        """Return the calibration window in whole samples (rounded as the delay)."""
        return na.delay_samples(self.calibration_s, self.rate_hz, name=f'{PREFIX}calibration_s')

    @cached_property
    def coefficients(self) -> na.Coefficients:
        """Return the activation recursion's coefficients at this rate."""
        return na.coefficients(self.tau1_s, self.tau2_s, self.rate_hz)

    @cached_property
    def design(self) -> FilterDesign:
        """Return the filters of this chain (``design``)."""
        return design(self)


class FilterDesign(NamedTuple):
    """Second-order sections of the chain: before and after the rectification."""

    pre: np.ndarray  # high-pass, then the band's low-pass edge, then the notch
    post: np.ndarray  # the envelope low-pass


def design(settings: EMGSettings) -> FilterDesign:
    """Return the chain's second-order sections (scipy.signal.butter and iirnotch)."""
    fs = settings.rate_hz
    pre = [signal.butter(ORDER, settings.high_pass_hz, 'highpass', fs=fs, output='sos')]
    if settings.band_upper_hz is not None:
        pre.append(signal.butter(ORDER, settings.band_upper_hz, 'lowpass', fs=fs, output='sos'))
    if settings.notch_hz is not None:
        b, a = signal.iirnotch(settings.notch_hz, settings.notch_q, fs=fs)
        pre.append(signal.tf2sos(b, a))
    post = signal.butter(ORDER, settings.low_pass_hz, 'lowpass', fs=fs, output='sos')
    return FilterDesign(np.ascontiguousarray(np.vstack(pre)), np.ascontiguousarray(post))


class SOSStream:
    """
    A cascade of second-order sections over (samples, channels), state carried per channel.

    Each section runs in direct form II transposed (scipy.signal.lfilter, as sosfilt runs it);
    ``state`` is (sections, 2, channels), sosfilt's ``zi`` layout for axis 0. With
    ``steady_start`` a channel's state is set, at its first sample after a reset, to the
    steady state of a constant input equal to that sample (scipy.signal.sosfilt_zi);
    otherwise it starts at rest (0).
    """

    def __init__(self, sos, n_channels: int, steady_start: bool = False):
        self.sos = np.asarray(sos, dtype=float)
        self.n_channels = int(n_channels)
        self.steady_start = steady_start
        self._sections = [(s[:3].copy(), s[3:].copy()) for s in self.sos]
        self._unit = signal.sosfilt_zi(self.sos) if steady_start else None
        self.state = np.zeros((len(self.sos), 2, self.n_channels))
        self.started = np.zeros(self.n_channels, dtype=bool)

    def reset(self, cols=slice(None)) -> None:
        """Put the channels ``cols`` back at rest (their next sample starts them)."""
        self.state[:, :, cols] = 0.0
        self.started[cols] = False

    def process(self, x: np.ndarray, cols=slice(None)) -> np.ndarray:
        """Filter x (samples, len(cols)) of the channels ``cols``; return the output."""
        if len(x) == 0:
            return np.empty_like(x)
        state = self.state[:, :, cols]
        if self.steady_start:
            fresh = ~self.started[cols]
            if fresh.any():
                state[:, :, fresh] = self._unit[:, :, None] * x[0, fresh]
                self.started[cols] = True
        y = x
        for i, (b, a) in enumerate(self._sections):
            y, state[i] = signal.lfilter(b, a, y, axis=0, zi=state[i])
        self.state[:, :, cols] = state
        return y


def zero_lag(x: np.ndarray, sos: np.ndarray) -> np.ndarray:
    """
    Filter x (samples,) forward and backward (scipy.signal.sosfiltfilt): no lag, |H|^2.

    sosfiltfilt's default odd extension, shortened when the record is shorter than it.
    """
    x = np.asarray(x, dtype=float)
    if len(x) == 0:
        return x.copy()
    ntaps = 2 * len(sos) + 1
    ntaps -= min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum())
    padlen = min(3 * ntaps, len(x) - 1)
    return signal.sosfiltfilt(sos, x, padlen=padlen)


class EMGOutput(NamedTuple):
    """One chunk's outputs, each (samples,) for a channel or (samples, channels)."""

    envelope: np.ndarray  # rectified, low-passed EMG [V]
    excitation: np.ndarray  # e, normalised and clipped, before the delay [-]
    neural_activation: np.ndarray  # u [-]
    activation: np.ndarray  # a [-]
    dropped: object  # samples of the chunk dropped as non-finite: int, or (channels,) ints


def _mvcs(settings: EMGSettings, n_channels: int, mvc) -> np.ndarray:
    """Return the per-channel MVC envelopes [V] (NaN: running maximum), validated."""
    if mvc is None:
        value = math.nan if settings.mvc is None else settings.mvc
        return np.full(n_channels, value)
    if isinstance(mvc, (str, bytes)) or not isinstance(mvc, Sequence):
        raise ValueError(f'{PREFIX}mvc = {mvc!r} is not a sequence of {n_channels} values '
                         '(V, or None)')
    if len(mvc) != n_channels:
        raise ValueError(f'{PREFIX}mvc has {len(mvc)} values for {n_channels} channels')
    return np.array([math.nan if m is None else _positive(f'mvc[{j}]', m, 'V')
                     for j, m in enumerate(mvc)])


def _samples(samples, n_channels: int, one: bool) -> np.ndarray:
    """Return samples as a float (rows, channels) array, or raise ValueError saying why."""
    x = np.asarray(samples)
    if x.dtype.kind not in 'iuf':
        raise ValueError(f'samples of dtype {x.dtype} are not real numbers [V]')
    x = x.astype(float, copy=False)
    if one and x.ndim == 1:
        return x.reshape(-1, 1)
    if x.ndim != 2 or x.shape[1] != n_channels:
        expected = '(samples,)' if one else f'(samples, {n_channels})'
        raise ValueError(f'samples have shape {x.shape}, expected {expected}')
    return x


@jit
def normalise_run(env, e, peak, seen, mvc, calibration):
    """
    Write the excitation e of the envelope env (samples, channels) [V]; carry the normaliser.

    A channel with an MVC envelope mvc[j] > 0 [V] gets env / mvc; one with mvc[j] NaN gets
    env / (running maximum of env, peak[j] before the first row), 0 while fewer than
    ``calibration`` samples (seen[j] before the first row) have been seen or while the
    maximum is not positive. e is clipped to [0, 1]; peak and seen are updated. Arrays are
    float64 (seen int64) and C-contiguous.
    """
    n, m = env.shape
    for j in range(m):
        top = peak[j]
        count = seen[j]
        scale = mvc[j]
        for i in range(n):
            x = env[i, j]
            if x > top:
                top = x
            if scale == scale:  # an MVC (not NaN)
                v = x / scale
            elif count >= calibration and top > 0.0:
                v = x / top
            else:
                v = 0.0
            e[i, j] = min(1.0, max(0.0, v))
            count += 1
        peak[j] = top
        seen[j] = count


class EMGChannels:
    """
    The live chain of ``n_channels`` channels sharing one ``EMGSettings``.

    ``process(samples)`` takes a chunk (samples, channels) of any length and returns an
    ``EMGOutput`` of (samples, channels) arrays; the channels are filtered together (one call
    per filter section for all of them). ``mvc`` gives each channel's MVC envelope [V] (None
    for a channel normalised by its running maximum); without it ``settings.mvc`` applies
    to every channel. ``dropped`` counts the samples dropped per channel, ``gaps`` the jumps
    of the sample index.
    """

    def __init__(self, settings: EMGSettings, n_channels: int = 1, mvc=None):
        if not isinstance(settings, EMGSettings):
            raise ValueError(f'settings = {settings!r} is not an EMGSettings')
        if (isinstance(n_channels, bool) or not isinstance(n_channels, (int, np.integer))
                or n_channels < 1):
            raise ValueError(f'n_channels = {n_channels!r} must be a whole number >= 1')
        self.n_channels = int(n_channels)
        self.mvc = _mvcs(settings, self.n_channels, mvc)
        self._build(settings)

    def _build(self, settings: EMGSettings) -> None:
        self.settings = settings
        d = settings.design
        self._pre = SOSStream(d.pre, self.n_channels, steady_start=True)
        self._post = SOSStream(d.post, self.n_channels)
        self._coef = settings.coefficients
        self._line_length = settings.delay_samples + na.LEAD_SAMPLES
        self._calibration = settings.calibration_samples
        self.reset()

    def reset(self) -> None:
        """Restart the whole chain: filters, normalisation, delay, activation, counters."""
        self.peak = np.zeros(self.n_channels)
        self.seen = np.zeros(self.n_channels, dtype=np.int64)
        self.dropped = np.zeros(self.n_channels, dtype=np.int64)
        self.gaps = 0
        self.next_index = None
        self._restart()

    def _restart(self) -> None:
        """Put the filters, the delay line and the activation at rest (keep the normaliser)."""
        self._pre.reset()
        self._post.reset()
        self._line = np.zeros((self._line_length, self.n_channels))
        self._act = np.zeros((2, self.n_channels))
        self._last = (np.zeros(self.n_channels),) * 4  # the outputs of the previous sample

    def set_rate(self, rate_hz) -> bool:
        """
        Take the sample rate ``rate_hz`` [Hz]; return True when it changed the chain.

        A new rate restarts the whole chain (``reset``) with the settings at that rate; a rate
        the settings cannot work at raises ValueError and leaves the chain as it was.
        """
        rate = _positive('rate_hz', rate_hz, 'Hz')
        if rate == self.settings.rate_hz:
            return False
        self._build(replace(self.settings, rate_hz=rate))
        return True

    def at_index(self, first_index) -> int:
        """
        Take the index of the next chunk's first sample; return the jump (0: contiguous).

        The expected index is the previous chunk's first index plus its length. A jump (a
        gap > 0, or a repeat or restart of the stream < 0) restarts the filters, the delay
        line and the activation from rest (the normaliser is kept) and is counted in
        ``gaps``. The first call only sets the index.
        """
        if (isinstance(first_index, (bool, np.bool_))
                or not isinstance(first_index, (int, np.integer)) or first_index < 0):
            raise ValueError(f'first_index = {first_index!r} must be a whole number >= 0')
        first = int(first_index)
        jump = 0 if self.next_index is None else first - self.next_index
        if jump != 0:
            self._restart()
            self.gaps += 1
        self.next_index = first
        return jump

    def process(self, samples, first_index=None, rate_hz=None) -> EMGOutput:
        """
        Run a chunk (samples, channels) [V] through the chain; return its ``EMGOutput``.

        ``rate_hz`` and ``first_index``, when given, go to ``set_rate`` and ``at_index``
        first.
        """
        x = _samples(samples, self.n_channels, one=False)
        return self._process(x, first_index, rate_hz)

    def _process(self, x: np.ndarray, first_index, rate_hz) -> EMGOutput:
        if rate_hz is not None:
            self.set_rate(rate_hz)
        if first_index is not None:
            self.at_index(first_index)
        n = len(x)
        if self.next_index is not None:
            self.next_index += n
        if n == 0 or np.abs(x).max() <= MAX_ABS_V:  # False for a NaN too
            out = self._run(x, slice(None))
            if n:
                self._last = tuple(o[-1].copy() for o in out)
            return EMGOutput(*out, np.zeros(self.n_channels, dtype=np.int64))
        good = np.isfinite(x) & (np.abs(x) <= MAX_ABS_V)
        dropped = n - good.sum(axis=0)
        self.dropped += dropped
        out = [np.empty((n, self.n_channels)) for _ in range(4)]
        whole = np.flatnonzero(dropped == 0)
        if len(whole):
            for o, v in zip(out, self._run(np.ascontiguousarray(x[:, whole]), whole)):
                o[:, whole] = v
        for j in np.flatnonzero(dropped):
            rows = np.flatnonzero(good[:, j])
            values = self._run(x[rows, j:j + 1], np.array([j]))
            # the output of the last kept sample at or before each row (the carried one
            # before the first)
            at = np.searchsorted(rows, np.arange(n), side='right')
            for k, (o, v) in enumerate(zip(out, values)):
                o[:, j] = np.concatenate(([self._last[k][j]], v[:, 0]))[at]
        if n:
            self._last = tuple(o[-1].copy() for o in out)
        return EMGOutput(*out, dropped.astype(np.int64))

    def _run(self, x: np.ndarray, cols) -> tuple:
        """Run finite samples x (rows, len(cols)) of the channels ``cols``; return 4 arrays."""
        y = self._pre.process(x, cols)
        env = self._post.process(np.abs(y), cols)
        e = self._normalise(env, cols)
        line = self._line[:, cols]
        full = np.concatenate((line, e))
        self._line[:, cols] = full[len(e):]
        delayed = np.ascontiguousarray(full[:len(e)])
        u = np.empty_like(delayed)
        a = np.empty_like(delayed)
        state = np.ascontiguousarray(self._act[:, cols])
        c = self._coef
        na.neural_run(delayed, u, a, state, c.alpha, c.beta1, c.beta2,
                      self.settings.shape_factor)
        self._act[:, cols] = state
        return env, e, u, a

    def _normalise(self, env: np.ndarray, cols) -> np.ndarray:
        """Return the excitation for the envelope rows env of the channels ``cols``."""
        e = np.empty_like(env)
        peak = np.ascontiguousarray(self.peak[cols])
        seen = np.ascontiguousarray(self.seen[cols])
        normalise_run(np.ascontiguousarray(env), e, peak, seen,
                      np.ascontiguousarray(self.mvc[cols]), self._calibration)
        self.peak[cols] = peak
        self.seen[cols] = seen
        return e


class EMGChannel:
    """
    The live chain of one channel (``EMGChannels`` with one channel, 1-D in and out).

    ``process(samples)`` takes a chunk (samples,) [V] of any length and returns an
    ``EMGOutput`` of (samples,) arrays and the number of samples dropped; ``reset``,
    ``at_index`` and ``set_rate`` are those of ``EMGChannels``.
    """

    def __init__(self, settings: EMGSettings):
        self.chain = EMGChannels(settings, 1)

    @property
    def settings(self) -> EMGSettings:
        return self.chain.settings

    @property
    def dropped(self) -> int:
        """Return the samples dropped since the last reset."""
        return int(self.chain.dropped[0])

    @property
    def gaps(self) -> int:
        """Return the index jumps seen since the last reset."""
        return self.chain.gaps

    @property
    def peak(self) -> float:
        """Return the running maximum of the envelope [V]."""
        return float(self.chain.peak[0])

    def reset(self) -> None:
        """Restart the whole chain (``EMGChannels.reset``)."""
        self.chain.reset()

    def at_index(self, first_index) -> int:
        """Take the next chunk's first sample index (``EMGChannels.at_index``)."""
        return self.chain.at_index(first_index)

    def set_rate(self, rate_hz) -> bool:
        """Take the sample rate (``EMGChannels.set_rate``)."""
        return self.chain.set_rate(rate_hz)

    def process(self, samples, first_index=None, rate_hz=None) -> EMGOutput:
        """Run a chunk (samples,) [V]; return its ``EMGOutput`` (1-D arrays, int dropped)."""
        x = _samples(samples, 1, one=True)
        out = self.chain._process(x, first_index, rate_hz)
        return EMGOutput(*(o[:, 0] for o in out[:4]), int(out.dropped[0]))


class OfflineResult(NamedTuple):
    """The chain over a whole record, each array the shape of the input."""

    envelope: np.ndarray  # [V]
    excitation: np.ndarray  # [-]
    neural_activation: np.ndarray  # [-]
    activation: np.ndarray  # [-]
    filtering: str  # 'zero-lag' (sosfiltfilt) or 'causal' (the live chain)
    normalisation: tuple  # per channel: 'mvc', 'running maximum' or 'record maximum'
    dropped: np.ndarray  # samples dropped per channel


#: The normalisations ``process_offline`` offers when a channel has no MVC.
NORMALISATIONS = ('running maximum', 'record maximum')


def process_offline(samples, settings: EMGSettings, zero_lag: bool = True, mvc=None,
                    normalisation: str = 'running maximum') -> OfflineResult:
    """
    Run the chain over a whole record (samples,) or (samples, channels) [V].

    ``zero_lag``: the filters run forward and backward (scipy.signal.sosfiltfilt, magnitude
    squared, no lag); otherwise causally, as the live chain runs them (with
    ``normalisation='running maximum'`` the result is then the live chain's). A channel
    without an MVC envelope (``mvc`` per channel, else ``settings.mvc``) is normalised by
    its running maximum after the calibration window, as live, or with
    ``normalisation='record maximum'`` by the maximum of its envelope over the record. The
    delay and the activation are causal in both cases. Samples are dropped as live.
    """
    if normalisation not in NORMALISATIONS:
        raise ValueError(f'normalisation = {normalisation!r} is not one of {NORMALISATIONS}')
    if not isinstance(settings, EMGSettings):
        raise ValueError(f'settings = {settings!r} is not an EMGSettings')
    raw = np.asarray(samples)
    one = raw.ndim == 1
    x = _samples(raw, raw.shape[1] if raw.ndim == 2 else 1, one=one)
    n, n_channels = x.shape
    mvcs = _mvcs(settings, n_channels, mvc)
    names = tuple('mvc' if not math.isnan(m) else normalisation for m in mvcs)
    d = settings.design
    bare = replace(settings, mvc=None)
    outs = [np.zeros((n, n_channels)) for _ in range(4)]
    dropped = np.zeros(n_channels, dtype=np.int64)
    for j in range(n_channels):
        rows = np.flatnonzero(np.isfinite(x[:, j]) & (np.abs(x[:, j]) <= MAX_ABS_V))
        dropped[j] = n - len(rows)
        if len(rows) == 0:
            continue
        xj = x[rows, j]
        if zero_lag:
            env = zero_lag_envelope(xj, d)
        else:
            env = EMGChannels(bare, 1).process(xj.reshape(-1, 1)).envelope[:, 0]
        if math.isnan(mvcs[j]) and normalisation == 'record maximum':
            top = env.max()
            e = np.clip(env / top, 0.0, 1.0) if top > 0.0 else np.zeros_like(env)
        else:
            e = np.empty((len(env), 1))
            normalise_run(np.ascontiguousarray(env.reshape(-1, 1)), e, np.zeros(1),
                          np.zeros(1, dtype=np.int64), mvcs[j:j + 1].copy(),
                          settings.calibration_samples)
            e = e[:, 0]
        act = na.NeuralActivation(settings.tau1_s, settings.tau2_s, settings.rate_hz,
                                  settings.shape_factor, delay=settings.delay_samples)
        u, a = act.process(e)
        at = np.searchsorted(rows, np.arange(n), side='right')
        for o, v in zip(outs, (env, e, u, a)):
            o[:, j] = np.concatenate(([0.0], v))[at]
    pick = (lambda a: a[:, 0]) if one else (lambda a: a)
    return OfflineResult(*(pick(o) for o in outs), 'zero-lag' if zero_lag else 'causal',
                         names, dropped)


def zero_lag_envelope(x: np.ndarray, d: FilterDesign) -> np.ndarray:
    """Return the envelope of x (samples,) with every filter run forward and backward."""
    return zero_lag(np.abs(zero_lag(x, d.pre)), d.post)


def warm_up() -> None:
    """Run every kernel of the chain once on a short record (compiles them with numba)."""
    x = 1e-5 * np.sin(np.arange(100.0)).reshape(-1, 2)
    EMGChannels(EMGSettings(rate_hz=1000.0, calibration_s=0.01), 2).process(x, first_index=0)
