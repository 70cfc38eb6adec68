"""Units per minute of ``run_experiments`` on a local dask cluster.

Starts ``distributed.LocalCluster`` with 1, 2 and 4 worker processes (one
thread each) and runs the same small experiment on each (``--networks`` x
the 5 LOSO folds of one setup; 10 units by default), twice: with the prepared
data scattered to the workers once (today's code) and with the data inside
every submitted task (the earlier code path, by passing no shared objects).
It prints wall seconds, units per minute, the "Sending large graph" warnings
the client raised, and the ratio of the two paths.

Needs ``pip install 'sksiam[dask]'`` and the JIGSAWS data. Example::

    python benchmarks/bench_dask.py --data-home ../shared/jigsaws --workers 1 2 4
"""

import argparse
import tempfile
import time
import warnings

from sksiam.datasets import load_jigsaws
from sksiam.experiments import _runner, run_experiments


def run(X, y, n_workers, networks, setup, scatter):
    from distributed import LocalCluster

    original = _runner._parallel_results

    def without_scatter(tasks, n_jobs, backend, scheduler, shared=()):
        return original(tasks, n_jobs, backend, scheduler, shared=())

    with (
        LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        ) as cluster,
        tempfile.TemporaryDirectory() as out,
        warnings.catch_warnings(record=True) as caught,
    ):
        warnings.simplefilter("always")
        if not scatter:
            _runner._parallel_results = without_scatter
        try:
            start = time.perf_counter()
            results = run_experiments(
                X,
                y,
                out,
                setups=[setup],
                networks=networks,
                n_jobs=n_workers,
                backend="dask",
                scheduler=cluster.scheduler_address,
                progress=False,
            )
            seconds = time.perf_counter() - start
        finally:
            _runner._parallel_results = original
    n_units = results.attrs["n_units"]
    large = sum("large graph" in str(w.message) for w in caught)
    return seconds, n_units, large


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-home", required=True, help="JIGSAWS folder")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument(
        "--networks", nargs="+", default=["logreg-summary", "hgb-summary"]
    )
    parser.add_argument("--setup", default="G*T*")
    args = parser.parse_args(argv)
    X, y = load_jigsaws(args.data_home, return_X_y=True)
    print("workers  path       seconds  units  units/min  large-graph warnings")
    for n in args.workers:
        row = {}
        for scatter in (False, True):
            seconds, units, large = run(X, y, n, args.networks, args.setup, scatter)
            row[scatter] = units / seconds * 60
            name = "scattered" if scatter else "in-graph "
            print(
                f"{n:>7}  {name}  {seconds:7.1f}  {units:5d}  {row[scatter]:9.2f}  "
                f"{large:5d}"
            )
        print(
            f"{n:>7}  ratio scattered / in-graph units per minute: "
            f"{row[True] / row[False]:.2f}"
        )


if __name__ == "__main__":
    main()
