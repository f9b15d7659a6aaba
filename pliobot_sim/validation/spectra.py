"""Peaks of a free vibration's spectrum: the natural frequencies a measured trace rings at.

    peaks = spectral_peaks_hz(trace, dt_s)                 # (N, 2): frequency Hz, magnitude
    frequencies_hz = merge_peaks_hz([peaks_x, peaks_y], width_hz)

pliobot_sim.validation.lifted_leg measures the lifted leg's modes with them;
test/sim/test_lifted_leg.py holds the peak finder to tones of known frequency.
"""

from __future__ import annotations

import numpy as np


def spectral_peaks_hz(signal, dt_s: float, min_relative: float = 0.05, pad: int = 8) -> np.ndarray:
    """Peaks (N, 2: frequency Hz, magnitude) of a Hann-windowed, zero-padded spectrum, each
    refined by a parabola through the log magnitudes of its three bins; peaks below
    `min_relative` of the largest are dropped (Hann's first sidelobe is 0.03)."""
    x = np.asarray(signal, float)
    x = (x - x.mean()) * np.hanning(len(x))
    n = pad * len(x)
    mag = np.abs(np.fft.rfft(x, n))
    inner = mag[1:-1]
    i = (
        1
        + np.nonzero((inner > mag[:-2]) & (inner >= mag[2:]) & (inner >= min_relative * mag.max()))[
            0
        ]
    )
    a, b, c = np.log(mag[i - 1]), np.log(mag[i]), np.log(mag[i + 1])
    shift = 0.5 * (a - c) / (a - 2 * b + c)
    return np.column_stack([(i + shift) / (n * dt_s), mag[i]])


def merge_peaks_hz(peaks, width_hz: float) -> np.ndarray:
    """Frequencies of peak lists from several signals, peaks closer than `width_hz` merged
    (magnitude-weighted mean), ascending."""
    allp = sorted(tuple(p) for p in np.concatenate([np.asarray(p).reshape(-1, 2) for p in peaks]))
    groups = []
    for f, m in allp:
        if groups and f - groups[-1][-1][0] < width_hz:
            groups[-1].append((f, m))
        else:
            groups.append([(f, m)])
    return np.array([sum(f * m for f, m in g) / sum(m for _, m in g) for g in groups])
