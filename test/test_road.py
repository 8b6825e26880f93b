"""Road profiles: shapes, the wheelbase delay, ISO 8608 PSD, CSV files."""

import numpy as np
import pytest
from scipy import signal

from fullcar_sim.core.road.build import build_profile, road_samples
from fullcar_sim.core.road.profiles import (
    ISO8608_GD0,
    BumpRoad,
    SineRoad,
    StepRoad,
    corner_heights,
    random_road,
    read_profile_csv,
)


def test_step_bump_sine_shapes():
    d = np.array([0.0, 4.99, 5.0, 6.0])
    np.testing.assert_array_equal(StepRoad(0.1, 5.0).heights(d, 0), [0, 0, 0.1, 0.1])
    bump = BumpRoad(-0.08, 2.0, 1.0)  # a pothole
    assert bump.heights(np.array([2.0]), 1)[0] == pytest.approx(-0.08)
    assert bump.heights(np.array([0.5, 3.5]), 0).tolist() == [0.0, 0.0]
    sine = SineRoad(0.02, 4.0)
    assert sine.heights(np.array([1.0, -1.0]), 0).tolist() == pytest.approx([0.02, 0.0])


def test_rear_wheels_meet_the_profile_one_wheelbase_later(config):
    road = config(profile='iso8608').road
    profile = build_profile(road, 200.0, 1.082)
    wheelbase = 2.8
    heights = road_samples(profile, road, 0, 2000, wheelbase)
    delay = int(round(wheelbase / road.speed * road.road_rate))
    np.testing.assert_allclose(heights[delay:, 2:], heights[:-delay, :2], atol=1e-12)


def psd_level(track, spacing):
    frequency, psd = signal.welch(track, fs=1.0 / spacing, nperseg=4096)
    band = (frequency > 0.05) & (frequency < 2.0)
    slope, intercept = np.polyfit(np.log10(frequency[band] / 0.1), np.log10(psd[band]), 1)
    return slope, 10 ** intercept


@pytest.mark.parametrize('road_class', ['A', 'C', 'E', 'H'])
def test_iso_road_psd_fits_its_class(road_class):
    road = random_road(4000.0, road_class, seed=3, correlated=False)
    for track in (road.left, road.right):
        slope, level = psd_level(track[400:], 0.05)
        assert slope == pytest.approx(-2.0, abs=0.15)
        # Inside the class: between its lower and upper bound (x/ 2 of the mean).
        assert ISO8608_GD0[road_class] / 2 < level < ISO8608_GD0[road_class] * 2


def test_iso_tracks_are_independent_seeded_and_fade_in():
    road = random_road(2000.0, 'C', seed=5, correlated=False)
    assert abs(np.corrcoef(road.left, road.right)[0, 1]) < 0.1
    again = random_road(2000.0, 'C', seed=5, correlated=False)
    np.testing.assert_array_equal(road.left, again.left)
    other = random_road(2000.0, 'C', seed=6, correlated=False)
    assert not np.allclose(road.left, other.left)
    assert road.left[0] == 0.0 and road.right[0] == 0.0
    same = random_road(100.0, 'C', seed=5, correlated=True)
    np.testing.assert_array_equal(same.left, same.right)


def test_csv_profile(tmp_path, config):
    path = tmp_path / 'road.csv'
    path.write_text('distance,left,right\n0,0,0\n10,0.1,0.2\n20,0,0\n')
    road = read_profile_csv(path)
    heights = corner_heights(road, np.array([5.0]), 2.0)
    np.testing.assert_allclose(heights[0], [0.05, 0.1, 0.03, 0.06])
    road = config(profile='file', profile_file=str(path)).road
    with pytest.raises(ValueError, match='covers 0 to 20 m, but the run needs up to 401 m'):
        build_profile(road, 401.0, 1.082)


@pytest.mark.parametrize('text, message', [
    ('0,0\n0,1\n', 'increase strictly'),
    ('0,0\n1,nan\n', 'NaN or infinite'),
    ('0,0\n1,x\n', 'not a number'),
    ('0,0,0,0\n', 'expected distance,left'),
    ('0,0\n', 'at least two rows'),
])
def test_bad_csv_profiles_are_refused(tmp_path, text, message):
    path = tmp_path / 'bad.csv'
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_profile_csv(path)


def test_missing_csv_is_named(tmp_path):
    with pytest.raises(ValueError, match='does not exist'):
        read_profile_csv(tmp_path / 'nope.csv')
