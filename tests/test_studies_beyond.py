"""Pure helpers of the studies beyond the paper: jammed/moving episodes, block means, the heaping map's labels."""
import numpy as np

from compare.observables.transition import binned_means
from compare.studies.shear_drift import episodes
from compare.studies.vibrated_map import parse


def test_episodes_are_the_run_lengths_of_each_state():
    jammed = np.array([1, 1, 0, 0, 0, 1, 0, 1, 1, 1], bool)
    j, m = episodes(jammed)
    assert j.tolist() == [2, 1, 3] and m.tolist() == [3, 1]
    assert sum(j) + sum(m) == len(jammed)
    j, m = episodes(np.zeros(4, bool))
    assert j.tolist() == [] and m.tolist() == [4]


def test_block_means_skip_empty_blocks_and_nan_values():
    x = np.array([0.1, 0.2, 0.6, 2.5, 2.6])
    v = np.array([1.0, 3.0, np.nan, 5.0, 7.0])
    out = binned_means(x, v, np.array([0.0, 1.0, 2.0, 3.0]))
    assert out[0] == 2.0 and np.isnan(out[1]) and out[2] == 6.0


def test_map_labels_give_gamma_and_frequency():
    assert parse("Gamma=3,f=20") == (3.0, 20.0)
