# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The figures of ``stewart bag analyze`` are legible (issue 15 item 18).

Before: every series of more than 2,000 samples was drawn as a zero-width min/max fill (legend
patches, traces of a few pixels) and panels of 1e-13 rounding noise were scaled up as data.
Now: lines, or for long runs a band with its bounds drawn as lines; panels that are zero to
rounding are marked on a fixed scale. Checked on the drawn artists and on the PNGs' pixels.
"""

import numpy as np
import pytest

from stewart_platform.app.bag import analyze as an
from stewart_platform.app.bag import synthetic as syn
from stewart_platform.kinematics import leg_lengths
from stewart_platform.preset import load_preset
from stewart_platform.rotations import pose7_of_poses
from stewart_sim import report


def _figure():
    fig = report.new_figure((4.0, 3.0))
    return fig, fig.subplots()


@pytest.mark.model
@pytest.mark.parametrize('n', [500, 60_000, 600_000])
def test_long_series_are_lines_or_a_band_between_lines(n):
    t = np.arange(n) * 1e-3
    y = np.sin(2 * np.pi * t)
    fig, ax = _figure()
    k = report.plot_series(ax, t, y, 'C0', 'x', lw=1.2)
    lines = ax.get_lines()
    assert lines and all(line.get_linewidth() >= 1.0 for line in lines)
    assert ax.get_legend_handles_labels()[1] == ['x']
    assert type(ax.get_legend_handles_labels()[0][0]).__name__ == 'Line2D'
    drawn = np.concatenate([line.get_ydata() for line in lines])
    assert drawn.size <= 2 * report.PLOT_POINTS
    if n > report.PLOT_POINTS:
        assert k > 1 and len(lines) == 2
        hi, lo = lines[0].get_ydata(), lines[1].get_ydata()
        # the band's bounds are the series' own extremes, block by block
        assert hi.max() == y.max() and lo.min() == y.min() and np.all(hi >= lo)
    else:
        assert k == 1 and np.array_equal(lines[0].get_ydata(), y)


@pytest.mark.model
def test_rounding_noise_is_marked_not_drawn_as_data():
    fig, ax = _figure()
    noise = 1e-13 * np.random.default_rng(0).standard_normal(1000)
    report.plot_series(ax, np.arange(1000), noise, 'C3')
    assert report.mark_if_zero(ax, noise, 1e-6, 'mm')
    assert ax.get_ylim() == (-1e-6, 1e-6)
    assert any('zero to rounding' in t.get_text() for t in ax.texts)
    fig, ax = _figure()
    assert not report.mark_if_zero(ax, np.array([0.0, 2e-3]), 1e-6, 'mm')
    assert not ax.texts


def _colour_fraction(png, rgb, tol=0.12):
    from matplotlib.image import imread
    img = imread(png)[:, :, :3]
    return float(np.mean(np.all(np.abs(img - np.asarray(rgb)) < tol, axis=2)))


C0 = (0x1f / 255, 0x77 / 255, 0xb4 / 255)


@pytest.mark.parametrize('seconds', [5.0, 20.0])
def test_analysis_pngs_show_their_traces(tmp_path, seconds):
    """The measured lengths of a 1 Hz, 5 cm x-sine cover a visible part of legs.png, whether the
    run is drawn sample by sample (5 s) or as a band (20 s: 20,000 samples).
    """
    platform = load_preset()
    period = platform.control.sample_period
    k = int(round(seconds / period))
    t = np.arange(k) * period
    poses = np.tile(platform.geometry.home_pose, (k, 1))
    poses[:, 0] += 0.05 * np.sin(2 * np.pi * t)
    ls = np.zeros((k, 6, 3))
    ls[:, :, 0] = leg_lengths(platform.geometry, poses)
    ls[:, :, 2] = 3.5e6
    syn.write_run_bag(tmp_path / 'bag', period, ls, np.zeros((k, 6)),
                      poses=(syn.sample_times_ns(k, period), pose7_of_poses(poses)),
                      platform_pose=pose7_of_poses(poses))
    an.analyze(tmp_path / 'bag', tmp_path / 'out', platform)
    assert _colour_fraction(tmp_path / 'out' / 'legs.png', C0) > 0.004     # before: 0.0
    # FK against the exact poses is rounding noise: marked, not a plot of noise
    assert _colour_fraction(tmp_path / 'out' / 'cartesian.png', C0) > 0.001  # before: 0.0
