"""numba's on-disk cache under parallel workers (issue 35).

numba 0.68's `IndexDataCacheFile.save` loads the index, takes the first free file number, saves
the index, then the data. Two processes that save at once both load the index before either
writes it. The harness makes that overlap certain: each process, inside `save`, waits at a
barrier right after loading the index, so both read the same (empty) index. A kernel compiled
once per argument shape then loses a signature; lfpid's kernels, compiled for one signature
each, leave the cache whole, and a fresh process serves robots of every joint count from it.
"""
from __future__ import annotations

import importlib
import json
import multiprocessing as mp
import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import numpy as np
import pytest

import lfpid
from lfpid.bodyspec import JointSpec, LinkSpec, urdf_text

ROOT = Path(lfpid.__file__).resolve().parent
BARRIER_TIMEOUT = 60.0


def _save_behind_barrier(barrier, module: str, path: str | None, call: str | None) -> None:
    """In a spawned process: every cache save waits at `barrier` after loading the index, then
    `module` is imported (from `path` if given) and `call` evaluated in its namespace."""
    from numba.core import caching

    save = caching.IndexDataCacheFile.save

    def save_together(self, key, data):
        load = self._load_index

        def load_then_wait():
            overloads = load()
            barrier.wait(BARRIER_TIMEOUT)
            return overloads

        self._load_index = load_then_wait
        try:
            save(self, key, data)
        finally:
            del self._load_index

    caching.IndexDataCacheFile.save = save_together
    if path is not None:
        sys.path.insert(0, path)
    mod = importlib.import_module(module)
    if call is not None:
        eval(call, vars(mod))


def _two_at_once(cache_dir: Path, module: str, calls: tuple[str | None, str | None], path: Path | None = None):
    """Two spawned processes import `module` and evaluate their call, every cache save of theirs
    behind one barrier, with `cache_dir` as numba's cache."""
    ctx = mp.get_context("spawn")
    barrier = ctx.Barrier(2)
    procs = [ctx.Process(target=_save_behind_barrier, args=(barrier, module, None if path is None else str(path), call))
             for call in calls]
    saved = os.environ.get("NUMBA_CACHE_DIR")
    os.environ["NUMBA_CACHE_DIR"] = str(cache_dir)         # read by numba when the child imports it
    try:
        for p in procs:
            p.start()
    finally:
        if saved is None:
            del os.environ["NUMBA_CACHE_DIR"]
        else:
            os.environ["NUMBA_CACHE_DIR"] = saved
    for p in procs:
        p.join(240)
    assert [p.exitcode for p in procs] == [0, 0]


def _index(cache_dir: Path, stem: str) -> dict:
    """The overloads an index file lists: key -> data file name."""
    [index] = list(cache_dir.rglob(f"{stem}*.nbi"))
    with open(index, "rb") as f:
        assert pickle.load(f) == numba.__version__
        _stamp, overloads = pickle.loads(f.read())
    return overloads


TOY = '''
from numba import njit

@njit(cache=True)
def total(t):
    s = 0.0
    for x in t:
        s += x
    return s
'''


def test_the_barrier_makes_a_shape_specialised_kernel_lose_a_signature(tmp_path):
    """The harness acts: a kernel that compiles once per tuple length, saved by two processes at
    once, ends with an index that lists one of the two signatures they compiled."""
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "toy_kernel.py").write_text(TOY)
    _two_at_once(tmp_path / "cache", "toy_kernel", ("total((1.0, 2.0))", "total((1.0, 2.0, 3.0))"), tmp_path / "src")
    assert len(_index(tmp_path / "cache", "toy_kernel.total")) == 1


def _chain_urdf(n: int) -> str:
    links = [LinkSpec(f"l{i}", 1.0 if i else 0.0, (0.05, 0.05, 0.2), (0, 0, 0.1), "box" if i else "none")
             for i in range(n + 1)]
    joints = [JointSpec(f"j{i}", "revolute", f"l{i}", f"l{i + 1}", (0, 0, 0.2 if i else 0.0),
                        (0, 1, 0) if i % 2 else (0, 0, 1), -2.0, 2.0, 50.0, 5.0, 0.1, 0.0)
              for i in range(n)]
    return urdf_text(f"chain{n}", links, joints)


ROLL = textwrap.dedent('''
    """Roll robots out through lfpid's kernels; report what each ran and where the kernels came from."""
    import json
    import sys

    import numpy as np

    from lfpid import controller, simulation
    from lfpid.references import reference_for
    from lfpid.robots import load_robot
    from lfpid.settings import BOOK


    def roll(*urdfs):
        out = {}
        for urdf in urdfs:
            robot = load_robot(urdf)
            tr = simulation.rollout(robot, controller.Controller.lfpid(robot, controller.Theta.default(robot.n_dof)),
                                    reference_for(BOOK, robot, np.random.default_rng(0)), 48)
            out[robot.n_dof] = [int(tr.q.shape[1]), int(tr.steps), bool(np.isfinite(tr.error[:tr.steps]).all())]
        return out


    if __name__ == "__main__":
        rolled = roll(*sys.argv[1:])
        hits = {k.__name__: (sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values()))
                for k in (simulation._errors, controller._step)}
        print(json.dumps({"rolled": rolled, "hits": hits}))
''')

JOINTS = (2, 4, 6, 7, 9, 12, 16)


def test_two_workers_compiling_at_once_leave_a_cache_that_serves_every_joint_count(tmp_path):
    """Two workers on robots of 4 and 6 joints compile and save at once; a fresh process then
    rolls out robots of 2-16 joints from that cache alone: no dispatch error, nothing compiled."""
    cache, src = tmp_path / "cache", tmp_path / "src"
    src.mkdir()
    (src / "roll.py").write_text(ROLL)
    urdfs = {}
    for n in JOINTS:
        urdfs[n] = tmp_path / f"chain{n}.urdf"
        urdfs[n].write_text(_chain_urdf(n))
    _two_at_once(cache, "roll", (f"roll({str(urdfs[4])!r})", f"roll({str(urdfs[6])!r})"), src)
    for stem in ("simulation._errors", "controller._step"):
        assert len(_index(cache, stem)) == 1, stem
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    run = subprocess.run([sys.executable, str(src / "roll.py"), *map(str, urdfs.values())], capture_output=True,
                         text=True, env=env, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    result = json.loads(run.stdout)
    # every joint count ran through the one compiled entry (a diverged run stops early: that is physics)
    assert {int(n): (cols, ok) for n, (cols, steps, ok) in result["rolled"].items()} == {n: (n, True) for n in JOINTS}
    assert all(steps >= 1 for _, steps, _ in result["rolled"].values())
    assert result["hits"] == {"_errors": [1, 0], "_step": [1, 0]}       # loaded, not compiled again
    for stem in ("simulation._errors", "controller._step"):
        assert len(_index(cache, stem)) == 1, stem


def _cached_kernels():
    """Every numba dispatcher with an on-disk cache in the package's modules."""
    for path in sorted(ROOT.rglob("*.py")):
        name = ".".join(path.relative_to(ROOT.parent).with_suffix("").parts)
        if "njit" not in path.read_text():
            continue
        mod = importlib.import_module(name)
        for attr, value in vars(mod).items():
            if isinstance(value, numba.core.registry.CPUDispatcher) and value._cache.__class__.__name__ != "NullCache":
                yield f"{name}.{attr}", value


def test_every_cached_kernel_is_compiled_for_one_signature_and_compiles_no_other():
    kernels = dict(_cached_kernels())
    assert set(kernels) == {"lfpid.simulation._errors", "lfpid.controller._step"}
    for name, k in kernels.items():
        assert len(k.signatures) == 1 and not k._can_compile, name


def test_a_shape_the_kernel_was_not_compiled_for_is_refused_not_compiled():
    from lfpid import simulation
    q = np.zeros(3)
    e = np.zeros((1, 3))
    with pytest.raises(TypeError, match="No matching definition"):
        simulation._errors((0.0, 0.0, 0.0), q, q, q, q, q, e, e, q)
    assert len(simulation._errors.signatures) == 1
