"""The Fig 3 classes and the wave size on patterns whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from simulate.runs.analysis import (
    classify_features,
    classify_outcome,
    classify_pattern,
    dominant_period,
    outcome_features,
    pattern_features,
    wave_size,
)

N, NT = 64, 200
Z = np.arange(N) / N  # z / L
T = np.linspace(0, 10, NT, endpoint=False)[:, None]  # ten periods


def travelling(m, amp=0.05, direction=1):
    return amp * np.cos(2 * np.pi * (m * Z - direction * T))


def standing(m, amp=0.05):
    return amp * np.cos(2 * np.pi * m * Z) * np.cos(2 * np.pi * T)


@pytest.mark.parametrize(
    "eps, expected",
    [
        (travelling(1), "one-wave"),
        (travelling(1, direction=-1), "one-wave"),
        (travelling(2), "two-waves"),
        (travelling(2) + travelling(1, amp=0.02), "two-asymmetric"),
        (standing(2), "two-antisymmetric"),
        (travelling(2) + travelling(2, direction=-1), "two-antisymmetric"),
        (travelling(3, direction=-1), "three-waves"),
        (standing(3), "other"),
        (travelling(4), "other"),
        (np.zeros((NT, N)), "other"),
    ],
)
def test_classes_of_known_patterns(eps, expected):
    assert classify_pattern(eps) == expected


def test_thresholds_move_the_borderline_cases():
    # a wave travelling one way with a weaker one against it: d = (1 - r^2) / (1 + r^2)
    r = 0.6
    eps = travelling(2) + travelling(2, amp=0.05 * r, direction=-1)
    f = pattern_features(eps)
    assert abs(f["directionality"]) == pytest.approx((1 - r**2) / (1 + r**2), rel=1e-6)
    assert classify_features(f, directionality=0.4) == "two-waves"
    assert classify_features(f, directionality=0.6) == "two-antisymmetric"


def test_wave_size_periodic_is_the_inverse_dominant_mode():
    L = 0.01
    assert wave_size(1 + travelling(2), L, periodic=True) == pytest.approx(L / 2)
    assert wave_size(1 + standing(3), L, periodic=True) == pytest.approx(L / 3)


ZC = np.linspace(0, 1, 129)  # the nodes of a closed tube, z / L


@pytest.mark.parametrize("r", [1, 1.5, 2, 3, 5])
def test_wave_size_closed_reads_a_travelling_wave_that_fits(r):
    a = 1 + 0.05 * np.cos(2 * np.pi * (r * ZC - T))
    assert wave_size(a, 1.0, periodic=False) == pytest.approx(1 / r, rel=0.01)


@pytest.mark.parametrize("shape, expected", [(np.sin, 0.90), (np.cos, 1.62)])
def test_wave_size_closed_cannot_see_a_wave_longer_than_the_tube(shape, expected):
    # the half-sine (half-cosine) of the tube: a wavelength of 2 L, read as ~L
    a = 1 + 0.05 * shape(np.pi * ZC) * np.cos(2 * np.pi * T)
    assert wave_size(a, 1.0, periodic=False) == pytest.approx(expected, abs=0.03)  # the padded grid


@pytest.mark.parametrize("period", [98.84, 93.0, 131.3])
def test_period_is_refined_between_bins(period):
    # ten-ish periods saved at T/10, as the summary sees them: the raw bins are
    # ~1.2 % apart, the refined peak is within 0.1 %
    dt = 9.884
    t = np.arange(101)[:, None] * dt
    eps = 0.05 * np.cos(2 * np.pi * (Z - t / period))
    assert dominant_period(eps, dt) == pytest.approx(period, rel=1e-3)


def test_period_of_a_still_field_is_none():
    assert dominant_period(np.ones((20, N)), 1.0) is None


def frozen(m, amp=0.05, wobble=0.0):
    """A stationary pattern of mode ``m``, its amplitude wobbling by ``wobble`` in time."""
    return amp * np.cos(2 * np.pi * m * Z) * (1 + wobble * np.cos(2 * np.pi * T))


@pytest.mark.parametrize(
    "eps, expected",
    [
        (np.zeros((NT, N)), "decayed"),
        (travelling(1, amp=5e-4), "decayed"),  # a wave, but below a tenth of the noise
        (frozen(3), "stationary"),
        (frozen(1, wobble=0.05), "stationary"),  # motion 0.05 / sqrt 2 of the deviation
        (frozen(2) + 0.05, "stationary"),  # a uniform offset is no deviation
        (frozen(2, wobble=0.2), "two-antisymmetric"),  # mode 2 pulsing: a standing wave
        (travelling(1), "one-wave"),
        (travelling(1, amp=2e-3), "one-wave"),
        (standing(2), "two-antisymmetric"),
        (travelling(2) + travelling(1, amp=0.02), "two-asymmetric"),
    ],
)
def test_outcomes_of_known_states(eps, expected):
    assert classify_outcome(eps) == expected


def test_outcomes_read_the_state_reached_in_the_window():
    half = NT // 2
    settled = np.concatenate([travelling(1)[:half], frozen(3)[half:]])
    assert classify_pattern(settled) == "one-wave"  # the whole window: its first half
    assert classify_outcome(settled) == "stationary"
    gone = np.concatenate([travelling(2)[:half], np.zeros((NT - half, N))])
    assert classify_outcome(gone) == "decayed"
    assert classify_outcome(gone[::-1]) == "two-waves"  # grown in the second half


def test_outcome_features_and_thresholds():
    f = outcome_features(frozen(2, wobble=0.1))
    # over the second half (five whole periods at 20 frames each): the deviation is
    # the peak of cos times (1 + 0.1), the motion 0.1 amp / sqrt 2 of it (a sampled
    # cosine over whole periods has mean square 1/2 exactly)
    assert f["deviation"] == pytest.approx(0.055, rel=1e-12)
    assert f["motion"] == pytest.approx(0.1 / np.sqrt(2) / 1.1, rel=1e-12)
    assert classify_outcome(frozen(2, wobble=0.1)) == "two-antisymmetric"
    assert classify_outcome(frozen(2, wobble=0.1), stationary=0.1) == "stationary"
    assert classify_outcome(travelling(1, amp=2e-3), decayed=3e-3) == "decayed"
    assert outcome_features(np.zeros((4, 8))) == {"deviation": 0.0, "motion": 0.0}
