"""The parallel layer: joblib processes locally or a Dask cluster for the long stages, and torch's threads."""
from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, NamedTuple

from .cache import load_fresh, store
from .errors import LfpidError, UnitError


@contextlib.contextmanager
def torch_threads(n: int = 1):
    """torch on `n` intra-op threads inside the block, restored after. The networks of this
    project are small, and on a busy 2-core machine two threads spinning against the simulation
    made a PPO update 60x and a policy step 50x slower."""
    import torch  # torch: the parallel layer's other users need none
    saved = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(saved)


#: How long a Dask scheduler may take to answer before the stage gives up, in one line.
CONNECT_TIMEOUT = "10s"


def run_parallel(func: Callable, tasks: Iterable[dict], workers: int = 1, scheduler: str | None = None,
                 progress: bool = True, desc: str = "", total: int | None = None, initial: int = 0,
                 names: Sequence[str] | None = None) -> Iterator:
    """Yield `func(**task)` for every task, in the order they finish, with a progress bar.

    Runs on `workers` local loky processes, or on every worker of the Dask cluster at `scheduler`
    ("tcp://host:8786"). The caller stores each result as it arrives, so that an interrupted stage
    keeps what finished; `total` and `initial` let its bar count work done in an earlier run.
    A task that raises stops the stage with an error that names the stage (`desc`), the unit
    (`names[k]`, else `unit_name(task)`) and the cause: `LfpidError` for bad input, `UnitError`
    for anything else.
    """
    from joblib import Parallel, delayed, parallel_config  # joblib: `resume` of finished work needs none
    from tqdm import tqdm  # tqdm: `resume` of finished work needs none

    tasks = list(tasks)
    names = [unit_name(t) for t in tasks] if names is None else list(names)
    client = None
    if tasks and scheduler:             # before the bar: a refusal is then the only line on stderr
        from distributed import Client  # distributed: optional, only for a Dask scheduler
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            raise LfpidError(f"no Dask scheduler answers at {scheduler} within {CONNECT_TIMEOUT}: "
                             f"{type(exc).__name__}") from None
    bar = tqdm(total=len(tasks) + initial if total is None else total, initial=initial, desc=desc,
               disable=not progress)
    try:
        if tasks:
            with parallel_config(backend="dask" if scheduler else "loky", n_jobs=-1 if scheduler else workers):
                for result in Parallel(return_as="generator_unordered")(
                        delayed(_named)(func, t, f"{desc or func.__name__} [{name}]") for t, name in zip(tasks, names)):
                    bar.update()
                    yield result
    finally:
        bar.close()
        if client is not None:
            client.close()


#: The task keys that name a unit, in order of preference.
NAMING_KEYS = ("variant_id", "robot_id", "id", "name", "out", "urdf", "path")


def unit_name(task: dict) -> str:
    """A unit's name for an error message: its first `NAMING_KEYS` value, else its scalar arguments."""
    for key in NAMING_KEYS:
        if isinstance(task.get(key), (str, Path)):
            return f"{key} {task[key]}"
    scalars = [f"{k}={v}" for k, v in task.items() if isinstance(v, (str, int, float, Path))]
    return ", ".join(scalars)[:200] or "a unit with no scalar argument"


def _named(func: Callable, task: dict, where: str):
    """`func(**task)` in the worker; what it raises comes back naming `where` the unit is."""
    try:
        return func(**task)
    except UnitError as exc:
        raise UnitError(f"{where}: {exc}") from exc
    except LfpidError as exc:
        raise LfpidError(f"{where}: {exc}") from exc
    except Exception as exc:
        raise UnitError(f"{where}: {type(exc).__name__}: {exc}") from exc


class Unit(NamedTuple):
    """One resumable unit of a long stage: where its record is stored, the key it must carry to
    count as done (`cache.content_key`), and the keyword arguments of the function that computes it."""

    path: Path
    key: str
    task: dict


def resume(units: list[Unit], func: Callable[..., dict], workers: int = 1, scheduler: str | None = None,
           progress: bool = True, desc: str = "", read: Callable[[dict], Any] | None = None) -> list:
    """Every unit's record, in the order of `units`: read from its path when it is stored whole
    with its key (`cache.load_fresh`), else computed by `func(**unit.task)` on `run_parallel` and
    stored atomically as it arrives, so that an interrupted stage resumes where it stopped and a
    damaged record is recomputed. `read`, when given, turns every record, stored before or now,
    into the stage's typed record; a stored one it refuses (TypeError: the fields of another
    version) counts as not done, and is recomputed too."""
    records = {i: rec for i, u in enumerate(units) if (rec := _done(u, read)) is not None}
    tasks = [{"func": func, "index": i, "task": u.task} for i, u in enumerate(units) if i not in records]
    names = [str(units[t["index"]].path) for t in tasks]
    for i, rec in run_parallel(_indexed, tasks, workers, scheduler, progress, desc=desc, total=len(units),
                               initial=len(records), names=names):
        stored = store(units[i].path, rec, units[i].key)
        records[i] = stored if read is None else read(stored)
    return [records[i] for i in range(len(units))]


def _done(unit: Unit, read: Callable[[dict], Any] | None):
    """The unit's stored record (through `read`), or None when it is not done."""
    rec = load_fresh(unit.path, unit.key)
    if rec is None or read is None:
        return rec
    try:
        return read(rec)
    except TypeError:
        return None


def _indexed(func: Callable[..., dict], index: int, task: dict) -> tuple[int, dict]:
    return index, func(**task)
