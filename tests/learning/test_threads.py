"""torch's thread count is set for a block of work and restored afterwards."""

import numpy as np
import torch

from intentguide.learning.threads import torch_threads
from intentguide.learning.waypoints import INPUT_DIM, NeuralWaypointer


def test_thread_count_is_restored():
    before = torch.get_num_threads()
    want = 1 if before != 1 else 2
    with torch_threads(want):
        assert torch.get_num_threads() == want
    assert torch.get_num_threads() == before
    with torch_threads(None):
        assert torch.get_num_threads() == before


def test_prediction_does_not_change_the_process_thread_count():
    before = torch.get_num_threads()
    net = NeuralWaypointer(threads=1 if before != 1 else 2)
    net.predict_raw(np.zeros((1, INPUT_DIM)))
    assert torch.get_num_threads() == before


def test_the_suite_runs_one_torch_thread_per_process():
    """tests/conftest.py sets OMP_NUM_THREADS=1 before torch is imported (two xdist workers
    on two cores must not each start a pool of one thread per core)."""
    import os

    if os.environ.get("OMP_NUM_THREADS") == "1":
        assert torch.get_num_threads() == 1
