"""Channel screening (estimators.screening) on faults injected by railenv.measure."""

import numpy as np
import pytest

from estimators.screening import screen_channels
from railenv.faults import ClippingFault, DropoutFault, GainFault, SpikeFault


def _faulty(fault_kind):
    """Four channels of unit Gaussian noise (200 s at 100 Hz), the fault (if any) on
    channel 2."""
    rng = np.random.default_rng(3)
    fs, n = 100.0, 20_000
    x = rng.standard_normal((n, 4))
    t = np.arange(n) / fs
    if fault_kind is not None:
        x[:, 2] = fault_kind.apply(x[:, 2], t, *((np.random.default_rng(4),)
                                               if isinstance(fault_kind, SpikeFault) else ()))
    return x, fs


@pytest.mark.parametrize("fault, reason", [
    (DropoutFault("s", 50.0, 10.0), "dropout"),
    (DropoutFault("s", 50.0, 10.0, mode="hold"), "dropout"),
    (DropoutFault("s", 50.0, 10.0, mode="nan"), "missing"),
    (SpikeFault("s", 0.2, 20.0), "spikes"),
    (ClippingFault("s", 1.5), "clipping"),
])
def test_each_detectable_fault_rejects_exactly_its_channel(fault, reason):
    x, fs = _faulty(fault)
    screen = screen_channels(x, fs)
    assert screen.ok.tolist() == [True, True, False, True]
    assert screen.reasons[2].startswith(reason)


def test_healthy_channels_and_a_gain_error_pass():
    """Gaussian data never trip the 10-σ spike test, and a gain error is invisible on one
    channel (it needs a redundant sensor)."""
    x, fs = _faulty(None)
    assert screen_channels(x, fs).ok.all()
    x[:, 2] *= 0.25  # GainFault("s", 0.25)
    assert GainFault("s", 0.25).factor == 0.25
    assert screen_channels(x, fs).n_rejected == 0


def test_screening_rejects_bad_input():
    with pytest.raises(ValueError, match="n_samples, n_channels"):
        screen_channels(np.ones(10), 100.0)
    with pytest.raises(ValueError, match="fs_hz"):
        screen_channels(np.ones((10, 2)), 0.0)


def test_a_defect_s_ringing_is_not_a_spike_but_a_lone_sample_is():
    """The axle-box samples (in robust σ) around an 11 mm, 1.5 m cosine dip at 25 m/s
    (FRA seed 9, Z31, 200 Hz): the ringing leaves −10.4 σ between 3.6 and 3.3 σ, 20 ms after
    the 12.7 σ peak. Alone, the same −10.4 σ sample is a spike."""
    rng = np.random.default_rng(5)
    x = rng.standard_normal((40_000, 2))
    transient = [4.9, 10.7, 12.7, 5.9, 1.5, -3.6, -10.4, -3.3, 2.3, -1.0]
    x[20_000:20_010, 0] = transient
    x[20_000:20_010, 1] = 0.0
    x[20_006, 1] = -10.4
    screen = screen_channels(x, 200.0)
    assert screen.ok[0], screen.reasons
    assert not screen.ok[1] and "spikes: 1 isolated" in screen.reasons[1]
