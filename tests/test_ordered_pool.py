"""ordered_map: results in item order, and a consumer that stops early gets control back."""

from __future__ import annotations

import itertools
import math

import pytest

from lerobot_orpa.scripts.ordered_pool import ordered_map


@pytest.mark.parametrize("num_workers", [0, 2])
def test_results_come_in_item_order(num_workers):
    assert list(ordered_map(math.sqrt, [16, 1, 9, 4], num_workers)) == [4.0, 1.0, 3.0, 2.0]


def test_stopping_early_on_an_endless_input_returns():
    results = ordered_map(math.sqrt, itertools.count(), num_workers=2)
    assert list(itertools.islice(results, 3)) == [0.0, 1.0, math.sqrt(2)]
    results.close()  # leaves the pool: cancels what is queued, waits only for what is running


def test_an_error_in_a_worker_reaches_the_consumer():
    with pytest.raises(ValueError, match="math domain error"):
        list(ordered_map(math.sqrt, [4, -1, 9], num_workers=2))
