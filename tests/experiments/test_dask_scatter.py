"""The dask backend sends the prepared data to the workers once."""

import numpy as np
import pytest
from joblib import delayed

from sksiam.experiments import _runner

distributed = pytest.importorskip("distributed")


class _Prepared:
    """Stands for the runner's prepared data: an object dask sizes by its header."""

    def __init__(self):
        self.values = np.arange(1000, dtype=np.float64)


def _task(i, data):
    return i, float(data.values[i])


@pytest.mark.parametrize("shared", [False, True])
def test_dask_backend_gets_the_shared_objects_to_scatter(monkeypatch, shared):
    data = _Prepared()
    seen = []
    config = _runner.parallel_config

    def recording_config(**kwargs):
        seen.append(kwargs)
        return config(**kwargs)

    monkeypatch.setattr(_runner, "parallel_config", recording_config)
    tasks = [delayed(_task)(i, data) for i in range(6)]
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        out = sorted(
            _runner._parallel_results(
                tasks, 2, "dask", cluster.scheduler_address, [data] if shared else ()
            )
        )
    assert out == [(i, float(i)) for i in range(6)]
    # joblib's dask backend sends what `scatter` lists to every worker once and
    # gives the tasks references to it; without it the object travels inside
    # every submitted batch (dask does not scatter what it sizes as small).
    assert [c.get("scatter") for c in seen] == ([[data]] if shared else [None])


def test_other_backends_ignore_the_shared_objects():
    data = _Prepared()
    tasks = [delayed(_task)(i, data) for i in range(3)]
    out = sorted(_runner._parallel_results(tasks, 1, None, None, [data]))
    assert out == [(i, float(i)) for i in range(3)]


def test_dask_without_a_scheduler_starts_a_local_cluster():
    tasks = [delayed(_task)(i, _Prepared()) for i in range(4)]
    out = sorted(_runner._parallel_results(tasks, 2, "dask", None))
    assert out == [(i, float(i)) for i in range(4)]
    with pytest.raises(ValueError):
        distributed.get_client()  # closed again
