"""The parallel layer of the long stages: joblib processes locally, a Dask cluster when given."""
from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator


def run_parallel(func: Callable, tasks: Iterable[dict], workers: int = 1, scheduler: str | None = None,
                 progress: bool = True, desc: str = "", total: int | None = None, initial: int = 0) -> Iterator:
    """Yield `func(**task)` for every task, in the order they finish, with a progress bar.

    Runs on `workers` local loky processes, or on every worker of the Dask cluster at `scheduler`
    ("tcp://host:8786"). The caller stores each result as it arrives, so that an interrupted stage
    keeps what finished; `total` and `initial` let its bar count work done in an earlier run.
    """
    from joblib import Parallel, delayed, parallel_config
    from tqdm import tqdm

    tasks = list(tasks)
    bar = tqdm(total=len(tasks) + initial if total is None else total, initial=initial, desc=desc,
               disable=not progress)
    client = None
    try:
        if tasks:
            if scheduler:
                from distributed import Client
                client = Client(scheduler)
            with parallel_config(backend="dask" if scheduler else "loky", n_jobs=-1 if scheduler else workers):
                for result in Parallel(return_as="generator_unordered")(delayed(func)(**t) for t in tasks):
                    bar.update()
                    yield result
    finally:
        bar.close()
        if client is not None:
            client.close()
