"""Shared test setup: one torch thread (results depend on it), Agg for unit-test figures."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # tests only: the library never picks a backend, notebooks use inline

import pytest  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(1)


def pytest_collection_modifyitems(items):
    """Longest first, so that `-n 2` keeps both workers busy to the end: the notebook smoke run
    (about half of the suite's time on its own), then every `slow` test, then the rest."""
    items.sort(key=lambda item: (item.get_closest_marker("notebook") is None,
                                 item.get_closest_marker("slow") is None))


@pytest.fixture
def tmp_data(tmp_path):
    """An empty data folder (write EXP.json files here instead of the repo's data/)."""
    d = tmp_path / "data"
    d.mkdir()
    return d
