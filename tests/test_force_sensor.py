"""Force sensor: SNR-referred noise, reproducibility, low-pass filter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvms_wbc.exceptions import NonFiniteError, ParameterError, ShapeError
from uvms_wbc.force_sensor import ForceSensor


def _run(sensor: ForceSensor, true_force: float, n: int) -> np.ndarray:
    return np.array([sensor.measure(true_force) for _ in range(n)])


def test_noise_std_definition() -> None:
    assert ForceSensor(snr_db=10.0, reference_force=10.0).noise_std == pytest.approx(10.0 / math.sqrt(10.0))
    assert ForceSensor(snr_db=20.0, reference_force=-5.0).noise_std == pytest.approx(0.5)
    assert ForceSensor(snr_db=math.inf).noise_std == 0.0


def test_requested_snr_is_met_statistically() -> None:
    sensor = ForceSensor(snr_db=10.0, reference_force=10.0, seed=1)
    y = _run(sensor, 0.0, 20_000)  # the true force is 0 at the start of a run: noise is still 3.16 N
    assert np.std(y) == pytest.approx(3.1623, rel=0.02)
    assert abs(np.mean(y)) < 4 * 3.1623 / math.sqrt(y.size)
    y10 = _run(sensor, 10.0, 20_000)   # 20,000 samples: the standard deviation to ~0.5 %, the SNR to ~0.04 dB
    snr = 10 * math.log10(10.0**2 / np.var(y10 - 10.0))
    assert snr == pytest.approx(10.0, abs=0.2)


def test_same_seed_same_samples_different_seed_different() -> None:
    a = _run(ForceSensor(seed=42), 10.0, 50)
    b = _run(ForceSensor(seed=42), 10.0, 50)
    c = _run(ForceSensor(seed=43), 10.0, 50)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_reset_replays_the_sequence() -> None:
    sensor = ForceSensor(seed=5, cutoff_hz=5.0, dt=1e-3)
    a = _run(sensor, 3.0, 30)
    sensor.reset()
    np.testing.assert_array_equal(_run(sensor, 3.0, 30), a)


def test_no_noise_at_infinite_snr() -> None:
    assert ForceSensor(snr_db=math.inf, seed=0).measure(7.5) == 7.5


def test_filter_reduces_variance_as_predicted() -> None:
    dt = 1e-3
    raw = ForceSensor(seed=9)
    filt = ForceSensor(seed=9, cutoff_hz=20.0, dt=dt)
    y_raw = _run(raw, 10.0, 40_000)
    y_f = _run(filt, 10.0, 40_000)[1000:]  # past the start-up transient
    alpha = filt.alpha
    assert alpha == pytest.approx(1.0 - math.exp(-2 * math.pi * 20.0 * dt))
    assert np.var(y_f) < 0.2 * np.var(y_raw)
    assert np.var(y_f) == pytest.approx(raw.noise_std**2 * alpha / (2.0 - alpha), rel=0.1)
    assert np.mean(y_f) == pytest.approx(10.0, abs=0.1)


def test_filter_tracks_a_step_with_its_time_constant() -> None:
    dt, fc = 1e-3, 2.0
    sensor = ForceSensor(snr_db=math.inf, cutoff_hz=fc, dt=dt)
    sensor.measure(0.0)
    tau = 1.0 / (2 * math.pi * fc)
    n = round(tau / dt)
    y = _run(sensor, 10.0, n)
    assert y[-1] == pytest.approx(10.0 * (1 - math.exp(-n * dt / tau)), rel=1e-9)


def test_vector_measurement_has_independent_channels() -> None:
    sensor = ForceSensor(seed=3)
    y = np.array([sensor.measure(np.zeros(6)) for _ in range(20_000)])
    assert y.shape == (20_000, 6)
    c = np.corrcoef(y.T)
    assert np.max(np.abs(c - np.eye(6))) < 0.05


def test_bad_arguments() -> None:
    with pytest.raises(ParameterError):
        ForceSensor(cutoff_hz=5.0)  # dt missing
    with pytest.raises(ParameterError):
        ForceSensor(cutoff_hz=-1.0, dt=1e-3)
    with pytest.raises(ParameterError):
        ForceSensor(dt=0.0)
    with pytest.raises(ParameterError):
        ForceSensor(snr_db=math.nan)
    with pytest.raises(NonFiniteError):
        ForceSensor(reference_force=math.inf)
    with pytest.raises(NonFiniteError):
        ForceSensor(seed=0).measure(math.nan)
    sensor = ForceSensor(seed=0, cutoff_hz=5.0, dt=1e-3)
    sensor.measure(np.zeros(3))
    with pytest.raises(ShapeError):
        sensor.measure(np.zeros(6))


@pytest.mark.parametrize(("cutoff", "freqs"), [(50.0, [5.0, 50.0, 200.0]), (0.4, [0.1, 0.4, 2.0])])
def test_filter_gain_and_phase_are_its_discrete_transfer_function(cutoff, freqs):
    """z_k = z_(k-1) + a (y_k - z_(k-1)) is H(z) = a / (1 - (1 - a) z^-1), a = 1 - exp(-2 pi f_c dt): a long
    sine through the sensor (no noise), fitted once the start has died out, has gain |H| and phase arg H at
    z = exp(i 2 pi f dt)."""
    dt = 1e-3
    a = 1.0 - np.exp(-2.0 * np.pi * cutoff * dt)
    settle = int(12.0 / (2.0 * np.pi * cutoff * dt)) + 1           # 12 time constants: e^-12 of the start left
    for f in freqs:
        sensor = ForceSensor(snr_db=np.inf, cutoff_hz=cutoff, dt=dt)
        k = np.arange(settle + int(4.0 / (f * dt)))                   # then four periods to fit
        u = np.sin(2.0 * np.pi * f * dt * k)
        y = np.array([sensor.measure(x) for x in u])
        tail = slice(settle, None)
        basis = np.column_stack([np.sin(2.0 * np.pi * f * dt * k[tail]), np.cos(2.0 * np.pi * f * dt * k[tail])])
        s, c = np.linalg.lstsq(basis, y[tail], rcond=None)[0]
        H = a / (1.0 - (1.0 - a) * np.exp(-2j * np.pi * f * dt))
        assert np.hypot(s, c) == pytest.approx(abs(H), rel=1e-5), f
        assert np.arctan2(c, s) == pytest.approx(np.angle(H), abs=1e-5), f


def test_filter_step_response_is_geometric():
    """A unit step after a zero first sample: z_k = 1 - (1 - a)^k exactly."""
    dt, fc = 1e-3, 20.0
    sensor = ForceSensor(snr_db=np.inf, cutoff_hz=fc, dt=dt)
    a = 1.0 - np.exp(-2.0 * np.pi * fc * dt)
    out = np.array([sensor.measure(0.0)] + [sensor.measure(1.0) for _ in range(50)])
    np.testing.assert_allclose(out, 1.0 - (1.0 - a) ** np.arange(51), rtol=0, atol=1e-14)


def test_noise_level_is_the_snr_on_the_reference_force():
    for snr, ref in [(10.0, 10.0), (20.0, 10.0), (0.0, 3.0), (6.0, -4.0)]:
        sensor = ForceSensor(snr_db=snr, reference_force=ref, seed=1)
        assert sensor.noise_std == pytest.approx(abs(ref) * 10.0 ** (-snr / 20.0))
        x = np.array([sensor.measure(0.0) for _ in range(20000)])
        assert np.std(x) == pytest.approx(abs(ref) * 10.0 ** (-snr / 20.0), rel=0.03)
        assert abs(np.mean(x)) < 4.0 * sensor.noise_std / np.sqrt(x.size)


def test_defaults_properties_and_the_documented_noise_draws():
    """Defaults are the paper's (10 dB on f* = 10 N); each sample is f + sigma w with w the seeded PCG64
    standard normal draws, in order."""
    sensor = ForceSensor(seed=7)
    assert sensor.snr_db == 10.0 and sensor.reference_force == 10.0 and sensor.cutoff_hz is None
    assert sensor.noise_std == pytest.approx(10.0 / 10.0 ** 0.5)
    w = np.random.default_rng(7).standard_normal(4)
    got = [sensor.measure(f) for f in (1.0, 2.0, 3.0, 4.0)]
    np.testing.assert_allclose(got, np.array([1.0, 2.0, 3.0, 4.0]) + sensor.noise_std * w, rtol=1e-14)
    assert isinstance(got[0], float)
    filtered = ForceSensor(snr_db=math.inf, cutoff_hz=2.0, dt=0.01)
    assert filtered.cutoff_hz == 2.0 and "cutoff_hz=2.0" in repr(filtered) and "dt=0.01" in repr(filtered)
    out = ForceSensor(snr_db=math.inf).measure(np.array([1, 2]))
    assert out.dtype == float and out.tolist() == [1.0, 2.0]


def test_bad_filter_settings_are_refused_and_named():
    for kwargs, text in [({"cutoff_hz": 0.0, "dt": 1e-3}, "cutoff_hz"), ({"cutoff_hz": 1.0}, "dt is required"),
                         ({"cutoff_hz": 1.0, "dt": 0.0}, "dt must be > 0"),
                         ({"cutoff_hz": 1.0, "dt": math.inf}, "dt must be > 0"), ({"dt": -1.0}, "dt must be > 0"),
                         ({"snr_db": math.nan}, "snr_db"), ({"reference_force": math.inf}, "reference_force")]:
        with pytest.raises((ParameterError, NonFiniteError), match=text):
            ForceSensor(**kwargs)
    sensor = ForceSensor(snr_db=math.inf, cutoff_hz=1.0, dt=1e-3)
    sensor.measure(np.zeros(3))
    with pytest.raises(ShapeError, match="differs"):
        sensor.measure(np.zeros(2))
    with pytest.raises(NonFiniteError, match="true_force"):
        sensor.measure(math.nan)


def test_a_block_of_standard_normals_is_the_seeded_stream_the_scalar_samples_draw():
    # the documented stream: PCG64 seeded with `seed`, one standard normal per scalar sample
    expected = np.random.default_rng(7).standard_normal(6)
    block, one = ForceSensor(snr_db=20.0, seed=7), ForceSensor(snr_db=20.0, seed=7)   # sigma = 10/10 = 1 N
    np.testing.assert_allclose(block.standard_normals(4), expected[:4], rtol=0, atol=1e-15)
    np.testing.assert_allclose([one.measure(0.0) for _ in range(4)], one.noise_std * expected[:4], atol=1e-15)
    # after the block, the scalar samples go on where the block stopped
    np.testing.assert_allclose([block.measure(0.0) for _ in range(2)], expected[4:], atol=1e-15)
    assert ForceSensor(snr_db=math.inf, seed=7).standard_normals(4).shape == (0,)      # no noise: no draws


def test_raw_is_the_unfiltered_sample_nan_before_the_first_and_after_reset():
    sensor = ForceSensor(snr_db=10.0, seed=3, cutoff_hz=1.0, dt=0.01)
    assert isinstance(sensor.raw, float) and math.isnan(sensor.raw)
    w = np.random.default_rng(3).standard_normal(2)
    sigma = 10.0 / 10.0 ** 0.5
    first, second = sensor.measure(4.0), sensor.measure(4.0)
    assert isinstance(first, float) and isinstance(sensor.raw, float)
    assert sensor.raw == pytest.approx(4.0 + sigma * w[1], abs=1e-12)       # before the low-pass
    alpha = 1.0 - math.exp(-2.0 * math.pi * 0.01)
    y0, y1 = 4.0 + sigma * w
    assert second == pytest.approx(y0 + alpha * (y1 - y0), abs=1e-12)         # after it
    sensor.reset()
    assert math.isnan(sensor.raw)


def test_a_sample_period_without_a_filter_is_accepted():
    sensor = ForceSensor(snr_db=math.inf, dt=0.01)
    assert sensor.measure(2.5) == 2.5 and sensor.alpha is None
    assert isinstance(sensor.raw, float) and sensor.raw == 2.5          # a scalar reads as a float, noise or not


def test_the_noise_is_one_stream_across_blocks_scalar_samples_and_a_reset():
    """Block draws that cross the sensor's drawing ahead (DRAW_BLOCK numbers per generator call), scalar and
    vector samples in between: one stream, the seed's generator's numbers in order, read-only; a reset
    restarts it."""
    from uvms_wbc.force_sensor import DRAW_BLOCK

    sensor = ForceSensor(snr_db=10.0, seed=42)
    stream = np.random.default_rng(42).standard_normal(3 * DRAW_BLOCK)
    sizes = [DRAW_BLOCK - 3, 5, 1, DRAW_BLOCK + 7, 2]
    got, used = [], 0
    for size in sizes:
        block = sensor.standard_normals(size)
        assert not block.flags.writeable
        got.append(block.copy())
        used += size
        got.append(np.atleast_1d(sensor.measure(0.0)) / sensor.noise_std)     # one scalar sample
        used += 1
    got.append(np.asarray(sensor.measure(np.zeros(3))) / sensor.noise_std)   # a 3-channel sample
    used += 3
    np.testing.assert_allclose(np.concatenate(got), stream[:used], rtol=1e-15, atol=0)
    sensor.reset()
    np.testing.assert_array_equal(sensor.standard_normals(10), stream[:10])
