"""rlpipe/statistics.py: rliable's estimators on scipy, checked on numbers worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from rlpipe.statistics import (
    interval,
    iqm,
    iqm_with_interval,
    normalise,
    performance_profile,
    pooled_iqm,
    probability_of_improvement,
    reference_scores,
    score_key,
)


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([1.0, 2.0, 3.0, 10.0]) == 2.5
    assert iqm([5.0, -100.0, 1.0, 2.0, 3.0, 4.0, 6.0, 100.0]) == 3.5  # the middle four: 2, 3, 4, 5
    assert iqm([3.0, 1.0]) == 2.0  # too few to trim: the mean


def test_the_bootstrap_resamples_each_task_within_itself():
    """Stratified: a task's runs stay its own. Two tasks, one always 0 and one always 1, keep their
    pooled IQM at 0.5 in every resample, so the interval has no width; pooled naively across tasks,
    resamples would draw mostly one task's runs and the interval would be wide."""
    low, high = interval([np.zeros(4), np.ones(4)], lambda *t, axis=-1: np.concatenate(t, axis).mean(axis))
    assert float(low) == float(high) == 0.5
    mid, low, high = iqm_with_interval([np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])])
    assert mid == 3.5 and 1.5 <= low < 3.5 < high <= 5.5
    assert iqm_with_interval([np.array([2.0])]) == (2.0, 2.0, 2.0)  # one run: nothing to resample


def test_probability_of_improvement_counts_pairs_and_half_ties():
    assert probability_of_improvement([np.array([3.0, 4.0])], [np.array([1.0, 2.0])])[0] == 1.0
    assert probability_of_improvement([np.array([1.0, 4.0])], [np.array([2.0, 3.0])])[0] == 0.5
    assert probability_of_improvement([np.array([2.0, 2.0])], [np.array([2.0, 1.0])])[0] == 0.75  # 2 wins, 2 ties
    # averaged over tasks: 1 on the first, 0 on the second
    p, low, high = probability_of_improvement([np.array([3.0, 4.0]), np.array([0.0, 0.0])],
                                              [np.array([1.0, 2.0]), np.array([1.0, 1.0])])
    assert p == 0.5 and low == high == 0.5


def test_a_performance_profile_is_the_fraction_of_runs_above_each_threshold():
    point, low, high = performance_profile([np.array([0.0, 1.0, 2.0, 3.0])], np.array([-1.0, 0.5, 2.5, 3.0]))
    np.testing.assert_allclose(point, [1.0, 0.75, 0.25, 0.0])
    assert np.all(low <= point) and np.all(point <= high)
    # two tasks weigh equally whatever their number of runs
    point, _, _ = performance_profile([np.array([1.0]), np.array([0.0, 0.0, 0.0])], np.array([0.5]))
    assert point.tolist() == [0.5]


def test_normalised_scores_put_random_at_0_and_the_solved_threshold_at_1():
    table = reference_scores()
    key = score_key("LunarLander-v3", {"continuous": True})
    assert key == "LunarLander-v3 continuous=True" and table[key]["reference"] == 200.0
    np.testing.assert_allclose(normalise([table[key]["random"], 200.0], key), [0.0, 1.0])
    assert table["CartPole-v1"]["reference"] == 475.0 and table["Pendulum-v1"]["reference"] is None
    with pytest.raises(KeyError, match="Pendulum-v1 has no reference score"):
        normalise([0.0], "Pendulum-v1")
    assert pooled_iqm(np.array([0.0, 1.0]), np.array([2.0, 3.0])) == 1.5


def test_a_task_of_one_run_stays_fixed_in_every_resample():
    mean = lambda *t, axis=-1: np.concatenate(t, axis).mean(axis)  # noqa: E731
    low, high = interval([np.array([5.0]), np.array([0.0, 1.0])], mean)
    assert 5 / 3 <= float(low) < 2.0 < float(high) <= 7 / 3  # only the second task's two runs move
